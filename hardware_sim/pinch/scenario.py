"""The simulated ERIN pinch station as data: one :class:`Scenario`, loaded from YAML.

As in Drake's ``examples/hardware_sim``, everything that configures a station run is a
field of :class:`Scenario` (nested dataclasses), every field carries a comment with its
meaning and units, named scenarios live in ``hardware_sim/pinch/scenarios/pinch_station.yaml`` and a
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
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed
from pydrake.multibody.plant import MultibodyPlantConfig

from drake_slide.checks import as_float_array, check_in_range, check_positive
from hardware_sim.common.scenario import (
    MAX_DURATION,
    MAX_FRICTION,
    MAX_HOLD,
    MAX_REACH,
    ControllerConfig,
    FilterConfig,
    TimeInterval,
    VisionConfig,
    VisualizationConfig,
    check_angle_deg,
    check_plant_tolerances,
    check_seed,
    load_named_scenario,
    named_scenarios_in,
)

__all__ = [
    "ContactConfig",
    "ControllerConfig",
    "ExecutorConfig",
    "FilterConfig",
    "GraspPlacement",
    "HandPose",
    "InitialConditions",
    "PlanningConfig",
    "Scenario",
    "SlideFeedbackConfig",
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
    # Hold still this long at each measurement and average the raw motion-capture frames
    # received meanwhile (0: the CAF's estimate at that instant, as before) [s]. At rest
    # the CAF barely smooths (its fit spans 10 frames): its estimate is off by ~0.45 mm
    # and ~0.3 deg (one sigma per axis, the marker noise of vision.*_noise_std); N frames
    # divide the marker noise by sqrt(N) (0.25 s at 360 Hz: 90 frames).
    measure_window: float = 0.0
    # Measure again after the move to a plan's start and, when the grasp moved more than
    # replan_tolerance [m] (or replan_tolerance_deg [deg]) from the pose the plan was made
    # for, plan once more from there (its own move is then short) before running it
    # (off by default). Why: the move itself shifts the object in the grasp, one-signed,
    # after the measurement the plan was made from (measured on 25 Dec: 0.1-0.6 mm in the
    # loop-compare grid's fast move, 0.03-0.16 mm at the default speeds).
    replan_after_approach: bool = False
    replan_tolerance: float = 1e-4
    replan_tolerance_deg: float = 0.1

    def validate(self, path: str) -> None:
        # Holds are bounded by MAX_HOLD (each simulated second costs about a second of
        # CPU or more); the approach speeds by the WAM's joint limits (~3 rad/s).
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
        check_in_range(f"{path}.measure_window", self.measure_window, 0.0, MAX_HOLD)
        check_in_range(f"{path}.replan_tolerance", self.replan_tolerance, 0.0, 0.05)
        check_in_range(f"{path}.replan_tolerance_deg", self.replan_tolerance_deg, 0.0, 90.0)


@dataclasses.dataclass
class SlideFeedbackConfig:
    """Feedback during the slide (:mod:`hardware_sim.pinch.slide_feedback`), off by default.

    At every control tick (``controller.period``, 500 Hz) during the planned sliding phase
    and ``stop_time`` after it, the hand acceleration is corrected from the estimate of
    r_f^B (CAF object pose, encoder hand pose): a friction-scale feed-forward
    delta_hat q_o_ddot,plan(t), delta_hat fitted online to the object's deviation from
    the plan (Eq. 4.16: while sliding the object's acceleration is the friction's, so a
    friction k times the planner's makes it k q_o_ddot,plan), plus a PD on the r_f^B
    error; mapped to WAM joints 1, 4, 6 and scaled down to the Table 4.1 limits. When the
    estimate is stale inside the window the correction decays back to the plan; after the
    window it is brought to rest where it is (offset kept).
    """

    # Put the feedback system in the station diagram and use it [-].
    enabled: bool = False
    # Natural frequency [rad/s] and damping ratio [-] of the PD law on each r_f^B axis.
    natural_frequency: float = 25.0
    damping_ratio: float = 0.8
    # Time constant of the low-pass filter on the error's finite difference [s].
    derivative_time_constant: float = 0.01
    # Prior standard deviation of the friction scale error delta = mu / mu_plan - 1 of
    # the online fit (its shrinkage toward 0) [-], and the bound on |delta_hat| [-].
    friction_scale_prior_std: float = 0.3
    max_friction_scale_error: float = 0.5
    # Noise of the r_f^B estimate the fit assumes, per sample [m].
    estimate_noise: float = 1e-3
    # Length that makes the angle comparable with positions in the fit [m].
    angle_length: float = 0.03
    # The window extends this long past the planned end of the slide ("the stop") [s].
    stop_time: float = 0.05
    # Before the slide, the error's offset is averaged over this long [s].
    lead_time: float = 0.03
    # Natural frequency of the critically damped decay of the correction back to the
    # plan when the estimate is stale (kept low so the grasp keeps sticking); after the
    # window the correction's rate alone is damped, at twice this [rad/s].
    decay_frequency: float = 6.0
    # An estimate older than this (or flagged stale by the filter) is not used [s].
    max_estimate_age: float = 0.02
    # Use the newest raw motion-capture sample (with the encoders' hand pose moved back
    # to its time) instead of the CAF prediction: the CAF's quadratic fit lags the
    # acceleration jumps at the slide's start and stop by millimetres [-].
    use_raw_vision: bool = True
    # Mean transport delay subtracted from a raw sample's arrival time [s] (Sec. 3.2.1).
    vision_delay: float = 0.3e-3
    # Also hold r_f^B with the PD in the sticking phases (before the slide: the start;
    # after the slide window: what the slide reached), so a slip there (the true friction
    # below what the plan's sticking needs) is fought [-].
    hold_in_sticking: bool = False
    # Time stamp of a raw sample: "arrival" (its arrival minus vision_delay, as on ERIN,
    # which had no capture time, Sec. 3.2.1) or "frame_counter" (frame number / the
    # camera rate + the camera-to-host clock offset, fitted as the smallest arrival -
    # number / rate seen: the delay's jitter no longer shifts the hand pose paired with
    # the sample) [-].
    vision_stamp: str = "arrival"
    # The camera frame rate for "frame_counter" [Hz] (Sec. 3.2: 360 Hz).
    vision_frame_rate: float = 360.0
    # Feedback law during the planned slide: "pd" (the PD above) or "tvlqr" (a
    # time-varying LQR on the sliding dynamics linearised about the plan,
    # hardware_sim.pinch.slide_lqr; the feed-forward, the stop window's PD, the limits and
    # the stale fallback are the same) [-].
    law: str = "pd"
    # TVLQR weights: an r_f^B error of lqr_error_scale [m] (angles times angle_length) is
    # worth a hand acceleration of lqr_effort [m/s^2]; the error left at the slide's
    # planned end weighs lqr_terminal_weight times that per second of slide [-]; d a_o /
    # d v is taken at no less than lqr_speed_floor of relative speed [m/s].
    lqr_error_scale: float = 1e-3
    lqr_effort: float = 1.0
    lqr_terminal_weight: float = 20.0
    lqr_speed_floor: float = 0.1
    # How a correction beyond a rate limit is saturated: "scale" (the whole correction
    # scaled down, its joint-space direction kept) or "task" (the joints' correction
    # within the limits whose hand acceleration is closest to the requested one,
    # weights 1, 1, saturation_length^2 on x, y, theta; joint 1 at its limit no longer
    # stops joints 4 and 6) [-].
    saturation: str = "scale"
    # The length that weighs the hand's angular acceleration against its linear one in
    # "task" saturation [m].
    saturation_length: float = 0.12
    # How the correction's rate is brought to rest after the window: "exponential" (damped
    # at 2 decay_frequency: its largest deceleration, 2 decay_frequency times the rate,
    # comes first, on top of the plan's own stop) or "ramp" (a constant deceleration over
    # 1 / decay_frequency: the same stopping distance, half the peak) [-].
    stop_profile: str = "exponential"
    # With stop_profile "ramp", the correction is at rest no later than this long after
    # the plan's end; less than executor.settle_time, so the measurement after the plan
    # sees no motion [s].
    stop_ramp_after_end: float = 0.08
    # With stop_profile "ramp", how long the brake lasts (None: 1 / decay_frequency, the
    # exponential's stopping distance; longer is gentler and moves the joints farther,
    # always ending by stop_ramp_after_end past the plan's end) [s].
    stop_ramp_time: float | None = None
    # Brake the correction short of the joints' mechanical stops (SlideFeedback
    # ._position_guarded): its offset stays after the slide and adds to where the plan
    # ends, and without the guard it drove joint 6 into its stop (false: as before
    # 25 Dec evening, to reproduce the earlier grids) [-].
    joint_stop_guard: bool = True

    def validate(self, path: str) -> None:
        for name in ("natural_frequency", "damping_ratio", "derivative_time_constant",
                     "friction_scale_prior_std", "max_friction_scale_error", "estimate_noise",
                     "angle_length", "decay_frequency", "max_estimate_age"):
            check_positive(f"{path}.{name}", getattr(self, name))
        if self.vision_stamp not in ("arrival", "frame_counter"):
            raise ValueError(f"{path}.vision_stamp = {self.vision_stamp!r} breaks 'one of "
                             "arrival, frame_counter'")
        check_positive(f"{path}.vision_frame_rate", self.vision_frame_rate)
        if self.saturation not in ("scale", "task"):
            raise ValueError(f"{path}.saturation = {self.saturation!r} breaks 'one of "
                             "scale, task'")
        if self.law not in ("pd", "tvlqr"):
            raise ValueError(f"{path}.law = {self.law!r} breaks 'one of pd, tvlqr'")
        for name in ("lqr_error_scale", "lqr_effort", "lqr_speed_floor", "saturation_length"):
            check_positive(f"{path}.{name}", getattr(self, name))
        check_positive(f"{path}.lqr_terminal_weight", self.lqr_terminal_weight, allow_zero=True)
        check_positive(f"{path}.stop_time", self.stop_time, allow_zero=True)
        check_positive(f"{path}.lead_time", self.lead_time, allow_zero=True)
        check_positive(f"{path}.vision_delay", self.vision_delay, allow_zero=True)
        if self.stop_profile not in ("exponential", "ramp"):
            raise ValueError(f"{path}.stop_profile = {self.stop_profile!r} breaks 'one of "
                             "exponential, ramp'")
        check_in_range(f"{path}.stop_ramp_after_end", self.stop_ramp_after_end, 0.0, MAX_HOLD)
        if self.stop_ramp_time is not None:
            check_in_range(f"{path}.stop_ramp_time", self.stop_ramp_time, 0.0, MAX_HOLD,
                           low_open=True)


# The plans' margin from the joints' stops when the slide feedback runs [rad]: with the
# planner's 0.05 the second regrasps' plans ended at joint 6's +-1.6 rad stop less 0.05
# and the correction, whose offset is kept after the slide, reached the stop (a first
# regrasp 21 mm / 21 deg off, traced to it); with 0.25 every plan of two 50-case grids
# (TVLQR, two regrasps; README, issue 14) was found and the stop guard never acted.
FEEDBACK_POSITION_MARGIN = 0.25


@dataclasses.dataclass
class PlanningConfig:
    """How the station's plans are computed (the planner itself is configured by
    :class:`planning.pinch.regrasp_program.PlannerConfig`; these are its station-wide
    choices)."""

    # The program rows' evaluation: "dual" (default) or "jax" (compiled; ~1.7x faster per
    # plan after the first plan of a process, which pays ~4-5 s; see PlannerConfig).
    evaluator: str = "dual"
    # The share of the Table 4.1 rate limits the plans may use (PlannerConfig.limit_scale;
    # None: the planner's default, 0.9). Lower leaves the slide feedback rate headroom
    # (README, issue 14: 0.7 with the TVLQR and task saturation) [-].
    limit_scale: float | None = None
    # The planner's friction prior (None: PinchGraspParams.mu, 0.16) and its sticking
    # margin (PlannerConfig.stick_margin; None: 0.15): for studying which true frictions
    # one plan covers (README, issue 14) [-].
    mu: float | None = None
    stick_margin: float | None = None
    # The planner's maximum frictional moment scaled by this (PinchGraspParams
    # .moment_constant x torsion_scale; None: 1): the model rotates ~28 % less than the
    # station's pads at equal friction (README, "How good is the analytic model?") [-].
    torsion_scale: float | None = None
    # The margin the plans keep from the joints' mechanical stops (PlannerConfig
    # .position_margin; None: the planner's 0.05 rad, or FEEDBACK_POSITION_MARGIN when the
    # slide feedback is on). More leaves the feedback's correction room: its offset stays
    # after the slide and adds to where the plan ends [rad].
    position_margin: float | None = None

    def validate(self, path: str) -> None:
        if self.position_margin is not None:
            check_in_range(f"{path}.position_margin", self.position_margin, 0.0, 1.0)
        if self.torsion_scale is not None:
            check_in_range(f"{path}.torsion_scale", self.torsion_scale, 0.1, 10.0)
        if self.limit_scale is not None:
            check_in_range(f"{path}.limit_scale", self.limit_scale, 0.1, 1.0)
        if self.mu is not None:
            check_in_range(f"{path}.mu", self.mu, 0.0, MAX_FRICTION, low_open=True)
        if self.stick_margin is not None:
            check_in_range(f"{path}.stick_margin", self.stick_margin, 0.0, 0.9)
        if self.evaluator not in ("dual", "jax"):
            raise ValueError(f"{path}.evaluator = {self.evaluator!r} breaks 'one of dual, jax'")
        if self.evaluator == "jax":
            import importlib.util

            if importlib.util.find_spec("jax") is None:
                raise ValueError(f"{path}.evaluator = 'jax' needs the jax package: "
                                 "pip install 'drake-slide[jax]'")

    def planner_config(self, *, feedback: bool = False):
        """The PlannerConfig these choices give (None for the planner's default);
        ``feedback``: the plans are for the slide feedback (``feedback.enabled``), so an
        unset ``position_margin`` is FEEDBACK_POSITION_MARGIN."""
        fields = {name: float(getattr(self, name))
                  for name in ("limit_scale", "stick_margin", "position_margin")
                  if getattr(self, name) is not None}
        if feedback and self.position_margin is None:
            fields["position_margin"] = FEEDBACK_POSITION_MARGIN
        if self.evaluator == "dual" and not fields:
            return None
        from planning.pinch.regrasp_program import PlannerConfig

        return PlannerConfig(evaluator=self.evaluator, **fields)

    def planner_params(self):
        """The planner's PinchGraspParams (None for the default prior)."""
        if self.mu is None and self.torsion_scale is None:
            return None
        from drake_slide.params import PinchGraspParams

        params = PinchGraspParams()
        changes = {}
        if self.mu is not None:
            changes["mu"] = float(self.mu)
        if self.torsion_scale is not None:
            changes["moment_constant"] = params.moment_constant * float(self.torsion_scale)
        return dataclasses.replace(params, **changes)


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
    # Feedback during the slide (off by default: open-loop plans, as in the thesis).
    feedback: SlideFeedbackConfig = dataclasses.field(default_factory=SlideFeedbackConfig)
    # Meshcat.
    visualization: VisualizationConfig = dataclasses.field(
        default_factory=VisualizationConfig)
    # The planner's station-wide choices.
    planning: PlanningConfig = dataclasses.field(default_factory=PlanningConfig)

    def validate(self) -> None:
        """Raise ``ValueError`` naming the first field that is out of range."""
        check_seed(self.random_seed)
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
        self.feedback.validate("feedback")
        if (self.feedback.stop_profile == "ramp"
                and not self.feedback.stop_ramp_after_end < self.executor.settle_time):
            raise ValueError(
                f"feedback.stop_ramp_after_end = {self.feedback.stop_ramp_after_end:g} s "
                f"breaks '< executor.settle_time = {self.executor.settle_time:g} s' (the hand "
                "must be at rest when the plan's result is measured)")
        self.visualization.validate("visualization")
        self.planning.validate("planning")


# --- loading --------------------------------------------------------------------------

def default_scenario_file() -> Path:
    """The YAML file of the built-in named scenarios."""
    return Path(__file__).resolve().parent / "scenarios" / "pinch_station.yaml"


def scenario_names(filename: str | Path | None = None) -> list[str]:
    """Names of the scenarios in ``filename`` (default: the built-in file)."""
    return named_scenarios_in(Path(filename) if filename is not None
                              else default_scenario_file())


def load_scenario(*, filename: str | Path | None = None, scenario_name: str = "Default",
                  scenario_text: str = "{}") -> Scenario:
    """Load a named scenario and apply the ``scenario_text`` override, then validate.

    ``filename`` defaults to the built-in ``scenarios/pinch_station.yaml``. Unknown keys
    raise ``ValueError`` naming the key and listing the valid fields.
    """
    path = Path(filename) if filename is not None else default_scenario_file()
    return load_named_scenario(Scenario, path, scenario_name, scenario_text)


def dump_scenario(scenario: Scenario) -> str:
    """The scenario as YAML text (loads back with ``load_scenario(scenario_text=...)``)."""
    return yaml_dump_typed(scenario)
