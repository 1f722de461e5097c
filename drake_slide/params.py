"""Typed parameter sets whose defaults are the thesis' tables.

* :class:`PinchGraspParams` is Table 4.2 (the two-fingered pinch system of ch. 4).
* :class:`ArmLimits` is Table 4.1 (velocity and acceleration limits of WAM joints 1, 4
  and 6) plus the joint position limits of the WAM manual (``spec/hardware-facts.md``).
* :class:`SpringGraspParams` is Table 5.1 (the identified spring fingers of ch. 5).

All are dataclasses that validate themselves on construction and after loading from
YAML (``pydrake.common.yaml``; unknown keys are errors). Units are SI.
"""

# No ``from __future__ import annotations`` here: pydrake's yaml_load_typed and
# yaml_dump_typed read ``dataclasses.fields(...).type`` and need real types, not strings.

import dataclasses
import math
from pathlib import Path
from typing import TypeVar

import numpy as np
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from drake_slide.checks import as_float_array, check_in_range, check_positive, check_spd

__all__ = [
    "ArmLimits",
    "PinchGraspParams",
    "SpringGraspParams",
    "array_field",
    "dump_params",
    "load_params",
]


def array_field(*values: float):
    """A dataclass field defaulting to ``np.array(values)`` (a fresh array per instance)."""
    return dataclasses.field(default_factory=lambda: np.array(values, dtype=float))


def _matrix(rows):
    return dataclasses.field(default_factory=lambda: np.array(rows, dtype=float))


@dataclasses.dataclass
class PinchGraspParams:
    """The two-fingered pinch grasp system, Table 4.2 (and App. B's gripper model)."""

    # Object mass m [kg].
    object_mass: float = 0.049
    # Object planar dimensions (length, width) [m].
    object_size: np.ndarray = array_field(0.12, 0.09)
    # Object inertia I about its centre of mass, about the plane normal [kg m^2].
    object_inertia: float = 2.78e-4
    # Angle alpha between the plane of motion and the horizontal plane [rad].
    plane_tilt: float = 0.0
    # Gravity constant g [m/s^2].
    gravity: float = 9.8
    # Gripper arm length L from the hinge to the finger (Fig. 4.9) [m].
    gripper_arm_length: float = 0.17
    # Spring location L_S from the hinge (Fig. 4.9) [m].
    spring_location: float = 0.05
    # Spring load S [N]; negative in the thesis' sign convention (it presses the top
    # finger down onto the object, like the out-of-plane gravity f_g = -m g cos(alpha)).
    spring_load: float = -7.0
    # Measured friction coefficient mu-hat between pads and object [-].
    measured_mu: float = 0.34
    # Friction coefficient used in planning mu [-] (deliberately underestimated).
    mu: float = 0.16
    # Radius a of the circular contact patches [m].
    patch_radius: float = 0.0254
    # Link lengths of the planar 3R arm made of WAM joints 1, 4 and 6 [m].
    link_lengths: np.ndarray = array_field(0.552, 0.303, 0.287)
    # Constant c of the maximum frictional moment s3 = c a mu |f_N| (App. B.2.2) [-].
    moment_constant: float = 0.63

    def __post_init__(self):
        self.validate()

    def validate(self) -> None:
        """Raise ``ValueError`` naming the first field that is out of range."""
        for name in (
            "object_mass",
            "object_inertia",
            "gravity",
            "gripper_arm_length",
            "spring_location",
            "measured_mu",
            "mu",
            "patch_radius",
            "moment_constant",
        ):
            check_positive(name, getattr(self, name))
        self.object_size = as_float_array("object_size", self.object_size, (2,))
        self.link_lengths = as_float_array("link_lengths", self.link_lengths, (3,))
        for name in ("object_size", "link_lengths"):
            values = getattr(self, name)
            if np.any(values <= 0):
                raise ValueError(f"{name} = {values} breaks 'all entries > 0'")
        check_in_range("plane_tilt", self.plane_tilt, -math.pi / 2, math.pi / 2, low_open=True,
                       high_open=True)
        check_in_range("spring_location", self.spring_location, high=self.gripper_arm_length)
        check_in_range("spring_load", self.spring_load, high=0.0, high_open=True)

    @property
    def out_of_plane_gravity(self) -> float:
        """Out-of-plane gravity on the object f_g = -m g cos(alpha) [N] (Sec. 4.6.1)."""
        return -self.object_mass * self.gravity * math.cos(self.plane_tilt)

    @property
    def mass_matrix(self) -> np.ndarray:
        """Planar mass matrix M = diag(m, m, I) of Eq. (4.13)."""
        return np.diag([self.object_mass, self.object_mass, self.object_inertia])

    @property
    def gravity_wrench(self) -> np.ndarray:
        """In-plane gravity wrench g = [0, -m g sin(alpha), 0] of Eq. (4.13) [N, N, N m]."""
        return np.array([0.0, -self.object_mass * self.gravity * math.sin(self.plane_tilt), 0.0])


@dataclasses.dataclass
class ArmLimits:
    """Limits of WAM joints 1, 4 and 6 used as a planar 3R arm.

    Velocity and acceleration limits are Table 4.1; position limits are the WAM
    manual's mechanical stops (``spec/hardware-facts.md``): J1 +-2.6, J4 [-0.9, 3.1],
    J6 +-1.6 rad.
    """

    # Joint position limits [rad] for joints (1, 4, 6).
    position_min: np.ndarray = array_field(-2.6, -0.9, -1.6)
    position_max: np.ndarray = array_field(2.6, 3.1, 1.6)
    # Joint velocity limits [rad/s] (Table 4.1).
    velocity_min: np.ndarray = array_field(-2.0, -5.0, -20.0)
    velocity_max: np.ndarray = array_field(2.0, 5.0, 20.0)
    # Joint acceleration limits [rad/s^2] (Table 4.1).
    acceleration_min: np.ndarray = array_field(-12.0, -80.0, -100.0)
    acceleration_max: np.ndarray = array_field(12.0, 80.0, 100.0)

    def __post_init__(self):
        self.validate()

    def validate(self) -> None:
        """Raise ``ValueError`` when a limit has the wrong shape or min >= max."""
        for kind in ("position", "velocity", "acceleration"):
            low = as_float_array(f"{kind}_min", getattr(self, f"{kind}_min"), (3,))
            high = as_float_array(f"{kind}_max", getattr(self, f"{kind}_max"), (3,))
            setattr(self, f"{kind}_min", low)
            setattr(self, f"{kind}_max", high)
            for i in range(3):
                if not low[i] < high[i]:
                    raise ValueError(
                        f"{kind}_min[{i}] = {low[i]} breaks '{kind}_min < {kind}_max = {high[i]}'"
                    )
        for kind in ("velocity", "acceleration"):
            low, high = getattr(self, f"{kind}_min"), getattr(self, f"{kind}_max")
            if np.any(low >= 0) or np.any(high <= 0):
                raise ValueError(
                    f"{kind} limits [{low}, {high}] break 'min < 0 < max' (the arm must be able "
                    "to stop)"
                )

    def scaled(self, factor: float) -> "ArmLimits":
        """Velocity and acceleration limits scaled by ``factor`` (positions unchanged)."""
        check_in_range("factor", factor, 0.0, 1.0, low_open=True)
        return ArmLimits(
            position_min=self.position_min.copy(),
            position_max=self.position_max.copy(),
            velocity_min=factor * self.velocity_min,
            velocity_max=factor * self.velocity_max,
            acceleration_min=factor * self.acceleration_min,
            acceleration_max=factor * self.acceleration_max,
        )


@dataclasses.dataclass
class SpringGraspParams:
    """Spring fingers of the planar ch. 5 system, Table 5.1 ("optimal" column).

    Finger i pushes with f_ci = K_i^H (p_0i^H - p_fi^H) (Eqs. 5.1, 5.37): its stiffness
    K_i^H and its rest (equilibrium) point p_0i^H are expressed in the hand frame H.
    """

    # Finger contact friction coefficient mu [-].
    mu: float = 0.2502
    # Stiffness of finger 1 in H [N/m] (2 x 2, symmetric positive definite).
    stiffness_1: np.ndarray = _matrix([[152.06, 0.0], [0.0, 101.1]])
    # Stiffness of finger 2 in H [N/m].
    stiffness_2: np.ndarray = _matrix([[150.23, 0.0], [0.0, 105.94]])
    # Rest point p_01 of finger 1 in H [m].
    rest_point_1: np.ndarray = array_field(-0.0255, 0.0397)
    # Rest point p_02 of finger 2 in H [m].
    rest_point_2: np.ndarray = array_field(0.0006, 0.0412)

    def __post_init__(self):
        self.validate()

    @classmethod
    def initial_guess(cls) -> "SpringGraspParams":
        """Table 5.1's "initial guess" column (the identification's starting point)."""
        return cls(
            mu=0.24,
            stiffness_1=np.diag([150.0, 100.0]),
            stiffness_2=np.diag([150.0, 100.0]),
            rest_point_1=np.array([-0.025, 0.04]),
            rest_point_2=np.array([0.0, 0.04]),
        )

    def validate(self) -> None:
        """Raise ``ValueError`` for non-positive mu, non-SPD stiffness or bad shapes."""
        check_positive("mu", self.mu)
        for i in (1, 2):
            k = as_float_array(f"stiffness_{i}", getattr(self, f"stiffness_{i}"), (2, 2))
            check_spd(f"stiffness_{i}", k)
            setattr(self, f"stiffness_{i}", k)
            p = as_float_array(f"rest_point_{i}", getattr(self, f"rest_point_{i}"), (2,))
            setattr(self, f"rest_point_{i}", p)

    @property
    def stiffnesses(self) -> tuple[np.ndarray, np.ndarray]:
        return self.stiffness_1, self.stiffness_2

    @property
    def rest_points(self) -> tuple[np.ndarray, np.ndarray]:
        return self.rest_point_1, self.rest_point_2


T = TypeVar("T")


def load_params(schema: type[T], *, filename: str | Path | None = None, data: str | None = None,
                child_name: str | None = None) -> T:
    """Load a parameter dataclass from YAML, starting from its defaults, and validate it.

    Exactly one of ``filename`` or ``data`` is given. Unknown keys raise ``RuntimeError``
    from pydrake naming them; out-of-range values raise ``ValueError``.
    """
    if (filename is None) == (data is None):
        raise ValueError("load_params needs exactly one of filename= or data=")
    kwargs = dict(schema=schema, defaults=schema(), child_name=child_name)
    if filename is not None:
        result = yaml_load_typed(filename=str(filename), **kwargs)
    else:
        result = yaml_load_typed(data=data, **kwargs)
    result.validate()
    return result


def dump_params(params) -> str:
    """Dump a parameter dataclass as YAML text (round-trips through :func:`load_params`)."""
    return yaml_dump_typed(params)
