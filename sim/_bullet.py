"""pybullet, imported and connected without its build-time banner on the terminal."""

from __future__ import annotations

import contextlib
import os
import sys


@contextlib.contextmanager
def _quiet():
    """Send C-level stdout and stderr to /dev/null for the duration (pybullet prints from C)."""
    try:
        sys.stdout.flush()
        sys.stderr.flush()
        saved = (os.dup(1), os.dup(2))
    except (OSError, ValueError):  # no real file descriptors (embedded): leave them be
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        try:
            import ctypes

            ctypes.CDLL(None).fflush(None)
        except (OSError, AttributeError):
            pass
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)


if "pybullet" in sys.modules:
    import pybullet as pb
else:
    with _quiet():
        import pybullet as pb


def connect(mode: int) -> int:
    """``pb.connect`` without console noise."""
    with _quiet():
        return pb.connect(mode)
