"""drake_slide: mechanics of in-hand sliding regrasps (J. Shi, Northwestern 2018).

Pure functions on numpy arrays (AutoDiffXd-safe where planners differentiate them) and
the parameter tables of the thesis. See README.md for the tour.
"""

from drake_slide.params import (
    ArmLimits,
    PinchGraspParams,
    SpringGraspParams,
    dump_params,
    load_params,
)

__all__ = [
    "ArmLimits",
    "PinchGraspParams",
    "SpringGraspParams",
    "dump_params",
    "load_params",
]
__version__ = "0.1.0"
