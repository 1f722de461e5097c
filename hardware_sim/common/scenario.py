"""What every station's scenario shares: the WAM controller, motion capture, CAF and
Meshcat settings, and loading named scenarios from YAML with overrides.

Each station (``hardware_sim.pinch``, ``hardware_sim.soft_catch``, ``hardware_sim.spring``)
defines its own top-level scenario dataclass from these parts and loads it with
:func:`load_named_scenario`. Units are SI unless a field name ends in ``_deg``.
"""

# No "from __future__ import annotations": pydrake.common.yaml reads the field types of
# nested dataclasses from dataclasses.fields(), which must be real types, not strings.
import dataclasses
import typing
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_typed

from drake_slide.checks import as_float_array, check_in_range, check_positive
from drake_slide.params import array_field

__all__ = [
    "ControllerConfig",
    "FilterConfig",
    "TimeInterval",
    "VisionConfig",
    "VisualizationConfig",
    "array_field",
    "load_named_scenario",
    "named_scenarios_in",
]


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

    @property
    def period(self) -> float:
        return 1.0 / self.rate

    def validate(self, path: str) -> None:
        check_in_range(f"{path}.rate", self.rate, 1.0, 10000.0)
        for name in ("processing_delay_mean", "processing_delay_std", "network_delay_std",
                     "position_noise_std", "orientation_noise_std", "spike_delay_min"):
            check_positive(f"{path}.{name}", getattr(self, name), allow_zero=True)
        check_in_range(f"{path}.network_delay_mean", self.network_delay_mean, -1.0, 1.0)
        check_in_range(f"{path}.spike_probability", self.spike_probability, 0.0, 1.0)
        check_in_range(f"{path}.spike_delay_max", self.spike_delay_max, self.spike_delay_min)
        for i, interval in enumerate(self.occlusions):
            check_in_range(f"{path}.occlusions[{i}].end", interval.end, interval.start)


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
    # Also filter the hand's motion-capture samples (ports hand.*). Off by default: the
    # thesis measured the hand by the encoders and forward kinematics (Sec. 4.7.1), and
    # a second filter costs ~3 % of real time [-].
    estimate_hand: bool = False

    def validate(self, path: str) -> None:
        check_in_range(f"{path}.period", self.period, 1e-4, 0.1)
        if self.n < 3 or self.m < self.n:
            raise ValueError(f"{path}: (m, n) = ({self.m}, {self.n}) breaks 'm >= n >= 3'")
        check_positive(f"{path}.max_age", self.max_age)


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
        check_positive(f"{path}.publish_period", self.publish_period)


# --- loading --------------------------------------------------------------------------

def _fields_of(schema) -> dict[str, object] | None:
    """Field name -> type of a dataclass or Drake config struct (None for leaves)."""
    if dataclasses.is_dataclass(schema):
        hints = typing.get_type_hints(schema)
        return {f.name: hints[f.name] for f in dataclasses.fields(schema)}
    fields = getattr(schema, "__fields__", None)
    if fields is not None:
        return {f.name: f.type for f in fields}
    return None


def _check_keys(node, schema, path: str) -> None:
    """Raise ``ValueError`` for a key that is not a field, listing the valid fields."""
    fields = _fields_of(schema)
    if fields is None or not isinstance(node, dict):
        origin = typing.get_origin(schema)
        if origin is list and isinstance(node, list):
            (item,) = typing.get_args(schema)
            for i, entry in enumerate(node):
                _check_keys(entry, item, f"{path}[{i}]")
        return
    for key, value in node.items():
        if key not in fields:
            where = f"'{path}.{key}'" if path else f"'{key}'"
            raise ValueError(
                f"scenario key {where} is not a field of {schema.__name__}; valid fields "
                f"are: {sorted(fields)}"
            )
        _check_keys(value, fields[key], f"{path}.{key}" if path else key)


def named_scenarios_in(path: Path) -> list[str]:
    """Names of the scenarios (top-level keys) of the YAML file ``path``."""
    return list((yaml.safe_load(Path(path).read_text()) or {}).keys())


def load_named_scenario(schema, path: Path, scenario_name: str, scenario_text: str):
    """The scenario ``scenario_name`` of the YAML file ``path`` as a ``schema`` dataclass
    (fields it leaves out keep the dataclass defaults), overridden by the YAML mapping
    ``scenario_text``, then ``validate()``d. Unknown names and keys raise ``ValueError``
    naming them and listing the valid ones."""
    document = yaml.safe_load(path.read_text()) or {}
    if scenario_name not in document:
        raise ValueError(
            f"scenario_name = {scenario_name!r} is not in {path}; valid names are: "
            f"{sorted(document)}"
        )
    _check_keys(document[scenario_name] or {}, schema, "")
    override = yaml.safe_load(scenario_text) if scenario_text.strip() else {}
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
