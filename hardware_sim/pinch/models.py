"""Load the pinch station's models (WAM, pinch gripper, laminar object) into a plant.

Models are loaded only by ``package://drake_slide/<file>`` URLs (the package is
``models/package.xml``). The composition is fixed, as on the real ERIN testbed:

* the WAM's base frame (DH frame 0, at the shoulder) is welded to the world at height
  ``plane_height`` with no rotation, so the world x-y axes are the 3R model's
  (``planning.pinch.arm3r.Arm3R`` with ``base_xy = (0, 0)``, ``base_angle = 0``) and the plane
  of motion is z = ``plane_height``;
* the gripper frame G is welded to the WAM's ``tool_mount`` frame (on link 7);
* the object is a free body; its default pose is set by the station from the scenario.

See ``hardware_sim/pinch/model_sources.py`` (gripper, plate) and
``hardware_sim/common/model_sources.py`` (WAM) for how every number was derived.
"""

from __future__ import annotations

import dataclasses
import math

from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex

from hardware_sim.common.models import WAM_URL, make_parser
from hardware_sim.pinch import model_sources
from planning.pinch.arm3r import Arm3R

__all__ = [
    "EXACT_LINK_LENGTHS",
    "GRIPPER_URL",
    "OBJECT_URL",
    "PLATE_THICKNESS",
    "StationModels",
    "add_station_models",
    "exact_arm3r",
]

GRIPPER_URL = "package://drake_slide/pinch_gripper.sdf"
OBJECT_URL = "package://drake_slide/laminar_object.sdf"

# The 3R link lengths of the DH table [m]: sqrt(0.55^2 + 0.045^2), sqrt(0.30^2 +
# 0.045^2), and the pad centre 0.287 m from the joint-6 axis. Table 4.2 rounds the
# first two to 0.552 and 0.303.
EXACT_LINK_LENGTHS = (math.hypot(0.55, 0.045), math.hypot(0.30, 0.045),
                      0.06 + model_sources.GRIPPER_PAD_OFFSET)
PLATE_THICKNESS = model_sources.PLATE_THICKNESS


@dataclasses.dataclass(frozen=True)
class StationModels:
    """Model instances of the station plant."""

    wam: ModelInstanceIndex
    gripper: ModelInstanceIndex
    # None in a control plant (the controller's model has no object).
    object: ModelInstanceIndex | None


def add_station_models(plant: MultibodyPlant, *, plane_height: float,
                       with_object: bool = True) -> StationModels:
    """Add the WAM, the gripper and (optionally) the object to ``plant`` (not finalized)."""
    parser = make_parser(plant)
    (wam,) = parser.AddModelsFromUrl(WAM_URL)
    (gripper,) = parser.AddModelsFromUrl(GRIPPER_URL)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("wam_base", wam),
                     RigidTransform([0.0, 0.0, float(plane_height)]))
    plant.WeldFrames(plant.GetFrameByName("tool_mount", wam),
                     plant.GetFrameByName("gripper_base", gripper), RigidTransform())
    obj = None
    if with_object:
        (obj,) = parser.AddModelsFromUrl(OBJECT_URL)
    return StationModels(wam=wam, gripper=gripper, object=obj)


def exact_arm3r(**kwargs) -> Arm3R:
    """The 3R model with the plant's exact (DH) link lengths, base at the world origin."""
    return Arm3R(link_lengths=EXACT_LINK_LENGTHS, **kwargs)
