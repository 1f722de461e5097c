"""Independent reference implementations shared by several test modules.

Written from the public facts (spec/hardware-facts.md, the thesis), not from the
project's code, so that a test compares the project against something it was not
made from.
"""

import math

import numpy as np

# DH table of the WAM manual (spec/hardware-facts.md), Spong convention: (a, alpha, d).
WAM_DH = [
    (0.0, -math.pi / 2, 0.0),
    (0.0, math.pi / 2, 0.0),
    (0.045, -math.pi / 2, 0.55),
    (-0.045, math.pi / 2, 0.0),
    (0.0, -math.pi / 2, 0.30),
    (0.0, math.pi / 2, 0.0),
    (0.0, 0.0, 0.06),
]


def wam_dh_frames(q) -> list:
    """The base frame and the 7 DH link frames (4 x 4) of the WAM at joint angles ``q``."""
    frames = [np.eye(4)]
    x = np.eye(4)
    for qi, (a, alpha, d) in zip(q, WAM_DH, strict=True):
        ct, st, ca, sa = np.cos(qi), np.sin(qi), np.cos(alpha), np.sin(alpha)
        x = x @ np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st],
                          [0, sa, ca, d], [0, 0, 0, 1]])
        frames.append(x)
    return frames
