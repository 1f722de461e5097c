"""drake_slide: mechanics of in-hand sliding regrasps (J. Shi, Northwestern 2018).

Pure functions on numpy arrays (AutoDiffXd- and dual-number-safe where planners
differentiate them) and the parameter tables of the thesis:

* parameters: :class:`PinchGraspParams` (Table 4.2), :class:`ArmLimits` (Table 4.1),
  :class:`SpringGraspParams` (Table 5.1);
* ch. 4: limit surfaces (Sec. 4.3), the pinch-grasp contact model (Sec. 4.6, App. B),
  planar dynamics (Sec. 4.4), the analytic stick/slip pinch simulator, the 1-DOF
  template (Sec. 4.1);
* ch. 3: the constant acceleration filter (Sec. 3.3);
* ch. 5: spring fingers, single-finger contact mechanics, object mechanics and
  robustness (Secs. 5.1-5.5), the extruded object of Sec. 5.7.

Planners live in ``planning``, Drake Systems in ``hardware_sim``; see README.md.
"""

from drake_slide.caf import CafPrediction, ConstantAccelerationFilter
from drake_slide.extruded_object import ExtrudedObject
from drake_slide.limit_surface import (
    GraspLimitSurface,
    is_sticking,
    limit_surface_wrench,
    sliding_direction,
    wrench_map,
)
from drake_slide.object_mechanics import (
    friction_pyramid,
    wrench_basis,
    wrench_cone_distance,
    wrench_cone_faces,
)
from drake_slide.one_dof import (
    OneDofPlan,
    check_theorem1,
    one_dof_plan,
    simulate_one_dof,
    theorem1_conditions,
    worst_case_error_reduction,
)
from drake_slide.params import (
    ArmLimits,
    PinchGraspParams,
    SpringGraspParams,
    dump_params,
    load_params,
)
from drake_slide.pinch import (
    PinchGrasp,
    gamma_max,
    min_spring_force,
    numeric_limit_surface,
    pinch_limit_surfaces,
)
from drake_slide.pinch_sim import HandMotion, PinchSimResult, simulate_pinch
from drake_slide.planar_dynamics import (
    sliding_forward_dynamics,
    sliding_inverse_dynamics,
    sticking_wrench,
)
from drake_slide.spring_contact import (
    SlidingMechanics,
    anchor_velocity_for_sliding,
    sliding_mechanics,
)
from drake_slide.spring_finger import contact_force, normal_tangential_split, two_link_stiffness
from drake_slide.spring_simulation import simulate_planar_contacts

__all__ = [
    "ArmLimits",
    "CafPrediction",
    "ConstantAccelerationFilter",
    "ExtrudedObject",
    "GraspLimitSurface",
    "HandMotion",
    "OneDofPlan",
    "PinchGrasp",
    "PinchGraspParams",
    "PinchSimResult",
    "SlidingMechanics",
    "SpringGraspParams",
    "anchor_velocity_for_sliding",
    "check_theorem1",
    "contact_force",
    "dump_params",
    "friction_pyramid",
    "gamma_max",
    "is_sticking",
    "limit_surface_wrench",
    "load_params",
    "min_spring_force",
    "normal_tangential_split",
    "numeric_limit_surface",
    "one_dof_plan",
    "pinch_limit_surfaces",
    "simulate_one_dof",
    "simulate_pinch",
    "simulate_planar_contacts",
    "sliding_direction",
    "sliding_forward_dynamics",
    "sliding_inverse_dynamics",
    "sliding_mechanics",
    "sticking_wrench",
    "theorem1_conditions",
    "two_link_stiffness",
    "worst_case_error_reduction",
    "wrench_basis",
    "wrench_cone_distance",
    "wrench_cone_faces",
    "wrench_map",
]
__version__ = "0.1.0"
