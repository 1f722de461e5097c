"""The chapter-5 Allegro spring station as data: one :class:`SpringScenario`, from YAML.

Like :mod:`hardware_sim.pinch.scenario` (whose WAM controller, vision, filter and
visualisation configs and YAML loading it reuses), every field carries a comment with
its meaning and units; named scenarios live in ``scenarios/spring_station.yaml`` beside
this module and a ``scenario_text`` string overrides any field::

    scenario = load_spring_scenario(scenario_name="Default",
                                    scenario_text="{contact: {finger_friction: 0.3}}")

Units are SI (m, s, rad, kg, N, Hz). Unknown keys are errors naming the key and listing
the valid fields; out-of-range values name the field, the value and the limit.

Frames. World: z up, the WAM shoulder (DH frame 0) at (0, 0, ``wam.shoulder_height``),
the table top at z = 0. The object frame B (the thesis' plane, ``drake_slide.
extruded_object``) has x_B = world +y, y_B = world +z (up) and z_B = world +x (the
extrusion axis, pointing away from the robot); its origin is at ``object_position`` on
the table top. The thesis' hand frame H (Sec. 5.7.1) has B's orientation (the hand only
translates) and is fixed to the palm at ``hand.frame_in_palm``; its origin is the
thesis' p_h. The programmed springs (Eq. 5.37) act on the fingertip sphere centres in
H; the in-plane part is Table 5.1's, the out-of-plane part (along z_H) is
``hand.out_of_plane_stiffness`` about the rest coordinate 0.
"""

# No "from __future__ import annotations": pydrake.common.yaml needs real field types.
import dataclasses
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed
from pydrake.multibody.plant import MultibodyPlantConfig

from drake_slide.checks import as_float_array, check_in_range, check_positive, check_spd
from drake_slide.extruded_object import ExtrudedObject
from hardware_sim.common.scenario import (
    ControllerConfig,
    FilterConfig,
    VisionConfig,
    VisualizationConfig,
    array_field,
    check_seed,
    load_named_scenario,
    named_scenarios_in,
)

__all__ = [
    "HandConfig",
    "IdentificationRunConfig",
    "RegraspRunConfig",
    "SpringContactConfig",
    "SpringScenario",
    "WamConfig",
    "dump_spring_scenario",
    "load_spring_scenario",
    "spring_scenario_file",
    "spring_scenario_names",
]


def _matrix(rows):
    return dataclasses.field(default_factory=lambda: np.array(rows, dtype=float))


@dataclasses.dataclass
class SpringContactConfig:
    """Contact of the physics: fingertip spheres on the object's sides (point contact) and
    the object's four base spheres on the table (point contact)."""

    # The simulated ("true") Coulomb friction between a fingertip and the object
    # (static = kinetic) [-]. Default: Table 5.1's identified mu.
    finger_friction: float = 0.2502
    # Friction between the object and the table, mu_e (Sec. 5.7.3.1: 1) [-].
    table_friction: float = 1.0
    # Point-contact stiffness of the fingertip spheres on the object's sides [N/m]
    # (penalty): 5e4 sinks the sphere centre 0.2 mm under 10 N, far stiffer than the
    # programmed springs (~150 N/m), which stay the compliance of the grasp.
    fingertip_contact_stiffness: float = 5.0e4
    # Point-contact stiffness of the object's four base spheres on the table [N/m]:
    # 2e5 sinks the base 0.013 mm under its weight.
    base_contact_stiffness: float = 2.0e5
    # Hunt-Crossley dissipation of every contact [s/m].
    hunt_crossley_dissipation: float = 5.0

    def validate(self, path: str) -> None:
        check_in_range(f"{path}.finger_friction", self.finger_friction, 0.0, 2.0, low_open=True)
        check_in_range(f"{path}.table_friction", self.table_friction, 0.0, 2.0, low_open=True)
        check_in_range(f"{path}.fingertip_contact_stiffness",
                       self.fingertip_contact_stiffness, 1e3, 1e7)
        check_positive(f"{path}.hunt_crossley_dissipation", self.hunt_crossley_dissipation,
                       allow_zero=True)
        check_in_range(f"{path}.base_contact_stiffness", self.base_contact_stiffness,
                       1e3, 1e8)


@dataclasses.dataclass
class HandConfig:
    """The Allegro hand's 333 Hz torque controller (Sec. 5.7.1, Eq. 5.37)."""

    # Control period [s]: ALLEGRO_CONTROL_TIME_INTERVAL = 0.003 s (333 Hz).
    period: float = 0.003
    # Fingers used as finger 1 (left, -x_B side) and finger 2 (right) [-]. With
    # x_B = palm y, the ring finger (palm y = -0.0435) is on the left.
    finger_1: str = "ring"
    finger_2: str = "index"
    # Programmed in-plane stiffnesses K_1^H, K_2^H [N/m] (2 x 2 SPD, H axes) and rest
    # points p_01^H, p_02^H [m]: Table 5.1's identified ("optimal") column.
    stiffness_1: np.ndarray = _matrix([[152.06, 0.0], [0.0, 101.1]])
    stiffness_2: np.ndarray = _matrix([[150.23, 0.0], [0.0, 105.94]])
    rest_point_1: np.ndarray = array_field(-0.0255, 0.0397)
    rest_point_2: np.ndarray = array_field(0.0006, 0.0412)
    # Where the spring force is applied: this far from the sphere centre towards the
    # object (finger 1: +x_H, finger 2: -x_H) [m]; the fingertip radius by default, so
    # the force acts at the expected contact point (see hardware_sim/spring/controller.py);
    # 0 applies it at the centre.
    contact_point_offset: float = 0.012
    # Stiffness along z_H (out of the plane) about z_H = 0 [N/m] (choice).
    out_of_plane_stiffness: float = 200.0
    # The thesis' H frame in the palm frame: origin [m] (x: towards the palm side, i.e.
    # down; y: across the fingers; z: along them). Chosen so that both fingers work
    # mid-range over the default regrasp (see hardware_sim/spring/station.py).
    frame_in_palm: np.ndarray = array_field(0.115, 0.0145, 0.085)
    # Joint PD of the fingers' null space (4 joints, 3-D spring) towards their
    # initial posture [N m/rad], [N m s/rad].
    null_space_kp: float = 0.05
    null_space_kd: float = 0.002
    # Joint PD holding the two parked fingers at ``parked_posture`` [N m/rad], [N m s/rad].
    parked_kp: float = 0.5
    parked_kd: float = 0.01
    # Parked posture of the middle finger (joints 4-7) and the thumb (12-15) [rad]:
    # the middle finger curled under the palm, the thumb folded against it.
    parked_middle: np.ndarray = array_field(0.0, 1.5, 1.5, 1.2)
    parked_thumb: np.ndarray = array_field(0.3, 0.0, 0.0, 0.0)
    # Add the fingers' gravity torques (of the controller's own model at the constant
    # commanded hand orientation) [-]. Default on: the Allegro's own controllers
    # compensate gravity, and without it the finger weights (~1.4 N per finger) act as
    # an unprogrammed downward force that the springs of Eq. 5.37 do not model.
    gravity_compensation: bool = True
    # Coulomb friction of every hand joint in the physics [N m] (0: none; the facts give
    # none). Applied as -f tanh(v / 0.01 rad/s), not known to the controller.
    joint_friction: float = 0.0

    def validate(self, path: str) -> None:
        check_in_range(f"{path}.period", self.period, 1e-4, 0.1)
        fingers = ("index", "middle", "ring")
        for name in ("finger_1", "finger_2"):
            if getattr(self, name) not in fingers:
                raise ValueError(f"{path}.{name} = {getattr(self, name)!r} breaks 'one of "
                                 f"{fingers}'")
        if self.finger_1 == self.finger_2:
            raise ValueError(f"{path}.finger_2 = {self.finger_2!r} breaks '!= finger_1'")
        if (self.finger_1, self.finger_2) != ("ring", "index"):
            raise ValueError(
                f"{path}.(finger_1, finger_2) = ({self.finger_1!r}, {self.finger_2!r}) breaks "
                "'(ring, index)': the left and right fingers around the object are the outer "
                "two")
        for i in (1, 2):
            k = as_float_array(f"{path}.stiffness_{i}", getattr(self, f"stiffness_{i}"), (2, 2))
            check_spd(f"{path}.stiffness_{i}", k)
            setattr(self, f"stiffness_{i}", k)
            p = as_float_array(f"{path}.rest_point_{i}", getattr(self, f"rest_point_{i}"), (2,))
            setattr(self, f"rest_point_{i}", p)
        check_in_range(f"{path}.contact_point_offset", self.contact_point_offset, 0.0, 0.03)
        check_in_range(f"{path}.out_of_plane_stiffness", self.out_of_plane_stiffness,
                       0.0, 1e4, low_open=True)
        self.frame_in_palm = as_float_array(f"{path}.frame_in_palm", self.frame_in_palm, (3,))
        for name in ("null_space_kp", "null_space_kd", "parked_kp", "parked_kd",
                     "joint_friction"):
            check_positive(f"{path}.{name}", getattr(self, name), allow_zero=True)
        self.parked_middle = as_float_array(f"{path}.parked_middle", self.parked_middle, (4,))
        self.parked_thumb = as_float_array(f"{path}.parked_thumb", self.parked_thumb, (4,))

    @property
    def stiffnesses(self) -> tuple[np.ndarray, np.ndarray]:
        return self.stiffness_1, self.stiffness_2

    @property
    def rest_points(self) -> tuple[np.ndarray, np.ndarray]:
        return self.rest_point_1, self.rest_point_2


@dataclasses.dataclass
class WamConfig:
    """The WAM carrying the hand: placement, inverse kinematics and its 500 Hz control."""

    # Height of the WAM shoulder (DH frame 0) above the table top [m].
    shoulder_height: float = 0.35
    # Posture the inverse kinematics stays near (joints 1-7) [rad].
    nominal_posture: np.ndarray = array_field(0.3, 1.6, -0.6, 1.25, 0.3, -1.15, -1.05)
    # Spacing of the inverse-kinematics knots along a hand path [s] (a cubic spline
    # through them is the joint reference).
    knot_period: float = 0.1
    # Joint-limit margin required at every knot [rad].
    position_limit_margin: float = 0.0
    # Rate of the integral correction of the joint reference [1/s] (libbarrett's PID
    # has an integral term; the shared controller is PD + feed-forward). 0: off.
    reference_integral_rate: float = 3.0
    # The 500 Hz joint controller (libbarrett gains, computed-torque feed-forward).
    controller: ControllerConfig = dataclasses.field(default_factory=ControllerConfig)

    def validate(self, path: str) -> None:
        check_in_range(f"{path}.shoulder_height", self.shoulder_height, 0.0, 1.5)
        self.nominal_posture = as_float_array(f"{path}.nominal_posture", self.nominal_posture,
                                              (7,))
        check_in_range(f"{path}.knot_period", self.knot_period, 0.005, 1.0)
        check_in_range(f"{path}.position_limit_margin", self.position_limit_margin, 0.0, 0.5)
        check_in_range(f"{path}.reference_integral_rate", self.reference_integral_rate, 0.0,
                       100.0)
        self.controller.validate(f"{path}.controller")


@dataclasses.dataclass
class IdentificationRunConfig:
    """The identification experiment of Sec. 5.7.2."""

    # Initial contact heights y_f1^B, y_f2^B of the manually placed grasp [m].
    initial_heights: np.ndarray = array_field(0.19, 0.19)
    # Hand travel in -y_B [m] and its duration [s] (minimum-jerk profile).
    travel: float = 0.15
    duration: float = 10.0
    # Samples recorded over the motion (encoders + FK, mocap of the object) [-].
    samples: int = 5000

    def validate(self, path: str) -> None:
        self.initial_heights = as_float_array(f"{path}.initial_heights",
                                              self.initial_heights, (2,))
        check_in_range(f"{path}.travel", self.travel, 0.0, 0.2, low_open=True)
        check_in_range(f"{path}.duration", self.duration, 0.1, 60.0)
        check_in_range(f"{path}.samples", self.samples, 10, 100000)


@dataclasses.dataclass
class RegraspRunConfig:
    """The robust regrasp S -> G of Sec. 5.7.3 (planned with the identified parameters)."""

    # Start S and goal G contact heights [y_f1^B, y_f2^B] [m].
    start: np.ndarray = array_field(0.1684, 0.169)
    goal: np.ndarray = array_field(0.055, 0.035)
    # T1 (sticking) and T2 (sliding) [s], kappa of (5.42) [s].
    sticking_time: float = 5.0
    sliding_time: float = 15.0
    kappa: float = 0.5
    # FCmap grid points per axis.
    grid_size: int = 60

    def validate(self, path: str) -> None:
        self.start = as_float_array(f"{path}.start", self.start, (2,))
        self.goal = as_float_array(f"{path}.goal", self.goal, (2,))
        check_in_range(f"{path}.sticking_time", self.sticking_time, 0.1, 60.0)
        check_in_range(f"{path}.sliding_time", self.sliding_time, 0.5, 120.0)
        check_positive(f"{path}.kappa", self.kappa)
        check_in_range(f"{path}.grid_size", self.grid_size, 10, 400)


@dataclasses.dataclass
class SpringScenario:
    """Everything that configures a run of the chapter-5 Allegro spring station."""

    # Seed of every random draw (vision delays, spikes, noise) [-].
    random_seed: int = 0
    # Duration of a plain ``run`` (holding the initial grasp) [s].
    simulation_duration: float = 0.3
    # Settling time after loading, before any motion [s] (the WAM reference integral
    # converges in ~1.5 s at its default rate; faster rates oscillate with the grasp).
    settle_time: float = 1.5
    # The MultibodyPlant. Point contact (every contact of this station is a sphere on a
    # flat face: fast, and exact for the planar model's point fingers); "lagged" at 1 ms.
    # The lagged approximation regularises friction itself (stiction_tolerance is for
    # TAMSI): sticking fingertips creep 0.85-1.3 um/s at 1 ms, < 1 um/s at 0.5 ms
    # (scenario FineStep; tests/test_spring_station.py).
    plant_config: MultibodyPlantConfig = dataclasses.field(
        default_factory=lambda: MultibodyPlantConfig(
            time_step=0.001,
            stiction_tolerance=1e-6,
            contact_model="point",
            discrete_contact_approximation="lagged",
        )
    )
    # Object frame B origin on the table top, world (x, y) [m].
    object_position: np.ndarray = array_field(0.85, 0.0)
    # Depth of the fingertip contacts along z_B from B's origin (0: mid-extrusion;
    # negative: towards the robot) [m].
    contact_depth: float = -0.012
    # The object (its sides are the model's; see hardware_sim/spring/models.py).
    extruded_object: ExtrudedObject = dataclasses.field(default_factory=ExtrudedObject)
    # Initial grasp: contact heights [y_f1^B, y_f2^B] [m]; the hand starts where both
    # forces are inside their cones (planning.spring.fcmap.initial_hand_position).
    initial_heights: np.ndarray = array_field(0.1684, 0.169)
    contact: SpringContactConfig = dataclasses.field(default_factory=SpringContactConfig)
    hand: HandConfig = dataclasses.field(default_factory=HandConfig)
    wam: WamConfig = dataclasses.field(default_factory=WamConfig)
    # Motion capture of the object and the hand (same delay model as the pinch station).
    vision: VisionConfig = dataclasses.field(default_factory=VisionConfig)
    filter: FilterConfig = dataclasses.field(default_factory=FilterConfig)
    identification: IdentificationRunConfig = dataclasses.field(
        default_factory=IdentificationRunConfig)
    regrasp: RegraspRunConfig = dataclasses.field(default_factory=RegraspRunConfig)
    visualization: VisualizationConfig = dataclasses.field(
        default_factory=VisualizationConfig)

    def validate(self) -> None:
        """Raise ``ValueError`` naming the first field that is out of range."""
        check_seed(self.random_seed)
        check_positive("simulation_duration", self.simulation_duration, allow_zero=True)
        check_in_range("settle_time", self.settle_time, 0.0, 10.0)
        config = self.plant_config
        check_in_range("plant_config.time_step", config.time_step, 1e-5, 0.005, low_open=True)
        if config.discrete_contact_approximation not in ("lagged", "sap", "similar"):
            raise ValueError(
                f"plant_config.discrete_contact_approximation = "
                f"{config.discrete_contact_approximation!r} breaks 'one of lagged, sap, similar'")
        if config.contact_model not in ("point", "hydroelastic_with_fallback"):
            raise ValueError(
                f"plant_config.contact_model = {config.contact_model!r} breaks 'point or "
                "hydroelastic_with_fallback' (the station's geometries have point-contact "
                "properties only)")
        for name, period in (("hand.period", self.hand.period),
                             ("wam.controller.period", self.wam.controller.period),
                             ("filter.period", self.filter.period)):
            ratio = period / config.time_step
            if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
                raise ValueError(
                    f"{name} = {period:g} s breaks 'a whole multiple of plant_config.time_step"
                    f" = {config.time_step:g} s'")
        self.object_position = as_float_array("object_position", self.object_position, (2,))
        check_in_range("contact_depth", self.contact_depth, -0.025, 0.025)
        self.extruded_object.validate()
        self.initial_heights = as_float_array("initial_heights", self.initial_heights, (2,))
        for i in (1, 2):
            try:
                self.extruded_object.check_contact_height(i, self.initial_heights[i - 1])
            except ValueError as err:
                raise ValueError(f"initial_heights[{i - 1}]: {err}") from None
        self.contact.validate("contact")
        self.hand.validate("hand")
        self.wam.validate("wam")
        self.vision.validate("vision")
        self.filter.validate("filter")
        self.identification.validate("identification")
        self.regrasp.validate("regrasp")
        self.visualization.validate("visualization")


def spring_scenario_file() -> Path:
    """The YAML file of the built-in named spring-station scenarios."""
    return Path(__file__).resolve().parent / "scenarios" / "spring_station.yaml"


def spring_scenario_names(filename: str | Path | None = None) -> list[str]:
    """Names of the scenarios in ``filename`` (default: the built-in file)."""
    return named_scenarios_in(Path(filename) if filename is not None else spring_scenario_file())


def load_spring_scenario(*, filename: str | Path | None = None, scenario_name: str = "Default",
                         scenario_text: str = "{}") -> SpringScenario:
    """Load a named scenario, apply the ``scenario_text`` override, validate."""
    path = Path(filename) if filename is not None else spring_scenario_file()
    return load_named_scenario(SpringScenario, path, scenario_name, scenario_text)


def dump_spring_scenario(scenario: SpringScenario) -> str:
    """The scenario as YAML text."""
    return yaml_dump_typed(scenario)
