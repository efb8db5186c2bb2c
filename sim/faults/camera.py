"""Camera faults (``GROUPS['camera']``): camera_drop, camera_freeze, rgbd_lag, depth_noise, depth_holes."""

from __future__ import annotations

import math

import numpy as np


class CameraFaults:
    """The camera faults, applied to each RGB or depth frame as it is captured.

    A part of ``FaultInjector`` (``sim/faults/injector.py``): the per-fault state (``self.s``, the
    episodes, queues and the rest, set up in its ``__init__``), ``inject``, ``_i`` and the free
    places are there.
    """

    def image(self, robot, img) -> None:
        """An RGB or depth frame just captured (nominal noise applied): deliver it, or not."""
        from robot_api.messages import DepthImage

        t = img.stamp
        kind = "depth" if isinstance(img, DepthImage) else "rgb"
        if kind == "depth":
            img = self._depth_faults(robot, img, t)
        # every configured fault draws for every frame, whatever the others do
        drop = False
        if "camera_drop" in self.s:
            u = float(self.s["camera_drop"].rng.random())
            drop = u < 0.5 * self._i("camera_drop", t)
        lag_u = float(self.s["rgbd_lag"].rng.uniform(0.5, 1.5)) if kind == "depth" and "rgbd_lag" in self.s else 0.0
        if self._frozen is not None and kind in self._frozen:
            stale = self._frozen[kind]
            img = type(img)(img.stamp, stale.data.copy(), img.seq)
            self.inject(t, "camera_freeze", f"{kind} frame {img.seq}: stale frame {stale.seq} repeated", count=False)
        else:
            self._last_image[kind] = img
            if self._frozen is not None:  # frozen before this stream had a frame: this one sticks
                self._frozen[kind] = img
        if drop:
            self.inject(t, "camera_drop", f"{kind} frame {img.seq} lost")
            return
        if kind == "depth" and "rgbd_lag" in self.s:
            extra = 0.1 * self._i("rgbd_lag", t) * lag_u
            if extra > 0:
                due = max(t + extra, self._depth_last_due)
                self._depth_last_due = due
                self._depth_q.append((due, type(img)(due, img.data, img.seq)))
                self.inject(t, "rgbd_lag", f"depth frame {img.seq} {due - t:.3f} s late, stamped on arrival")
                return
        if kind == "depth" and self._depth_q:  # keep the stream in order behind delayed frames
            due = max(t, self._depth_last_due)
            self._depth_q.append((due, type(img)(due, img.data, img.seq)))
            return
        robot._img_q.append(img)

    def _depth_faults(self, robot, img, t):
        cc = robot._cfg.camera
        z = None
        if "depth_noise" in self.s:
            st = self.s["depth_noise"]
            n = st.rng.standard_normal(img.data.shape)
            i = self._i("depth_noise", t)
            if i > 0:
                base = max(robot._noise.depth_scale, 1.0)
                m = 1.0 + 4.0 * i
                scale = base * math.sqrt(m * m - (robot._noise.depth_scale / base) ** 2)
                z = img.data.astype(np.float64)
                z = z + scale * (0.0012 + 0.0019 * (z - 0.4) ** 2) * n
                z[(z < cc.min_range) | (z > cc.max_range)] = np.nan
        if "depth_holes" in self.s:
            st = self.s["depth_holes"]
            i_conf = st.fault.intensity
            k = int(st.rng.poisson(15.0 * i_conf))
            h, w = img.data.shape
            cy, cx = st.rng.uniform(0, h, k), st.rng.uniform(0, w, k)
            ay, ax = st.rng.uniform(3, 3 + 25 * i_conf, k), st.rng.uniform(3, 3 + 25 * i_conf, k)
            if k and self._i("depth_holes", t) > 0:
                if z is None:
                    z = img.data.astype(np.float64)
                yy, xx = np.mgrid[0:h, 0:w]
                mask = np.zeros((h, w), dtype=bool)
                for j in range(k):
                    y0, y1 = max(0, int(cy[j] - ay[j])), min(h, int(cy[j] + ay[j]) + 1)
                    x0, x1 = max(0, int(cx[j] - ax[j])), min(w, int(cx[j] + ax[j]) + 1)
                    sub = ((yy[y0:y1, x0:x1] - cy[j]) / ay[j]) ** 2 + ((xx[y0:y1, x0:x1] - cx[j]) / ax[j]) ** 2 <= 1
                    mask[y0:y1, x0:x1] |= sub
                z[mask] = np.nan
                self.inject(t, "depth_holes", f"depth frame {img.seq}: {k} holes, {mask.mean():.1%} of pixels")
        if z is None:
            return img
        return type(img)(img.stamp, z.astype(np.float32), img.seq)
