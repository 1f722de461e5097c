"""The soft-catch demo of thesis Sec. 3.4 as data: one :class:`SoftCatchScenario`.

Like :mod:`hardware_sim.pinch.scenario` (whose controller, vision, filter and visualisation
configs it reuses), every field carries a comment with its meaning and units, named
scenarios live in ``hardware_sim/scenarios/soft_catch.yaml`` and a ``scenario_text``
string overrides any field::

    scenario = load_soft_catch_scenario(scenario_text="{random_seed: 3}")

Units are SI (m, s, rad, kg, N, Hz) except fields whose name ends in ``_deg`` [deg].
World frame: z up, the WAM shoulder (DH frame 0) at (0, 0, ``shoulder_height``), the
robot facing +x.
"""

# No "from __future__ import annotations": pydrake.common.yaml reads the field types of
# nested dataclasses from dataclasses.fields(), which must be real types, not strings.
import dataclasses
import math
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed
from pydrake.multibody.plant import MultibodyPlantConfig

from drake_slide.checks import as_float_array, check_in_range, check_positive
from hardware_sim.common.scenario import (
    MAX_DURATION,
    ControllerConfig,
    FilterConfig,
    VisionConfig,
    VisualizationConfig,
    array_field,
    check_plant_tolerances,
    check_seed,
    load_named_scenario,
    named_scenarios_in,
)
from planning.catch.plan import STOP_MODES

__all__ = [
    "ArmConfig",
    "CatchConfig",
    "IkConfig",
    "PalmingConfig",
    "SoftCatchScenario",
    "SuccessConfig",
    "ThrowConfig",
    "WorkspaceConfig",
    "dump_soft_catch_scenario",
    "load_soft_catch_scenario",
    "soft_catch_scenario_file",
    "soft_catch_scenario_names",
]


def _check_vector(path: str, value, size: int, *, positive: bool = False) -> np.ndarray:
    values = as_float_array(path, value, (size,))
    if positive and np.any(values <= 0):
        raise ValueError(f"{path} = {values} breaks 'all entries > 0'")
    return values


@dataclasses.dataclass
class ThrowConfig:
    """The user's throw: the ball is held, swung and released into free flight.

    The thrower's hand (an external force on the ball, part of the environment, not of
    the robot) holds the ball still until ``hold_time``, then accelerates it uniformly
    for ``swing_duration`` to the release state, then lets go. The release state is the
    nominal one plus a seeded Gaussian perturbation (``random_seed``).
    """

    # Time the ball is held still before the swing [s].
    hold_time: float = 0.1
    # Duration of the uniform-acceleration swing that ends at the release [s].
    swing_duration: float = 0.12
    # Nominal ball centre at release, world frame [m].
    release_position: np.ndarray = array_field(1.06, 0.03, 1.38)
    # Nominal ball velocity at release, world frame [m/s].
    release_velocity: np.ndarray = array_field(-0.48, -0.08, 1.10)
    # Standard deviation of the release position perturbation, per axis [m].
    position_perturbation_std: float = 0.005
    # Standard deviation of the release velocity perturbation, per axis [m/s].
    velocity_perturbation_std: float = 0.02
    # The hand's grip: stiffness [N/m] and damping [N s/m] of its PD around the swing
    # (it also feeds forward the swing acceleration and the ball's weight).
    hand_stiffness: float = 200.0
    hand_damping: float = 7.0

    @property
    def release_time(self) -> float:
        """When the ball leaves the hand [s]."""
        return self.hold_time + self.swing_duration

    def validate(self, path: str) -> None:
        check_positive(f"{path}.hold_time", self.hold_time, allow_zero=True)
        check_positive(f"{path}.swing_duration", self.swing_duration)
        self.release_position = _check_vector(f"{path}.release_position",
                                              self.release_position, 3)
        self.release_velocity = _check_vector(f"{path}.release_velocity",
                                              self.release_velocity, 3)
        check_positive(f"{path}.position_perturbation_std", self.position_perturbation_std,
                       allow_zero=True)
        check_positive(f"{path}.velocity_perturbation_std", self.velocity_perturbation_std,
                       allow_zero=True)
        check_positive(f"{path}.hand_stiffness", self.hand_stiffness, allow_zero=True)
        check_positive(f"{path}.hand_damping", self.hand_damping, allow_zero=True)


@dataclasses.dataclass
class ArmConfig:
    """The WAM with the palm board: waiting pose, posture and the joint limits enforced."""

    # End-point (the ball-centre point one ball radius above the palm centre) while
    # waiting for the throw, world frame [m]. The palm is level, its flange axis along +x.
    wait_position: np.ndarray = array_field(0.85, 0.0, 1.30)
    # Nominal posture, joints 1-7 [rad]: the inverse kinematics' seed and the null-space
    # target of the redundant joint (palm level: q2 + q4 + q6 = pi/2 + 30 deg with the
    # bracket's pitch, q7 = pi/2).
    nominal_posture: np.ndarray = array_field(0.0, 0.62, 0.0, 1.6, 0.0, -0.13, math.pi / 2)
    # Joint velocity limits, joints 1-7 [rad/s]: Table 4.1 for joints 1, 4, 6 (2, 5, 20);
    # joints 2, 3 (no thesis value) at J2's theoretical no-load speed 3.5 rad/s; joints
    # 5, 7 as joint 6.
    velocity_limits: np.ndarray = array_field(2.0, 3.5, 3.5, 5.0, 20.0, 20.0, 20.0)
    # Joint acceleration limits, joints 1-7 [rad/s^2]: Table 4.1 for joints 4 and 6 (80,
    # 100); joints 1, 2, 3 at about 45 %, 90 % and 20 % of what their continuous torque
    # gives at the waiting posture, (tau_max - gravity) / M_ii = (69, 36, 168) (Table 4.1's
    # 12 for joint 1 was set for the stretched planar arm of ch. 4; joint 2 carries the
    # vertical catch); joints 5, 7 as joint 6.
    acceleration_limits: np.ndarray = array_field(30.0, 32.0, 30.0, 80.0, 100.0, 100.0, 100.0)
    # Margin kept from the mechanical position stops [rad].
    position_limit_margin: float = 0.05

    def validate(self, path: str) -> None:
        self.wait_position = _check_vector(f"{path}.wait_position", self.wait_position, 3)
        self.nominal_posture = _check_vector(f"{path}.nominal_posture",
                                             self.nominal_posture, 7)
        self.velocity_limits = _check_vector(f"{path}.velocity_limits",
                                             self.velocity_limits, 7, positive=True)
        self.acceleration_limits = _check_vector(f"{path}.acceleration_limits",
                                                 self.acceleration_limits, 7, positive=True)
        check_in_range(f"{path}.position_limit_margin", self.position_limit_margin, 0.0, 0.5)


@dataclasses.dataclass
class WorkspaceConfig:
    """Where the catch and rest points may be (Sec. 3.4: "go out of the workspace").

    A point is in the workspace when the wrist centre that puts the level palm's
    end-point there is between ``reach_min`` and ``reach_max`` from the shoulder, and the
    end-point is within the height band and in front of the robot.
    """

    # Wrist-centre distance from the shoulder: folded and stretched bounds [m] (the arm
    # stretches to 0.85 m).
    reach_min: float = 0.35
    reach_max: float = 0.80
    # End-point height band, world z [m].
    z_min: float = 0.72
    z_max: float = 1.9
    # Smallest end-point x (in front of the shoulder), world [m].
    x_min: float = 0.3
    # A catch is committed to only with its catch and rest points this far inside every
    # bound [m]; re-solved plans after the commit may use the margin (hysteresis).
    commit_margin: float = 0.03

    def validate(self, path: str) -> None:
        check_positive(f"{path}.reach_min", self.reach_min, allow_zero=True)
        check_in_range(f"{path}.reach_max", self.reach_max, self.reach_min, 0.855,
                       low_open=True)
        check_in_range(f"{path}.z_max", self.z_max, self.z_min, low_open=True)
        check_in_range(f"{path}.commit_margin", self.commit_margin, 0.0, 0.2)


@dataclasses.dataclass
class CatchConfig:
    """The catch: free-flight detection, the Eq. (3.1)-(3.4) replanning and Eq. (3.5)."""

    # Free flight once the z acceleration of the ball estimate is below -threshold
    # [m/s^2] ...
    free_flight_acceleration_threshold: float = 6.0
    # ... fitted over this many newest control-tick estimates [-] ...
    detection_window: int = 30
    # ... on this many consecutive ticks [-].
    detection_ticks: int = 3
    # The flight fit needs this many samples [-] and this time span [s] before a catch
    # trajectory is computed.
    min_fit_samples: int = 20
    min_fit_span: float = 0.05
    # Meet the ball this far above its centre (the end-point target of Eq. 3.3 is the
    # fitted ball centre plus this, in world z) [m]: the palm then presses into the ball by
    # about this much at the planned contact, so the contact forms just before the Eq.
    # (3.5) deceleration starts instead of the ball landing on an already decelerating
    # palm; it covers the arm's measured tracking lead (~1 ms, 2-3 mm at the contact
    # speed) and the estimate's residual error.
    contact_offset: float = 0.004
    # Shift the flight fit's sample times back by the vision's mean transport delay
    # (Sec. 3.2.1 measured it; the CAF stamps samples with their receive time, so its
    # estimate of a falling ball lags by delay x speed, ~2 mm at 2.5 m/s) [-].
    compensate_mean_delay: bool = True
    # Commit to a catch only when the contact is at least this far ahead [s] (a later
    # start would need ever larger accelerations) ...
    min_lead_time: float = 0.08
    # ... and at most this far ahead [s].
    max_lead_time: float = 1.0
    # Stop re-solving Eqs. (3.1)-(3.4) when the contact is less than this ahead [s]: the
    # last plan is followed to the contact (the estimate near contact is about to see the
    # palm's push).
    freeze_time: float = 0.06
    # While no catch is feasible yet, move the palm horizontally (at the waiting height)
    # by the x, y cubic of Eqs. (3.1)-(3.4) towards the ball's predicted state when it has
    # fallen ``preposition_drop`` [m] below the waiting height (an addition to Sec. 3.4: a
    # catch that must also make up a horizontal miss in the ~0.15 s lead time needs far
    # larger accelerations) [-] ...
    preposition: bool = True
    preposition_drop: float = 0.15
    # ... at most this far from the waiting position [m], with at most this
    # acceleration [m/s^2] and speed [m/s].
    preposition_radius: float = 0.15
    preposition_max_acceleration: float = 6.0
    preposition_max_speed: float = 0.6
    # Stopping distance d_stop of Eq. (3.5) [m] and how it is applied per axis: one of
    # "along_velocity" (all axes stop together after d_stop of travel) or "per_axis" (each
    # axis stops in d_stop, Eq. 3.5 as printed) (soft_catch_plan.StopTrajectory).
    d_stop: float = 0.35
    stop_mode: str = "along_velocity"
    # A failed catch stops the end-point at this deceleration [m/s^2] (d_stop would carry a
    # slow palm far out: it is the distance to stop a caught ball in).
    abort_deceleration: float = 8.0
    # Before committing, roll the joint reference out along the whole catch and stop and
    # refuse it if a joint would break its position limit or this fraction of its velocity
    # or acceleration limit (headroom for the replanning after the commit) [-].
    check_joint_limits: bool = True
    commit_limit_fraction: float = 0.85
    # Time step of that roll-out [s].
    rollout_step: float = 0.004

    def validate(self, path: str) -> None:
        check_positive(f"{path}.free_flight_acceleration_threshold",
                       self.free_flight_acceleration_threshold)
        for name, low in (("detection_window", 3), ("detection_ticks", 1),
                          ("min_fit_samples", 3)):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < low:
                raise ValueError(f"{path}.{name} = {value!r} breaks 'integer >= {low}'")
        check_positive(f"{path}.min_fit_span", self.min_fit_span, allow_zero=True)
        check_in_range(f"{path}.contact_offset", self.contact_offset, -0.02, 0.02)
        check_positive(f"{path}.min_lead_time", self.min_lead_time)
        check_in_range(f"{path}.max_lead_time", self.max_lead_time, self.min_lead_time)
        check_in_range(f"{path}.freeze_time", self.freeze_time, 0.0, self.min_lead_time)
        check_positive(f"{path}.preposition_drop", self.preposition_drop, allow_zero=True)
        check_positive(f"{path}.preposition_radius", self.preposition_radius, allow_zero=True)
        check_positive(f"{path}.preposition_max_acceleration",
                       self.preposition_max_acceleration)
        check_positive(f"{path}.preposition_max_speed", self.preposition_max_speed)
        check_positive(f"{path}.d_stop", self.d_stop)
        check_positive(f"{path}.abort_deceleration", self.abort_deceleration)
        if self.stop_mode not in STOP_MODES:
            raise ValueError(f"{path}.stop_mode = {self.stop_mode!r} breaks 'one of "
                             f"{STOP_MODES}'")
        check_in_range(f"{path}.commit_limit_fraction", self.commit_limit_fraction, 0.0, 1.0,
                       low_open=True)
        check_in_range(f"{path}.rollout_step", self.rollout_step, 1e-4, 0.05)


@dataclasses.dataclass
class PalmingConfig:
    """The palming PD law (Sec. 3.4): palm tilt from the ball's x, y error."""

    # Proportional gain [rad/m] and derivative gain [rad s/m] of the tilt.
    kp: float = 2.0
    kd: float = 1.2
    # Largest tilt of the palm from level [deg] and largest rate of change of the tilt
    # command [deg/s] (a step in the command would ask the wrist for an acceleration far
    # beyond its limits).
    max_tilt_deg: float = 15.0
    max_tilt_rate_deg: float = 120.0
    # Newest ticks fitted (a CAF-like quadratic) to get the error and its rate [-].
    error_window: int = 10

    def validate(self, path: str) -> None:
        check_positive(f"{path}.kp", self.kp, allow_zero=True)
        check_positive(f"{path}.kd", self.kd, allow_zero=True)
        check_in_range(f"{path}.max_tilt_deg", self.max_tilt_deg, 0.0, 45.0)
        check_positive(f"{path}.max_tilt_rate_deg", self.max_tilt_rate_deg)
        if int(self.error_window) != self.error_window or self.error_window < 3:
            raise ValueError(f"{path}.error_window = {self.error_window!r} breaks "
                             "'integer >= 3'")


@dataclasses.dataclass
class IkConfig:
    """End-point reference -> joint reference: resolved-acceleration kinematics.

    Each tick the joint reference (q_r, v_r) is integrated with
    qdd_r = J^+ (A_d + kd_x (V_d - J v_r) + kp_x e_X - Jdot v_r) + N (posture PD),
    J^+ the damped least-squares inverse of the end-point Jacobian (6 x 7), e_X the pose
    error of the reference kinematics, N the null-space projector.
    """

    # Pose-error gain [1/s^2] and velocity-error gain [1/s] for the position ...
    position_kp: float = 900.0
    position_kd: float = 60.0
    # ... and for the orientation.
    rotation_kp: float = 900.0
    rotation_kd: float = 60.0
    # Damping of the least-squares inverse [-] (units of the Jacobian's singular values).
    damping: float = 1e-3
    # Null-space posture PD towards arm.nominal_posture [1/s^2], [1/s].
    posture_kp: float = 25.0
    posture_kd: float = 10.0

    def validate(self, path: str) -> None:
        for name in ("position_kp", "position_kd", "rotation_kp", "rotation_kd",
                     "posture_kp", "posture_kd"):
            check_positive(f"{path}.{name}", getattr(self, name), allow_zero=True)
        check_positive(f"{path}.damping", self.damping)


@dataclasses.dataclass
class SuccessConfig:
    """When a catch counts as a success at the end of the run (simulation truth)."""

    # The ball's centre within this in-plane distance of the palm centre [m] ...
    centre_radius: float = 0.08
    # ... touching the palm: gap between the ball and the palm surface at most [m] ...
    max_gap: float = 0.002
    # ... and moving relative to the palm at most this fast [m/s].
    max_relative_speed: float = 0.05
    # A contact starts when that gap falls below 0 (penetration) [m]; the bounce is the
    # largest gap after the first contact.

    def validate(self, path: str) -> None:
        check_positive(f"{path}.centre_radius", self.centre_radius)
        check_positive(f"{path}.max_gap", self.max_gap)
        check_positive(f"{path}.max_relative_speed", self.max_relative_speed)


@dataclasses.dataclass
class SoftCatchScenario:
    """Everything that configures a run of the soft-catch demo (thesis Sec. 3.4)."""

    # Seed of every random draw (throw perturbation, vision delays, spikes, noise) [-].
    random_seed: int = 0
    # Simulated duration of the run [s].
    simulation_duration: float = 2.2
    # Height of the WAM shoulder (DH frame 0) above the floor [m].
    shoulder_height: float = 1.0
    # The MultibodyPlant: 1 ms steps; the compliant hydroelastic ball on the rigid board
    # with "lagged" (sap damps the ball's bounce to nothing: see soft_catch_models).
    plant_config: MultibodyPlantConfig = dataclasses.field(
        default_factory=lambda: MultibodyPlantConfig(
            time_step=0.001,
            contact_model="hydroelastic_with_fallback",
            discrete_contact_approximation="lagged",
        )
    )
    # The throw.
    throw: ThrowConfig = dataclasses.field(default_factory=ThrowConfig)
    # Waiting pose, posture and joint limits.
    arm: ArmConfig = dataclasses.field(default_factory=ArmConfig)
    # Workspace of the catch and rest points.
    workspace: WorkspaceConfig = dataclasses.field(default_factory=WorkspaceConfig)
    # Detection, replanning, deceleration.
    catch: CatchConfig = dataclasses.field(default_factory=CatchConfig)
    # Palming PD.
    palming: PalmingConfig = dataclasses.field(default_factory=PalmingConfig)
    # End-point -> joint reference.
    ik: IkConfig = dataclasses.field(default_factory=IkConfig)
    # Success criteria.
    success: SuccessConfig = dataclasses.field(default_factory=SuccessConfig)
    # WAM joint controller (500 Hz computed torque + PD, hardware_sim.common.controller).
    controller: ControllerConfig = dataclasses.field(default_factory=ControllerConfig)
    # Motion capture of the ball and the palm (Sec. 3.2.1 delays, spikes, noise).
    vision: VisionConfig = dataclasses.field(default_factory=VisionConfig)
    # The CAF estimator of the ball (Sec. 3.3); its period is the catch controller's.
    filter: FilterConfig = dataclasses.field(default_factory=FilterConfig)
    # Meshcat.
    visualization: VisualizationConfig = dataclasses.field(
        default_factory=VisualizationConfig)

    def validate(self) -> None:
        """Raise ``ValueError`` naming the first field that is out of range."""
        check_seed(self.random_seed)
        # At most MAX_DURATION simulated seconds (a catch is over in ~2 s).
        check_in_range("simulation_duration", self.simulation_duration, 0.0, MAX_DURATION,
                       low_open=True)
        check_in_range("shoulder_height", self.shoulder_height, 0.3, 3.0)
        config = self.plant_config
        check_in_range("plant_config.time_step", config.time_step, 1e-5, 0.005, low_open=True)
        check_plant_tolerances(config)
        if "hydroelastic" not in config.contact_model:
            raise ValueError(
                f"plant_config.contact_model = {config.contact_model!r} breaks "
                "'hydroelastic or hydroelastic_with_fallback' (the ball is a compliant "
                "hydroelastic sphere)")
        if config.discrete_contact_approximation not in ("lagged", "sap", "similar"):
            raise ValueError(
                f"plant_config.discrete_contact_approximation = "
                f"{config.discrete_contact_approximation!r} breaks 'one of lagged, sap, "
                "similar' (tamsi is deprecated and ignores the arm's controllers)")
        for name, period in (("controller.period", self.controller.period),
                             ("filter.period", self.filter.period)):
            ratio = period / config.time_step
            if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
                raise ValueError(
                    f"{name} = {period:g} s breaks 'a whole multiple of plant_config.time_step"
                    f" = {config.time_step:g} s' (the control ticks must fall on plant steps)")
        if abs(self.filter.period - self.controller.period) > 1e-12:
            raise ValueError(
                f"filter.period = {self.filter.period:g} s breaks '= controller.period = "
                f"{self.controller.period:g} s' (the catch controller runs at the CAF rate)")
        self.throw.validate("throw")
        self.arm.validate("arm")
        self.workspace.validate("workspace")
        self.catch.validate("catch")
        self.palming.validate("palming")
        self.ik.validate("ik")
        self.success.validate("success")
        self.controller.validate("controller")
        self.vision.validate("vision")
        self.filter.validate("filter")
        self.visualization.validate("visualization")
        if self.simulation_duration <= self.throw.release_time:
            raise ValueError(
                f"simulation_duration = {self.simulation_duration:g} s breaks '> "
                f"throw.release_time = {self.throw.release_time:g} s'")


def soft_catch_scenario_file() -> Path:
    """The YAML file of the built-in soft-catch scenarios."""
    return Path(__file__).resolve().parent / "scenarios" / "soft_catch.yaml"


def soft_catch_scenario_names(filename: str | Path | None = None) -> list[str]:
    """Names of the scenarios in ``filename`` (default: the built-in file)."""
    return named_scenarios_in(Path(filename) if filename is not None
                              else soft_catch_scenario_file())


def load_soft_catch_scenario(*, filename: str | Path | None = None,
                             scenario_name: str = "Default",
                             scenario_text: str = "{}") -> SoftCatchScenario:
    """Load a named soft-catch scenario, apply the ``scenario_text`` override, validate.

    Unknown keys raise ``ValueError`` naming the key and listing the valid fields.
    """
    path = Path(filename) if filename is not None else soft_catch_scenario_file()
    return load_named_scenario(SoftCatchScenario, path, scenario_name, scenario_text)


def dump_soft_catch_scenario(scenario: SoftCatchScenario) -> str:
    """The scenario as YAML text (loads back with ``scenario_text=``)."""
    return yaml_dump_typed(scenario)
