"""The executor interface of the iterative plan-and-execute loop (Sec. 4.7.2).

An executor runs a :class:`~planning.pinch.plan.DynamicRegraspPlan` on some "world" (the
analytic pinch simulator, or the MultibodyPlant station of ``hardware_sim``) and reports
what a sensor measured. The loop in :mod:`planning.pinch.iterate` only talks to this
interface, so any executor can drive it.
"""

from __future__ import annotations

import dataclasses
from typing import Protocol, runtime_checkable

import numpy as np

from planning.pinch.plan import DynamicRegraspPlan

__all__ = ["ExecutionResult", "ExecutionTrace", "RegraspExecutor", "SlideFeedbackReport"]


@dataclasses.dataclass
class ExecutionTrace:
    """Dense signals of one execution at every simulator step, on the plan's clock.

    ``q_hand`` is what the executor's own kinematics report (encoders + forward kinematics
    on the station), ``q_object`` and ``r_f_B`` are ground truth (simulation only).
    """

    # Sample times [s] (0 = start of the planned motion), shape (N,).
    t: np.ndarray
    # Finger contact frame [x, y, theta] in the world [m, m, rad], shape (N, 3).
    q_hand: np.ndarray
    # Object CM pose [x, y, theta] in the world [m, m, rad], shape (N, 3).
    q_object: np.ndarray
    # Relative pose r_f^B [m, m, rad], shape (N, 3), theta unwrapped.
    r_f_B: np.ndarray
    # Time derivative of q_hand [m/s, m/s, rad/s], shape (N, 3), when known.
    v_hand: np.ndarray | None = None

    def __post_init__(self):
        n = len(self.t)
        for name in ("q_hand", "q_object", "r_f_B", "v_hand"):
            value = getattr(self, name)
            if value is not None and np.shape(value) != (n, 3):
                raise ValueError(f"ExecutionTrace.{name} has shape {np.shape(value)}, "
                                 f"expected ({n}, 3) for {n} samples")


@dataclasses.dataclass
class SlideFeedbackReport:
    """What the feedback during the slide did in one execution (counts of control ticks)."""

    # Ticks that used the r_f^B estimate (closed loop).
    ticks_active: int
    # Ticks whose correction a Table 4.1 rate limit clipped.
    ticks_saturated: int
    # Ticks in the feedback window without a usable estimate (stale, too old, missing):
    # those ran the open-loop plan.
    ticks_stale: int
    # Switches from closed loop to the open-loop fallback inside the window.
    fallbacks: int
    # Largest r_f^B position error used and largest hand correction [m] (running
    # maxima of the station's feedback system since it was built).
    max_error_xy: float
    max_correction_xy: float
    # Rate of the feedback [Hz].
    rate_hz: float
    # Its law during the slide ("pd" or "tvlqr", feedback.law).
    law: str = "pd"
    # Ticks whose correction was braked short of a joint's mechanical stop.
    ticks_position_limited: int = 0

    @property
    def fell_back(self) -> bool:
        """True when some of the window ran open loop for want of an estimate."""
        return self.ticks_stale > 0

    def summary(self) -> dict:
        return {**dataclasses.asdict(self), "fell_back_to_open_loop": self.fell_back}


@dataclasses.dataclass
class ExecutionResult:
    """What happened when a plan was executed."""

    # False when the experiment failed (e.g. the object left the grasp); see reason.
    success: bool
    reason: str
    # Sample times on the plan's clock [s] (0 = start of the planned motion).
    t: np.ndarray
    # Relative pose r_f^B(t) as measured (sensor + filter) [m, m, rad], shape (N, 3).
    r_f_B_measured: np.ndarray
    # Final measured relative pose, used to replan [m, m, rad].
    final_r_f_B_measured: np.ndarray
    # Ground truth when the executor knows it (simulators do), else None.
    r_f_B_true: np.ndarray | None = None
    final_r_f_B_true: np.ndarray | None = None
    # Finger contact frame tracking error q_f,actual - q_f,planned per axis (Fig. 4.14):
    # mean absolute error and standard deviation [m, m, rad], or None if unknown.
    hand_tracking_mean_abs: np.ndarray | None = None
    hand_tracking_std: np.ndarray | None = None
    # Simulated seconds and wall-clock seconds the execution took.
    sim_time: float = 0.0
    wall_time: float = 0.0
    # Time at which the experiment failed, if it did [s].
    failure_time: float | None = None
    # Dense signals at every simulator step (simulating executors), else None.
    trace: ExecutionTrace | None = None
    # Measured object CM pose [x, y, theta] at the times ``t`` (vision + filter), or None.
    q_object_measured: np.ndarray | None = None
    # Seconds spent moving to the plan's start before it ran (station executors) [s].
    approach_duration: float = 0.0
    # Simulator time at which the plan's clock starts [s], when there is one simulator clock.
    station_time_plan_start: float | None = None
    # Fraction of the filter's estimates over the plan that were flagged stale, or None.
    vision_stale_fraction: float | None = None
    # WAM joints 1, 4, 6 tracking error over the plan: mean and max absolute [rad], or None.
    joint_tracking_mean_abs: np.ndarray | None = None
    joint_tracking_max_abs: np.ndarray | None = None
    # Stick/slip switching events of an event-based simulator (analytic executor).
    events: list = dataclasses.field(default_factory=list)
    # The feedback during the slide, when the executor ran it (None: open loop).
    feedback: SlideFeedbackReport | None = None

    def final_error(self, r_goal, *, truth: bool = True) -> np.ndarray:
        """Final relative pose minus ``r_goal`` [m, m, rad] (ground truth or measured)."""
        final = self.final_r_f_B_true if truth else self.final_r_f_B_measured
        if final is None:
            raise ValueError("this execution has no ground truth; use truth=False")
        return np.asarray(final, float) - np.asarray(r_goal, float)


@runtime_checkable
class RegraspExecutor(Protocol):
    """Runs plans and measures the relative pose of finger and object."""

    name: str

    def measure_relative_pose(self) -> np.ndarray:
        """The current measured r_f^B = [x, y, theta] [m, m, rad]."""
        ...

    def execute(self, plan: DynamicRegraspPlan) -> ExecutionResult:
        """Run ``plan`` from the current grasp; the world keeps the final state."""
        ...
