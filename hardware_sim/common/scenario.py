"""What every station's scenario shares: the WAM controller, motion capture, CAF and
Meshcat settings, and loading named scenarios from YAML with overrides.

Each station (``hardware_sim.pinch``, ``hardware_sim.soft_catch``, ``hardware_sim.spring``)
defines its own top-level scenario dataclass from these parts and loads it with
:func:`load_named_scenario`. Units are SI unless a field name ends in ``_deg``.
"""

# No "from __future__ import annotations": pydrake.common.yaml reads the field types of
# nested dataclasses from dataclasses.fields(), which must be real types, not strings.
import dataclasses
import math
import warnings
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_load_typed

from drake_slide.checks import as_float_array, check_in_range
from drake_slide.params import array_field, check_yaml_fields, parse_yaml

__all__ = [
    "MAX_DELAY",
    "MAX_DURATION",
    "MAX_FRICTION",
    "MAX_HOLD",
    "MAX_INTERVALS",
    "MAX_REACH",
    "ControllerConfig",
    "FilterConfig",
    "TimeInterval",
    "VisionConfig",
    "VisualizationConfig",
    "array_field",
    "check_seed",
    "check_angle_deg",
    "check_plant_tolerances",
    "load_named_scenario",
    "named_scenarios_in",
]


# Upper bounds of the scenarios' durations, delays and sizes (documented limits: a run
# longer than MAX_DURATION or a delay beyond MAX_DELAY is a typo, not an experiment).
MAX_DURATION = 60.0  # simulated seconds of one run or interval [s]
MAX_HOLD = 10.0  # a hold before or after a plan [s]
MAX_DELAY = 0.5  # any one motion-capture delay [s]
MAX_INTERVALS = 1000  # occlusion intervals
MAX_FRICTION = 5.0  # Coulomb friction coefficient [-]
MAX_REACH = 2.0  # hand position in the plane of motion [m]


def check_plant_tolerances(config) -> None:
    """Range checks of a MultibodyPlantConfig's tolerances before Drake sees them (Drake
    aborts on a non-positive stiction tolerance)."""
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
    kp: np.ndarray = array_field(900.0, 2500.0, 600.0, 500.0, 50.0, 50.0, 8.0)
    kd: np.ndarray = array_field(10.0, 20.0, 5.0, 2.0, 0.5, 0.5, 0.05)
    # Saturation of the PD (feedback) torque, joints 1-7 [N m] (libbarrett
    # control_signal_limit; the feed-forward is added after it, as libbarrett adds
    # gravity compensation).
    feedback_torque_limits: np.ndarray = array_field(25.0, 20.0, 15.0, 15.0, 5.0, 5.0, 5.0)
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
    # real and the filter restarts from it) [m] (0 = off, the default: the thesis' filter
    # has no gate).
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



def check_seed(value, path: str = "random_seed") -> None:
    """Raise ``ValueError`` unless a scenario's seed is an integer >= 0 (bools refused)."""
    if isinstance(value, bool) or int(value) != value or value < 0:
        raise ValueError(f"{path} = {value!r} breaks 'integer >= 0'")


# --- loading --------------------------------------------------------------------------

# Longest --scenario-text accepted [characters].
MAX_SCENARIO_TEXT = 100_000


def _read_text(path: Path) -> str:
    try:
        return Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError as err:
        raise ValueError(f"scenario file {path} is not UTF-8 text ({err.reason} at byte "
                         f"{err.start})") from None


def _document(path: Path) -> dict:
    document = parse_yaml(_read_text(path), f"scenario file {path}") or {}
    if not isinstance(document, dict):
        raise ValueError(f"scenario file {path} breaks 'a YAML mapping of named scenarios'")
    return document


def named_scenarios_in(path: Path) -> list[str]:
    """Names of the scenarios (top-level keys) of the YAML file ``path``."""
    return list(_document(path).keys())


def load_named_scenario(schema, path: Path, scenario_name: str, scenario_text: str):
    """The scenario ``scenario_name`` of the YAML file ``path`` as a ``schema`` dataclass
    (fields it leaves out keep the dataclass defaults), overridden by the YAML mapping
    ``scenario_text``, then ``validate()``d. YAML syntax errors, unknown names and keys,
    and values of the wrong type raise ``ValueError`` naming them (and listing the valid
    ones) before pydrake's loader sees the text."""
    document = _document(path)
    if scenario_name not in document:
        raise ValueError(
            f"scenario_name = {scenario_name!r} is not in {path}; valid names are: "
            f"{sorted(document)}"
        )
    entry = document[scenario_name] or {}
    if not isinstance(entry, dict):
        raise ValueError(f"scenario {scenario_name!r} of {path} breaks 'a YAML mapping'")
    check_yaml_fields(entry, schema, "", what="scenario")
    if len(scenario_text) > MAX_SCENARIO_TEXT:
        raise ValueError(f"scenario_text has {len(scenario_text)} characters, breaks "
                         f"'at most {MAX_SCENARIO_TEXT}'")
    override = parse_yaml(scenario_text, "scenario_text") if scenario_text.strip() else {}
    if override is None:
        override = {}
    if not isinstance(override, dict):
        raise ValueError(f"scenario_text = {scenario_text!r} breaks 'a YAML mapping'")
    check_yaml_fields(override, schema, "", what="scenario")
    scenario = yaml_load_typed(schema=schema, filename=str(path), child_name=scenario_name,
                               defaults=schema())
    if override:
        scenario = yaml_load_typed(schema=schema, data=scenario_text, defaults=scenario)
    scenario.validate()
    return scenario
