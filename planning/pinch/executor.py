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

__all__ = ["ExecutionResult", "RegraspExecutor", "SlideFeedbackReport"]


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
    # Anything else an executor wants to report (figures, logs).
    extra: dict = dataclasses.field(default_factory=dict)
    # The feedback during the slide, when the executor ran it (None: open loop).
    feedback: SlideFeedbackReport | None = None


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
