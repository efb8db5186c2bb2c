"""The occupancy grid: cells, resolution, origin and the world/cell conversions.

One class owns the conversions between world points ``(x, y)`` in the map frame and grid cells
``(row, col)``, with ROS map_server semantics: image row 0 is the *largest* y, the origin is the
world pose of the lower-left corner of the lower-left cell (``(x, y, yaw)``, yaw rotates the grid
about that corner), and a cell's world point is its centre.

Cell values follow ``nav_msgs/OccupancyGrid``: ``100`` occupied, ``0`` free, ``-1`` unknown.
"""

from __future__ import annotations

import contextlib
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

OCCUPIED = 100
FREE = 0
UNKNOWN = -1


class MapError(ValueError):
    """A map file or inline grid that cannot be loaded; the message is one line naming where."""


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """An occupancy grid in the map frame.

    Args:
        data: int8 array of shape (rows, cols): 100 occupied, 0 free, -1 unknown. Row 0 is the
            row with the largest y (map_server image order).
        resolution: cell edge length in metres.
        origin: world pose (x, y, yaw) of the lower-left corner of the lower-left cell.
    """

    data: np.ndarray
    resolution: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    source: str = field(default="<memory>", compare=False)

    def __post_init__(self) -> None:
        data = np.asarray(self.data, dtype=np.int8)
        if data.ndim != 2 or data.size == 0:
            raise MapError(f"{self.source}: grid must be a non-empty 2-D array, got shape {data.shape}")
        if not (self.resolution > 0 and math.isfinite(self.resolution)):
            raise MapError(f"{self.source}: resolution: expected a positive number, got {self.resolution!r}")
        data.setflags(write=False)
        object.__setattr__(self, "data", data)
        object.__setattr__(self, "origin", tuple(float(v) for v in self.origin))

    # ----------------------------------------------------------------- shape and masks
    @property
    def rows(self) -> int:
        return int(self.data.shape[0])

    @property
    def cols(self) -> int:
        return int(self.data.shape[1])

    @property
    def shape(self) -> tuple[int, int]:
        return self.rows, self.cols

    @property
    def occupied(self) -> np.ndarray:
        """Boolean mask of occupied cells."""
        return self.data == OCCUPIED

    @property
    def free(self) -> np.ndarray:
        """Boolean mask of free cells."""
        return self.data == FREE

    @property
    def unknown(self) -> np.ndarray:
        """Boolean mask of unknown cells."""
        return self.data == UNKNOWN

    @property
    def width_m(self) -> float:
        return self.cols * self.resolution

    @property
    def height_m(self) -> float:
        return self.rows * self.resolution

    def extent(self) -> tuple[float, float, float, float]:
        """World bounding box ``(xmin, xmax, ymin, ymax)`` of the grid, in metres.

        For a rotated origin this is the axis-aligned box around the rotated grid.
        """
        corners = self.grid_to_world_continuous(
            np.array([0.0, 0.0, self.rows, self.rows]), np.array([0.0, self.cols, 0.0, self.cols])
        )
        xs, ys = corners
        return float(xs.min()), float(xs.max()), float(ys.min()), float(ys.max())

    # ----------------------------------------------------------------- conversions
    def _local_from_world(self, x, y):
        ox, oy, oyaw = self.origin
        dx = np.asarray(x, dtype=float) - ox
        dy = np.asarray(y, dtype=float) - oy
        if oyaw == 0.0:
            return dx, dy
        c, s = math.cos(oyaw), math.sin(oyaw)
        return c * dx + s * dy, -s * dx + c * dy

    def _world_from_local(self, lx, ly):
        ox, oy, oyaw = self.origin
        lx = np.asarray(lx, dtype=float)
        ly = np.asarray(ly, dtype=float)
        if oyaw == 0.0:
            return lx + ox, ly + oy
        c, s = math.cos(oyaw), math.sin(oyaw)
        return ox + c * lx - s * ly, oy + s * lx + c * ly

    def world_to_grid_continuous(self, x, y):
        """World ``(x, y)`` to continuous ``(row, col)``; cell (r, c) spans [r, r+1) x [c, c+1)."""
        lx, ly = self._local_from_world(x, y)
        col = lx / self.resolution
        row = self.rows - ly / self.resolution
        return row, col

    def grid_to_world_continuous(self, row, col):
        """Continuous ``(row, col)`` to world ``(x, y)`` (inverse of world_to_grid_continuous)."""
        lx = np.asarray(col, dtype=float) * self.resolution
        ly = (self.rows - np.asarray(row, dtype=float)) * self.resolution
        return self._world_from_local(lx, ly)

    def world_to_cell(self, x, y):
        """World ``(x, y)`` to the integer cell ``(row, col)`` that contains it (may be outside)."""
        row, col = self.world_to_grid_continuous(x, y)
        r = np.floor(row).astype(int)
        c = np.floor(col).astype(int)
        if r.ndim == 0:
            return int(r), int(c)
        return r, c

    def cell_to_world(self, row, col):
        """Cell ``(row, col)`` to the world point of its centre."""
        x, y = self.grid_to_world_continuous(np.asarray(row, dtype=float) + 0.5, np.asarray(col, dtype=float) + 0.5)
        if np.ndim(x) == 0:
            return float(x), float(y)
        return x, y

    def in_bounds(self, row, col):
        """True where cell ``(row, col)`` lies inside the grid."""
        row = np.asarray(row)
        col = np.asarray(col)
        ok = (row >= 0) & (row < self.rows) & (col >= 0) & (col < self.cols)
        return bool(ok) if ok.ndim == 0 else ok

    def mask_at(self, mask: np.ndarray, x, y, *, outside: bool = False) -> np.ndarray:
        """``mask`` (a boolean array of the grid's shape, e.g. ``occupied``) at world points
        ``(x, y)`` (arrays of any one shape); ``outside`` where a point lies off the grid."""
        r, c = self.world_to_cell(x, y)
        inb = self.in_bounds(r, c)
        out = np.full(np.shape(r), outside, dtype=bool)
        out[inb] = mask[r[inb], c[inb]]
        return out

    def value_at(self, x: float, y: float) -> int:
        """Cell value at a world point; points outside the grid are UNKNOWN."""
        r, c = self.world_to_cell(x, y)
        if not self.in_bounds(r, c):
            return UNKNOWN
        return int(self.data[r, c])

    def is_free(self, x: float, y: float) -> bool:
        return self.value_at(x, y) == FREE

    # ----------------------------------------------------------------- loading
    @classmethod
    def from_map_server(cls, yaml_path: str | os.PathLike) -> "OccupancyGrid":
        """Load a ROS map_server map (YAML + PGM/PNG), with map_server's trinary semantics.

        p = (255 - v) / 255 (or v / 255 with ``negate: 1``); occupied if p > occupied_thresh,
        free if p < free_thresh, else unknown. Errors raise MapError naming the file and field.
        """
        import yaml  # local: keeps the module importable for array-only users

        path = Path(yaml_path)
        if special_file(path):
            raise MapError(f"{path}: expected a map_server YAML file, got a device or a pipe")
        try:
            text = path.read_text()
        except FileNotFoundError:
            raise MapError(f"{path}: map file not found") from None
        except OSError as exc:
            raise MapError(f"{path}: cannot read map file ({exc.strerror})") from None
        except UnicodeDecodeError:
            raise MapError(f"{path}: expected a map_server YAML text file, found binary data") from None
        except ValueError as exc:  # a NUL in the path, ...
            raise MapError(f"{path}: cannot read map file ({exc})") from None
        try:
            meta = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            where = f" at line {mark.line + 1}" if mark is not None else ""
            raise MapError(f"{path}: not valid YAML{where}") from None
        except (RecursionError, ValueError):  # nested too deeply; an integer of more than 4300 digits
            raise MapError(f"{path}: not valid YAML (nested too deeply or a number too long)") from None
        if not isinstance(meta, dict):
            raise MapError(f"{path}: expected a mapping with image, resolution, origin, ...")
        return cls.from_map_server_dict(meta, base_dir=path.parent, source=str(path))

    @classmethod
    def from_map_server_dict(cls, meta: dict, *, base_dir: Path, source: str, prefix: str = "") -> "OccupancyGrid":
        """Build from an already parsed map_server YAML mapping (see from_map_server)."""

        def where(key: str) -> str:
            return f"{source}: {prefix}{key}"

        allowed = {"image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode"}
        for key in meta:
            if key not in allowed:
                raise MapError(f"{where((key if isinstance(key, str) else repr(key))[:60])}: unknown key (expected one of {', '.join(sorted(allowed))})")
        for key in ("image", "resolution", "origin"):
            if key not in meta:
                raise MapError(f"{where(key)}: missing required key")
        image = meta["image"]
        if not isinstance(image, str) or not image:
            raise MapError(f"{where('image')}: expected an image file name, got {image!r:.60}")
        resolution = _number(meta["resolution"], where("resolution"), positive=True)
        origin = meta["origin"]
        if not (isinstance(origin, list) and len(origin) == 3):
            raise MapError(f"{where('origin')}: expected [x, y, yaw], got {origin!r:.60}")
        origin_t = tuple(_number(v, f"{where('origin')}[{i}]") for i, v in enumerate(origin))
        negate = meta.get("negate", 0)
        if negate not in (0, 1) or isinstance(negate, float):
            raise MapError(f"{where('negate')}: expected 0 or 1, got {negate!r:.60}")
        occ = _number(meta.get("occupied_thresh", 0.65), where("occupied_thresh"))
        free = _number(meta.get("free_thresh", 0.196), where("free_thresh"))
        if not (0.0 <= free < occ <= 1.0):
            raise MapError(f"{where('free_thresh')}: expected 0 <= free_thresh < occupied_thresh <= 1, got {free} and {occ}")
        mode = meta.get("mode", "trinary")
        if mode != "trinary":
            raise MapError(f"{where('mode')}: only 'trinary' is supported, got {mode!r:.60}")
        image_path = Path(image) if os.path.isabs(image) else base_dir / image
        try:
            pixels = read_grey_image(image_path)
        except MapError as exc:
            raise MapError(f"{where('image')}: {exc}") from None
        data = grey_to_occupancy(pixels, negate=bool(negate), occupied_thresh=occ, free_thresh=free)
        return cls(data=data, resolution=resolution, origin=origin_t, source=str(image_path))

    @classmethod
    def from_rows(cls, rows: str | list[str], *, resolution: float, origin=(0.0, 0.0, 0.0), source: str = "<inline>") -> "OccupancyGrid":
        """Build from text rows: '#' occupied, '.' free, '?' unknown; the first row is the largest y."""
        lines = rows.splitlines() if isinstance(rows, str) else list(rows)
        lines = [ln.rstrip("\r") for ln in lines]
        while lines and not lines[-1].strip():
            lines.pop()
        while lines and not lines[0].strip():
            lines.pop(0)
        if not lines:
            raise MapError(f"{source}: expected at least one row of '#', '.' or '?'")
        width = len(lines[0])
        lut = {"#": OCCUPIED, ".": FREE, "?": UNKNOWN}
        data = np.empty((len(lines), width), dtype=np.int8)
        for r, line in enumerate(lines):
            if len(line) != width:
                raise MapError(f"{source}: row {r + 1} has {len(line)} cells, expected {width} like row 1")
            for c, ch in enumerate(line):
                if ch not in lut:
                    raise MapError(f"{source}: row {r + 1}, column {c + 1}: unexpected {ch!r} (expected '#', '.' or '?')")
                data[r, c] = lut[ch]
        return cls(data=data, resolution=resolution, origin=tuple(origin), source=source)

    def to_pgm(self, path: str | os.PathLike) -> None:
        """Write the grid as a map_server PGM (0 occupied, 205 unknown, 254 free)."""
        img = np.full(self.data.shape, 205, dtype=np.uint8)
        img[self.data == OCCUPIED] = 0
        img[self.data == FREE] = 254
        write_pgm(path, img)

    def map_server_yaml(self, image_name: str) -> str:
        """The map_server YAML text that loads this grid from ``image_name`` (written by to_pgm)."""
        ox, oy, oyaw = self.origin
        return (
            f"image: {image_name}\nresolution: {self.resolution:g}\n"
            f"origin: [{ox:.6g}, {oy:.6g}, {oyaw:.6g}]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
        )


def special_file(path: Path) -> bool:
    """True for an existing path that is neither a regular file nor a directory: a device such as
    /dev/zero or a FIFO, which a plain read would never finish (or wait on forever)."""
    import stat

    try:
        mode = os.stat(path).st_mode
    except (OSError, ValueError):
        return False
    return not (stat.S_ISREG(mode) or stat.S_ISDIR(mode))


def _number(value, where: str, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MapError(f"{where}: expected a number, got {value!r:.60}")
    try:
        finite = math.isfinite(value)
    except OverflowError:  # an integer too large for a float
        finite = False
    if not finite:
        raise MapError(f"{where}: expected a finite number, got {value!r:.40}")
    if positive and value <= 0:
        raise MapError(f"{where}: expected a positive number, got {value!r}")
    return float(value)


def grey_to_occupancy(pixels: np.ndarray, *, negate: bool = False, occupied_thresh: float = 0.65,
                      free_thresh: float = 0.196) -> np.ndarray:
    """map_server's trinary conversion of a grey image (uint8) to occupancy values."""
    v = pixels.astype(float)
    p = v / 255.0 if negate else (255.0 - v) / 255.0
    out = np.full(pixels.shape, UNKNOWN, dtype=np.int8)
    out[p > occupied_thresh] = OCCUPIED
    out[p < free_thresh] = FREE
    return out


def read_grey_image(path: Path) -> np.ndarray:
    """Read a PGM (P2/P5, 8 or 16 bit) or PNG as a 2-D uint8 array; MapError on any problem."""
    if special_file(path):
        raise MapError(f"{path}: expected a map image file, got a device or a pipe")
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise MapError(f"{path}: map image not found") from None
    except OSError as exc:
        raise MapError(f"{path}: cannot read map image ({exc.strerror})") from None
    except ValueError as exc:  # a NUL in the path, ...
        raise MapError(f"{path}: cannot read map image ({exc})") from None
    if not raw:
        raise MapError(f"{path}: map image is empty (expected a PGM or PNG image)")
    if raw[:2] in (b"P5", b"P2"):
        return _parse_pgm(raw, path)
    img = decode_image_bytes(raw)
    if img is None:
        raise MapError(f"{path}: not a readable PGM or PNG image")
    if img.ndim == 3:
        # map_server averages the colour channels (alpha ignored)
        img = img[..., :3].mean(axis=2)
    if img.dtype != np.uint8:
        img = (img.astype(float) * 255.0 / np.iinfo(img.dtype).max) if img.dtype.kind == "u" else img
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def decode_image_bytes(raw: bytes, flags: int | None = None) -> np.ndarray | None:
    """Decode an encoded image (PNG, ...) with OpenCV; None if it is empty or not decodable.

    OpenCV's own log lines (``[ WARN:0] ... libpng ...``) are silenced while decoding, and so is
    what libpng itself writes straight to file descriptor 2 (``libpng error: IHDR: CRC error``):
    a corrupt file must end in exactly one error line, written by the caller.
    """
    import cv2

    if not raw:
        return None
    flags = cv2.IMREAD_UNCHANGED if flags is None else flags
    log = getattr(getattr(cv2, "utils", None), "logging", None)
    old = log.getLogLevel() if log is not None else None
    try:
        if log is not None:
            log.setLogLevel(log.LOG_LEVEL_SILENT)
        with _c_stderr_silenced():
            return cv2.imdecode(np.frombuffer(raw, dtype=np.uint8), flags)
    except cv2.error:
        return None
    finally:
        if log is not None:
            log.setLogLevel(old)


@contextlib.contextmanager
def _c_stderr_silenced():
    """Point file descriptor 2 at /dev/null for the duration (C libraries' own messages)."""
    import sys

    try:
        sys.stderr.flush()
    except (AttributeError, OSError, ValueError):
        pass
    try:
        saved = os.dup(2)
    except OSError:  # no descriptor 2 at all: nothing to silence
        yield
        return
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)


def _parse_pgm(raw: bytes, path: Path) -> np.ndarray:
    magic = raw[:2]
    tokens: list[bytes] = []
    i = 2
    n = len(raw)
    while len(tokens) < 3:
        while i < n and raw[i:i + 1].isspace():
            i += 1
        if i < n and raw[i:i + 1] == b"#":
            while i < n and raw[i:i + 1] not in (b"\n", b"\r"):
                i += 1
            continue
        start = i
        while i < n and not raw[i:i + 1].isspace() and raw[i:i + 1] != b"#":
            i += 1
        if start == i:
            raise MapError(f"{path}: corrupt PGM header (expected width, height and maxval)")
        tokens.append(raw[start:i])
    try:
        width, height, maxval = (int(t) for t in tokens)
    except ValueError:
        raise MapError(f"{path}: corrupt PGM header (width, height and maxval must be integers)") from None
    if width <= 0 or height <= 0 or not (0 < maxval < 65536):
        raise MapError(f"{path}: corrupt PGM header (width {width}, height {height}, maxval {maxval})")
    count = width * height
    if magic == b"P5":
        i += 1  # exactly one whitespace byte after maxval
        dtype = np.dtype(">u2") if maxval > 255 else np.dtype(np.uint8)
        need = count * dtype.itemsize
        body = raw[i:i + need]
        if len(body) < need:
            raise MapError(f"{path}: corrupt PGM: expected {need} bytes of pixels for {width}x{height}, found {len(body)}")
        arr = np.frombuffer(body, dtype=dtype).reshape(height, width)
    else:
        try:
            vals = [int(t) for t in raw[i:].split()]
        except ValueError:
            raise MapError(f"{path}: corrupt PGM: non-integer pixel values") from None
        if len(vals) < count:
            raise MapError(f"{path}: corrupt PGM: expected {count} pixel values, found {len(vals)}")
        arr = np.asarray(vals[:count], dtype=np.int64).reshape(height, width)
    if maxval != 255:
        arr = np.rint(arr.astype(float) * 255.0 / maxval)
    return np.clip(arr, 0, 255).astype(np.uint8)


def write_pgm(path: str | os.PathLike, img: np.ndarray) -> None:
    """Write a 2-D uint8 array as a binary PGM (P5)."""
    img = np.ascontiguousarray(img, dtype=np.uint8)
    h, w = img.shape
    with open(path, "wb") as fh:
        fh.write(f"P5\n{w} {h}\n255\n".encode())
        fh.write(img.tobytes())
