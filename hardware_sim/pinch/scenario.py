"""The simulated ERIN pinch station as data: one :class:`Scenario`, loaded from YAML.

As in Drake's ``examples/hardware_sim``, everything that configures a station run is a
field of :class:`Scenario` (nested dataclasses), every field carries a comment with its
meaning and units, named scenarios live in ``hardware_sim/scenarios/*.yaml`` and a
``--scenario-text`` string overrides any field::

    scenario = load_scenario(scenario_name="Default",
                             scenario_text="{contact: {friction: 0.16}}")

Units are SI (m, s, rad, kg, N, Hz) except fields whose name ends in ``_deg`` [deg].
Unknown keys are errors that name the key and list the valid fields.

Why the simulated friction differs from the planner's: the thesis measured
mu-hat = 0.34 but planned with an underestimated mu = 0.16 (Table 4.2, Sec. 4.7.1) and
saw *mild* undershoot, so the friction that acted while sliding was much closer to 0.16
than to 0.34 (a quasi-static mu-hat overstates kinetic pad friction). The station's
"true" mu defaults to 0.17, 6 % above the planner's 0.16: a plan made with 0.16 then
undershoots (more friction decelerates the slide sooner), which the iterative
replanning of Sec. 4.7.2 has to remove. It stays inside the planner's slip-onset margin
(``PlannerConfig.slip_margin``, at least 10 %: the planned slide still starts when the
real friction is that much higher; the planner's robust second solve raises it where
the rate limits allow, 0.28-0.47 on the default run), so the planned slides do start.
"""

# No "from __future__ import annotations": pydrake.common.yaml reads the field types of
# nested dataclasses from dataclasses.fields(), which must be real types, not strings.
import dataclasses
import math
import warnings
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig

from drake_slide.checks import as_float_array, check_in_range, check_positive
from drake_slide.params import check_yaml_fields, parse_yaml

__all__ = [
    "ContactConfig",
    "ControllerConfig",
    "ExecutorConfig",
    "FilterConfig",
    "GraspPlacement",
    "HandPose",
    "InitialConditions",
    "Scenario",
    "TimeInterval",
    "VisionConfig",
    "VisualizationConfig",
    "default_scenario_file",
    "dump_scenario",
    "load_named_scenario",
    "load_scenario",
    "named_scenarios_in",
    "scenario_names",
]


# Upper bounds of the scenario's durations, delays and sizes (documented limits: a run
# longer than MAX_DURATION or a delay beyond MAX_DELAY is a typo, not an experiment).
MAX_DURATION = 60.0  # simulated seconds of one run or interval [s]
MAX_HOLD = 10.0  # a hold before or after a plan [s]
MAX_DELAY = 0.5  # any one motion-capture delay [s]
MAX_INTERVALS = 1000  # occlusion intervals
MAX_FRICTION = 5.0  # Coulomb friction coefficient [-]
MAX_REACH = 2.0  # hand position in the plane of motion [m]


def _array(*values: float):
    return dataclasses.field(default_factory=lambda: np.array(values, dtype=float))


@dataclasses.dataclass
class ContactConfig:
    """Pad-object contact of the physics (hydroelastic patches, Sec. 4.6)."""

    # Coulomb friction coefficient between the pads and the object, the physics'
    # "true" value (static = kinetic, Sec. 2.2) [-]. 0.17 = 6 % above the planner's
    # 0.16, inside its slip-onset margin (>= 10 %); see the module notes.
    friction: float = 0.17
    # Hydroelastic modulus of the compliant pads [Pa] (the plate is rigid).
    pad_hydroelastic_modulus: float = 1.0e6
    # Tetrahedral mesh resolution hint of the compliant pads [m]. Measured on 2 cores:
    # 0.02 runs the station at about real time (CPU) and slides within 0.2 % of the
    # 1-DOF Coulomb estimate; 0.01 and 0.005 give the same slip to 0.05 % at 1.6x and
    # 2.5x the cost (``drake-slide bench --only 'station.*'``, scenario FinePatch).
    pad_resolution_hint: float = 0.02
    # Hunt-Crossley dissipation of the pads [s/m].
    pad_hunt_crossley_dissipation: float = 3.0

    def validate(self, path: str) -> None:
        # Bounds: friction of real pad materials stays below ~2 (rubber on glass); the
        # modulus spans foam (1e4 Pa) to hard plastic (1e10 Pa).
        check_in_range(f"{path}.friction", self.friction, 0.0, MAX_FRICTION, low_open=True)
        check_in_range(f"{path}.pad_hydroelastic_modulus", self.pad_hydroelastic_modulus,
                       1e3, 1e11)
        check_in_range(f"{path}.pad_resolution_hint", self.pad_resolution_hint, 1e-4, 0.1)
        check_in_range(f"{path}.pad_hunt_crossley_dissipation",
                       self.pad_hunt_crossley_dissipation, 0.0, 1e3)


@dataclasses.dataclass
class HandPose:
    """Pose of the finger contact frame F in the world plane of motion (Sec. 4.2)."""

    # Position of the pad centre in the world plane (the 3R base is the origin) [m].
    # The default puts WAM joints (1, 4, 6) near the middle of their ranges:
    # (-0.76, 1.40, 0.14) rad.
    x: float = 0.9
    y: float = 0.0
    # Angle of F's x-axis in the world plane [deg]; F's y-axis runs along the gripper
    # (planning/arm3r.py, finger_frame_angle).
    theta_deg: float = -45.0

    @property
    def pose(self) -> np.ndarray:
        """[x, y, theta] [m, m, rad]."""
        return np.array([self.x, self.y, math.radians(self.theta_deg)])

    def validate(self, path: str) -> None:
        as_float_array(path, [self.x, self.y, self.theta_deg])
        check_in_range(f"{path}.x", self.x, -MAX_REACH, MAX_REACH)
        check_in_range(f"{path}.y", self.y, -MAX_REACH, MAX_REACH)
        check_angle_deg(f"{path}.theta_deg", self.theta_deg)


@dataclasses.dataclass
class GraspPlacement:
    """Relative pose r_f^B of the finger contact frame in the object frame B (Sec. 4.2)."""

    # Pad centre in B (B at the object CM, x along the 0.12 m side) [m]. The defaults are
    # the thesis' one-shot example r_init = [-0.011 m, -0.022 m, 164 deg] (Sec. 4.7.1).
    x: float = -0.011
    y: float = -0.022
    # Angle of F relative to B [deg].
    theta_deg: float = 164.0

    @property
    def r_f_B(self) -> np.ndarray:
        """[x, y, theta] [m, m, rad]."""
        return np.array([self.x, self.y, math.radians(self.theta_deg)])

    def validate(self, path: str) -> None:
        as_float_array(path, [self.x, self.y, self.theta_deg])
        check_angle_deg(f"{path}.theta_deg", self.theta_deg)
        from drake_slide.params import PinchGraspParams
        from drake_slide.pinch import check_pad_on_plate

        params = PinchGraspParams()
        check_pad_on_plate(f"{path} = [{self.x:g} m, {self.y:g} m]", self.x, self.y,
                           params.patch_radius, params.object_size)


@dataclasses.dataclass
class InitialConditions:
    """Where the station starts: the hand pose and the object in the grasp."""

    # Initial hand (finger contact frame) pose; the arm starts there at rest, reached
    # by the 3R inverse kinematics with the elbow branch below.
    hand: HandPose = dataclasses.field(default_factory=HandPose)
    # Elbow branch of the inverse kinematics: +1 or -1 [-] (planning/arm3r.py).
    elbow: int = 1
    # Initial placement of the object in the grasp.
    grasp: GraspPlacement = dataclasses.field(default_factory=GraspPlacement)

    def validate(self, path: str) -> None:
        self.hand.validate(f"{path}.hand")
        self.grasp.validate(f"{path}.grasp")
        if self.elbow not in (1, -1):
            raise ValueError(f"{path}.elbow = {self.elbow!r} breaks 'elbow in (+1, -1)'")


@dataclasses.dataclass
class ControllerConfig:
    """The WAM joint controller (Sec. 4.7: PID-based joint control at 500 Hz).

    tau = sat_ff(ID(q, v, qdd_d)) + sat_fb(kp (q_d - q) + kd (v_d - v)), clipped to the
    joint effort limits; ID is the computed-torque feed-forward of a control model of
    the arm and gripper without the object.
    """

    # Control period [s] (500 Hz, Sec. 3.2.2 / 4.7).
    period: float = 0.002
    # Joint PD gains, joints 1-7 [N m/rad] and [N m s/rad] (libbarrett wam7w.conf).
    kp: np.ndarray = _array(900.0, 2500.0, 600.0, 500.0, 50.0, 50.0, 8.0)
    kd: np.ndarray = _array(10.0, 20.0, 5.0, 2.0, 0.5, 0.5, 0.05)
    # Saturation of the PD (feedback) torque, joints 1-7 [N m] (libbarrett
    # control_signal_limit; the feed-forward is added after it, as libbarrett adds
    # gravity compensation).
    feedback_torque_limits: np.ndarray = _array(25.0, 20.0, 15.0, 15.0, 5.0, 5.0, 5.0)
    # Add the computed-torque feed-forward (inverse dynamics of the control model) [-].
    feedforward: bool = True

    def validate(self, path: str) -> None:
        check_in_range(f"{path}.period", self.period, 1e-4, 0.1)
        for name in ("kp", "kd", "feedback_torque_limits"):
            values = as_float_array(f"{path}.{name}", getattr(self, name), (7,))
            if np.any(values < 0):
                raise ValueError(f"{path}.{name} = {values} breaks 'all entries >= 0'")
            setattr(self, name, values)


@dataclasses.dataclass
class TimeInterval:
    """A closed time interval [start, end] on the station clock [s]."""

    start: float = 0.0
    end: float = 0.0


@dataclasses.dataclass
class VisionConfig:
    """The OptiTrack motion capture of Sec. 3.2.1, tracking the object and the hand.

    A frame sampled at time t_k arrives at t_k + processing + network (+ spike):
    processing ~ N(mean, std) and network ~ N(mean, std), each clipped at zero (a
    negative draw is read as a clock-synchronisation artefact of the thesis'
    measurement; no data arrives before it was captured), plus, with probability
    ``spike_probability`` per frame, a spike ~ U(spike_delay_min, spike_delay_max).
    Delays are independent per frame, so a spiked frame arrives after newer ones.
    """

    # Camera frame rate [Hz] (Sec. 3.2.1: 360 Hz).
    rate: float = 360.0
    # Motive processing delay: mean and standard deviation [s] (0.2 ms +- 0.05 ms).
    processing_delay_mean: float = 0.2e-3
    processing_delay_std: float = 0.05e-3
    # Network delay Vision PC -> WAM PC: mean and standard deviation [s]
    # (0.065 ms +- 1.3 ms).
    network_delay_mean: float = 0.065e-3
    network_delay_std: float = 1.3e-3
    # Probability that a frame is held up by a rare delay spike [-].
    spike_probability: float = 0.002
    # Extra delay of a spiked frame, uniform in [min, max] [s] ("up to ~20 ms").
    spike_delay_min: float = 5e-3
    spike_delay_max: float = 20e-3
    # Marker noise of a tracked rigid body's position, per axis, standard deviation [m].
    position_noise_std: float = 0.5e-3
    # Orientation noise of a tracked body, per roll/pitch/yaw, standard deviation [rad]
    # (0.5 mm markers ~7 cm apart).
    orientation_noise_std: float = 0.005
    # Intervals in which the markers are occluded and no frame is produced [s].
    occlusions: list[TimeInterval] = dataclasses.field(default_factory=list)
    # Fault model (all off by default). Dropouts: every ``dropout_period`` the markers
    # are lost for ``dropout_duration`` (no frames), at a phase drawn from the seed [s]
    # (0 = none).
    dropout_period: float = 0.0
    dropout_duration: float = 0.0
    # Outliers: with this probability per frame and body the tracked position jumps by
    # ``outlier_magnitude`` in a random direction (a mislabelled marker) [-], [m].
    outlier_probability: float = 0.0
    outlier_magnitude: float = 0.05

    @property
    def period(self) -> float:
        return 1.0 / self.rate

    def validate(self, path: str) -> None:
        check_in_range(f"{path}.rate", self.rate, 1.0, 10000.0)
        # Delays are non-negative (data never arrives before it is captured) and at most
        # MAX_DELAY; noise at most 5 cm / 0.5 rad (beyond that nothing can be tracked).
        for name in ("processing_delay_mean", "processing_delay_std", "network_delay_mean",
                     "network_delay_std", "spike_delay_min"):
            check_in_range(f"{path}.{name}", getattr(self, name), 0.0, MAX_DELAY)
        check_in_range(f"{path}.position_noise_std", self.position_noise_std, 0.0, 0.05)
        check_in_range(f"{path}.orientation_noise_std", self.orientation_noise_std, 0.0, 0.5)
        check_in_range(f"{path}.spike_probability", self.spike_probability, 0.0, 1.0)
        check_in_range(f"{path}.spike_delay_max", self.spike_delay_max, self.spike_delay_min,
                       MAX_DELAY)
        check_in_range(f"{path}.dropout_period", self.dropout_period, 0.0, MAX_DURATION)
        check_in_range(f"{path}.dropout_duration", self.dropout_duration, 0.0,
                       self.dropout_period if self.dropout_period > 0 else 0.0,
                       high_open=self.dropout_period > 0)
        check_in_range(f"{path}.outlier_probability", self.outlier_probability, 0.0, 1.0)
        check_in_range(f"{path}.outlier_magnitude", self.outlier_magnitude, 0.0, 1.0)
        if len(self.occlusions) > MAX_INTERVALS:
            raise ValueError(f"{path}.occlusions has {len(self.occlusions)} intervals, breaks "
                             f"'at most {MAX_INTERVALS}'")
        for i, interval in enumerate(self.occlusions):
            check_in_range(f"{path}.occlusions[{i}].start", interval.start, 0.0, MAX_DURATION)
            check_in_range(f"{path}.occlusions[{i}].end", interval.end, interval.start,
                           MAX_DURATION)


@dataclasses.dataclass
class FilterConfig:
    """The constant acceleration filter of Sec. 3.3 (drake_slide.caf)."""

    # Period of the filter's prediction, the control loop's [s] (500 Hz).
    period: float = 0.002
    # Buffer size m and number of newest samples fitted n (Sec. 3.3.2: m = n = 10) [-].
    m: int = 10
    n: int = 10
    # An estimate more than this after the newest sample is flagged stale [s].
    max_age: float = 0.05
    # Outlier rejection: a sample whose position is farther than this from the CAF's
    # prediction at its receive time is dropped, unless the previous
    # ``outlier_max_rejections`` samples were dropped too (then the jump is taken as
    # real) [m] (0 = off, the default: the thesis' filter has no gate).
    outlier_gate: float = 0.0
    outlier_max_rejections: int = 3
    # Also filter the hand's motion-capture samples (ports hand.*). Off by default: the
    # thesis measured the hand by the encoders and forward kinematics (Sec. 4.7.1), and
    # a second filter costs ~3 % of real time [-].
    estimate_hand: bool = False

    def validate(self, path: str) -> None:
        check_in_range(f"{path}.period", self.period, 1e-4, 0.1)
        if self.n < 3 or self.m < self.n:
            raise ValueError(f"{path}: (m, n) = ({self.m}, {self.n}) breaks 'm >= n >= 3'")
        if self.m > 1000:
            raise ValueError(f"{path}.m = {self.m} breaks 'm <= 1000'")
        check_in_range(f"{path}.max_age", self.max_age, 0.0, 1.0, low_open=True)
        check_in_range(f"{path}.outlier_gate", self.outlier_gate, 0.0, 1.0)
        check_in_range(f"{path}.outlier_max_rejections", self.outlier_max_rejections, 0, 100)


@dataclasses.dataclass
class ExecutorConfig:
    """How :class:`hardware_sim.pinch.executor.StationExecutor` runs plans."""

    # Hold at the start, before the first measurement, so the pads settle [s].
    initial_settle_time: float = 0.05
    # The slow move to a plan's start configuration: peak joint speed [rad/s] and
    # peak joint acceleration [rad/s^2] of its minimum-jerk profile (keeps the object
    # sticking: hand accelerations far below the friction limit mu (f_N1 + f_N2) / m).
    approach_max_velocity: float = 0.3
    approach_max_acceleration: float = 1.0
    # Hold after a plan before the final pose is measured [s].
    settle_time: float = 0.1
    # The object has left the grasp when its plane tilts more than this from the pad
    # plane [deg] or its mid-plane is more than ``grasp_loss_height`` from the pads' [m],
    # or the pad centre is off the plate.
    grasp_loss_tilt_deg: float = 20.0
    grasp_loss_height: float = 0.005
    # Period of the grasp-loss check during a simulation [s].
    grasp_check_period: float = 0.005
    # Smallest distance allowed between the object and the WAM's links along the
    # approach and the plan, checked before simulating with the object where the plan
    # puts it (a plate swept into the arm is knocked out of the grasp) [m].
    min_clearance: float = 0.005
    # Sample period of that check [s].
    clearance_check_period: float = 0.01
    # Longest hold for fresh vision when a measurement finds the estimate stale (a
    # dropout), in steps of filter.max_age [s]; still stale then, the loop stops.
    max_stale_wait: float = 0.5

    def validate(self, path: str) -> None:
        # Holds are bounded by MAX_HOLD (each simulated second costs ~1 s of CPU); the
        # approach speeds by the WAM's joint limits (~3 rad/s, Table 4.1 scale).
        check_in_range(f"{path}.initial_settle_time", self.initial_settle_time, 0.0, MAX_HOLD)
        check_in_range(f"{path}.approach_max_velocity", self.approach_max_velocity, 0.0, 3.0,
                       low_open=True)
        check_in_range(f"{path}.approach_max_acceleration", self.approach_max_acceleration,
                       0.0, 30.0, low_open=True)
        check_in_range(f"{path}.settle_time", self.settle_time, 0.0, MAX_HOLD)
        check_in_range(f"{path}.grasp_loss_tilt_deg", self.grasp_loss_tilt_deg, 0.0, 90.0,
                       low_open=True)
        check_positive(f"{path}.grasp_loss_height", self.grasp_loss_height)
        check_in_range(f"{path}.grasp_check_period", self.grasp_check_period, 0.0, 1.0,
                       low_open=True)
        check_in_range(f"{path}.min_clearance", self.min_clearance, 0.0, 0.5)
        check_in_range(f"{path}.clearance_check_period", self.clearance_check_period,
                       1e-4, 1.0)
        check_in_range(f"{path}.max_stale_wait", self.max_stale_wait, 0.0, MAX_HOLD)


@dataclasses.dataclass
class VisualizationConfig:
    """Meshcat: live view and saved replay."""

    # Serve a live Meshcat (prints its URL) [-].
    meshcat: bool = False
    # Record the run and write a self-contained HTML replay here ("" for none).
    replay_html: str = ""
    # Visualizer publish period [s].
    publish_period: float = 1.0 / 32.0

    def validate(self, path: str) -> None:
        check_in_range(f"{path}.publish_period", self.publish_period, 1e-3, 10.0)


@dataclasses.dataclass
class Scenario:
    """Everything that configures a run of the simulated ERIN pinch station (ch. 3-4)."""

    # Seed of every random draw (vision delays, spikes, noise) [-]; the same seed gives
    # the same numbers.
    random_seed: int = 0
    # Duration of a plain ``run`` of the station (holding the initial pose) [s].
    simulation_duration: float = 0.5
    # Height of the plane of motion (the WAM shoulder, DH frame 0) above the floor [m].
    plane_height: float = 0.9
    # The MultibodyPlant: discrete time step [s], contact model and approximation.
    # Patch contact needs hydroelastic and "lagged" (sap/similar chatter while sliding);
    # stiction_tolerance 1e-6 m/s keeps sticking creep ~0 (see shared/notes).
    plant_config: MultibodyPlantConfig = dataclasses.field(
        default_factory=lambda: MultibodyPlantConfig(
            time_step=0.001,
            stiction_tolerance=1e-6,
            contact_model="hydroelastic_with_fallback",
            discrete_contact_approximation="lagged",
        )
    )
    # Pad-object contact (friction, pad compliance and mesh).
    contact: ContactConfig = dataclasses.field(default_factory=ContactConfig)
    # Initial hand pose and object placement in the grasp.
    initial: InitialConditions = dataclasses.field(default_factory=InitialConditions)
    # WAM joint controller.
    controller: ControllerConfig = dataclasses.field(default_factory=ControllerConfig)
    # Motion capture: rate, delays, noise.
    vision: VisionConfig = dataclasses.field(default_factory=VisionConfig)
    # Constant acceleration filter.
    filter: FilterConfig = dataclasses.field(default_factory=FilterConfig)
    # Plan execution.
    executor: ExecutorConfig = dataclasses.field(default_factory=ExecutorConfig)
    # Meshcat.
    visualization: VisualizationConfig = dataclasses.field(
        default_factory=VisualizationConfig)

    def validate(self) -> None:
        """Raise ``ValueError`` naming the first field that is out of range."""
        if isinstance(self.random_seed, bool) or int(self.random_seed) != self.random_seed \
                or self.random_seed < 0:
            raise ValueError(f"random_seed = {self.random_seed!r} breaks 'integer >= 0'")
        check_in_range("simulation_duration", self.simulation_duration, 0.0, MAX_DURATION)
        check_in_range("plane_height", self.plane_height, 0.0, 5.0)
        config = self.plant_config
        check_in_range("plant_config.time_step", config.time_step, 1e-5, 0.01, low_open=True)
        check_plant_tolerances(config)
        if config.discrete_contact_approximation not in ("lagged", "sap", "similar"):
            raise ValueError(
                f"plant_config.discrete_contact_approximation = "
                f"{config.discrete_contact_approximation!r} breaks 'one of lagged, sap, "
                "similar' (tamsi is deprecated and ignores the arm's controllers)"
            )
        if "hydroelastic" not in config.contact_model:
            raise ValueError(
                f"plant_config.contact_model = {config.contact_model!r} breaks 'hydroelastic "
                "or hydroelastic_with_fallback' (point contact between flat pads and a plate "
                "is unusable, see shared/notes/drake-notes.md)"
            )
        for name, period in (("controller.period", self.controller.period),
                             ("filter.period", self.filter.period)):
            ratio = period / config.time_step
            if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
                raise ValueError(
                    f"{name} = {period:g} s breaks 'a whole multiple of plant_config.time_step"
                    f" = {config.time_step:g} s' (the control ticks must fall on plant steps)"
                )
        self.contact.validate("contact")
        self.initial.validate("initial")
        self.controller.validate("controller")
        self.vision.validate("vision")
        self.filter.validate("filter")
        self.executor.validate("executor")
        self.visualization.validate("visualization")


# --- loading --------------------------------------------------------------------------

# Longest --scenario-text accepted [characters].
MAX_SCENARIO_TEXT = 100_000


def check_plant_tolerances(config: MultibodyPlantConfig) -> None:
    """Range checks of the plant's tolerances before Drake sees them (Drake aborts)."""
    check_in_range("plant_config.stiction_tolerance", config.stiction_tolerance, 0.0, 1.0,
                   low_open=True)
    check_in_range("plant_config.penetration_allowance", config.penetration_allowance,
                   0.0, 1.0, low_open=True)
    check_in_range("plant_config.sap_near_rigid_threshold", config.sap_near_rigid_threshold,
                   0.0, 1.0)


def check_angle_deg(name: str, value: float) -> None:
    """Angles in degrees: finite, |value| <= 360, and a warning when they look like radians
    (0 < |value| <= 2 pi)."""
    check_in_range(name, value, -360.0, 360.0)
    if 0.0 < abs(value) <= 2 * math.pi + 1e-9:
        warnings.warn(f"{name} = {value:g} deg looks like radians (|value| <= 2 pi); angles "
                      "are in degrees in the scenario YAML", stacklevel=3)


def _check_keys(node, schema, path: str) -> None:
    check_yaml_fields(node, schema, path, what="scenario")


def _parse_yaml(text: str, what: str):
    return parse_yaml(text, what)


def default_scenario_file() -> Path:
    """The YAML file of the built-in named scenarios."""
    return Path(__file__).resolve().parent / "scenarios" / "pinch_station.yaml"


def scenario_names(filename: str | Path | None = None) -> list[str]:
    """Names of the scenarios in ``filename`` (default: the built-in file)."""
    return named_scenarios_in(Path(filename) if filename is not None
                              else default_scenario_file())


def named_scenarios_in(path: Path) -> list[str]:
    """Names of the scenarios (top-level keys) of the YAML file ``path``."""
    document = _parse_yaml(_read_text(path), f"scenario file {path}") or {}
    if not isinstance(document, dict):
        raise ValueError(f"scenario file {path} breaks 'a YAML mapping of named scenarios'")
    return list(document.keys())


def _read_text(path: Path) -> str:
    try:
        return Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError as err:
        raise ValueError(f"scenario file {path} is not UTF-8 text ({err.reason} at byte "
                         f"{err.start})") from None


def load_scenario(*, filename: str | Path | None = None, scenario_name: str = "Default",
                  scenario_text: str = "{}") -> Scenario:
    """Load a named scenario and apply the ``scenario_text`` override, then validate.

    ``filename`` defaults to the built-in ``scenarios/pinch_station.yaml``. Unknown keys
    raise ``ValueError`` naming the key and listing the valid fields.
    """
    path = Path(filename) if filename is not None else default_scenario_file()
    return load_named_scenario(Scenario, path, scenario_name, scenario_text)


def load_named_scenario(schema, path: Path, scenario_name: str, scenario_text: str):
    """The scenario ``scenario_name`` of the YAML file ``path`` as a ``schema`` dataclass
    (fields it leaves out keep the dataclass defaults), overridden by the YAML mapping
    ``scenario_text``, then ``validate()``d. Unknown names and keys raise ``ValueError``
    naming them and listing the valid ones."""
    document = _parse_yaml(_read_text(path), f"scenario file {path}") or {}
    if not isinstance(document, dict):
        raise ValueError(f"scenario file {path} breaks 'a YAML mapping of named scenarios'")
    if scenario_name not in document:
        raise ValueError(
            f"scenario_name = {scenario_name!r} is not in {path}; valid names are: "
            f"{sorted(document)}"
        )
    entry = document[scenario_name] or {}
    if not isinstance(entry, dict):
        raise ValueError(f"scenario {scenario_name!r} of {path} breaks 'a YAML mapping'")
    _check_keys(entry, schema, "")
    if len(scenario_text) > MAX_SCENARIO_TEXT:
        raise ValueError(f"scenario_text has {len(scenario_text)} characters, breaks "
                         f"'at most {MAX_SCENARIO_TEXT}'")
    override = _parse_yaml(scenario_text, "scenario_text") if scenario_text.strip() else {}
    if override is None:
        override = {}
    if not isinstance(override, dict):
        raise ValueError(f"scenario_text = {scenario_text!r} breaks 'a YAML mapping'")
    _check_keys(override, schema, "")
    scenario = yaml_load_typed(schema=schema, filename=str(path), child_name=scenario_name,
                               defaults=schema())
    if override:
        scenario = yaml_load_typed(schema=schema, data=scenario_text, defaults=scenario)
    scenario.validate()
    return scenario


def dump_scenario(scenario: Scenario) -> str:
    """The scenario as YAML text (loads back with ``load_scenario(scenario_text=...)``)."""
    return yaml_dump_typed(scenario)
