"""Units and planar-angle helpers shared by every layer (SI inside, mm/deg at the edges).

One place for what was written several times: the [m, m, rad] -> [mm, mm, deg] conversion
of a planar pose error, angle wrapping and the 2-D rotation matrix.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["m_deg", "mm_deg", "mm_deg_rows", "rot2", "wrap_angle"]

_PI = math.pi
_TWO_PI = 2.0 * math.pi


def wrap_angle(angle):
    """Wrap angles to (-pi, pi] (scalars or arrays; floats out)."""
    return _PI - np.remainder(_PI - np.asarray(angle, dtype=float), _TWO_PI)


def mm_deg(e) -> list | None:
    """A planar pose or error [x, y, theta] [m, m, rad] -> [mm, mm, deg] (None stays None)."""
    if e is None:
        return None
    e = np.asarray(e, float)
    return [float(e[0] * 1e3), float(e[1] * 1e3), float(math.degrees(e[2]))]


def m_deg(r) -> list | None:
    """A planar pose [x, y, theta] [m, m, rad] -> [m, m, deg] floats (None stays None)."""
    if r is None:
        return None
    r = np.asarray(r, float)
    return [float(r[0]), float(r[1]), float(math.degrees(r[2]))]


def mm_deg_rows(rows) -> np.ndarray:
    """Rows of planar poses (N, 3) [m, m, rad] -> (N, 3) [mm, mm, deg] (one row for a 1-D input)."""
    rows = np.atleast_2d(np.asarray(rows, float))
    return np.column_stack([1e3 * rows[:, 0], 1e3 * rows[:, 1], np.degrees(rows[:, 2])])


def rot2(theta: float) -> np.ndarray:
    """The 2 x 2 rotation matrix of angle ``theta`` [rad] (floats; see
    :func:`drake_slide.planar_dynamics.rotation_se2` for the AutoDiff-safe 3 x 3 one)."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])
