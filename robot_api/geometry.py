"""Plane geometry shared by every package: angle wrapping and 2-D rigid transforms.

Poses are ``(x, y, yaw)`` in metres and radians; angles are wrapped to (-pi, pi].
"""

from __future__ import annotations

import math


def wrap_angle(a: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    w = math.remainder(a, 2.0 * math.pi)
    return math.pi if w == -math.pi else w


def compose(a, b):
    """Pose composition a * b (2-D rigid transforms as (x, y, yaw))."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return (a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], wrap_angle(a[2] + b[2]))


def inverse(a):
    """The inverse transform of pose ``a``: compose(inverse(a), a) is the identity."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return (-c * a[0] - s * a[1], s * a[0] - c * a[1], -a[2])
