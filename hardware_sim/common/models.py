"""The WAM's model and parser, shared by every station.

Models are loaded only by ``package://drake_slide/<file>`` URLs (the package is
``models/package.xml``); ``hardware_sim/common/model_sources.py`` derives the WAM file.
Each station adds its own hand and objects (``hardware_sim.<station>.models``).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from drake_slide.resources import package_xml

__all__ = ["PLANAR_HOLD", "WAM_URL", "make_parser", "planar_wam_positions"]

WAM_URL = "package://drake_slide/wam7.sdf"

# WAM joints (2, 3, 5) of the planar configuration [rad] (planning/pinch/arm3r.py).
PLANAR_HOLD = (math.pi / 2, math.pi / 2, 0.0)


def make_parser(plant: MultibodyPlant) -> Parser:
    """A parser that resolves ``package://drake_slide/...``."""
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(package_xml()))
    return parser


def planar_wam_positions(q146, *, q7: float = 0.0) -> np.ndarray:
    """The 7 WAM joint angles for planar joints (q1, q4, q6) (q2 = q3 = pi/2, q5 = 0)."""
    q146 = np.asarray(q146, dtype=float)
    out = np.zeros(q146.shape[:-1] + (7,))
    out[..., 0], out[..., 3], out[..., 5] = q146[..., 0], q146[..., 1], q146[..., 2]
    out[..., 1], out[..., 2], out[..., 4] = PLANAR_HOLD
    out[..., 6] = q7
    return out
