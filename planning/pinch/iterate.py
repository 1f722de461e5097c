"""Iterative planning and execution (Secs. 4.7.2-4.7.3), and the analytic executor.

Each iteration measures r_f^B from an executor, replans to the same goal and executes
("essentially discrete-time one-step deadbeat feedback control", Sec. 4.7.2). The loop
only talks to the :class:`~planning.pinch.executor.RegraspExecutor` interface; the first
implementation, :class:`AnalyticExecutor`, runs plans on the analytic pinch simulator
with a "true" friction different from the planner's, hand-tracking error and
measurement noise, all seeded. The physics station (``hardware_sim.pinch.executor``) is the
second.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from drake_slide.checks import as_float_array, check_positive
from drake_slide.params import PinchGraspParams
from drake_slide.pinch_sim import HandMotion, simulate_pinch
from drake_slide.units import m_deg, mm_deg, wrap_angle
from planning.pinch.executor import ExecutionResult, ExecutionTrace, RegraspExecutor
from planning.pinch.plan import DynamicRegraspPlan

__all__ = [
    "AnalyticExecutor",
    "IterationRecord",
    "IterationReport",
    "MeasurementUnavailable",
    "iterate_regrasp",
    "pose_error",
]


class MeasurementUnavailable(RuntimeError):
    """An executor cannot measure the grasp now (e.g. its vision is stale): the loop stops
    instead of replanning from stale data."""


def pose_error(r, r_goal) -> np.ndarray:
    """r - r_goal with the angle wrapped to (-pi, pi] [m, m, rad]."""
    e = np.asarray(r, float) - np.asarray(r_goal, float)
    e[2] = math.remainder(e[2], 2 * math.pi)
    return e


@dataclasses.dataclass
class IterationRecord:
    """One plan-and-execute iteration."""

    index: int
    # Measured (and, when known, true) r_f^B before planning [m, m, rad].
    r_start_measured: np.ndarray
    r_start_true: np.ndarray | None
    plan_success: bool
    plan_reason: str
    planning_time: float
    phase_times: np.ndarray
    execution: ExecutionResult | None
    # Measured / true r_f^B after execution and their errors to the goal.
    r_end_measured: np.ndarray | None
    r_end_true: np.ndarray | None
    plan: DynamicRegraspPlan | None = None
    # Friction estimated from this execution (``iterate_regrasp(estimator=...)``), and
    # the friction the plan was made with [-].
    friction_estimate: object | None = None
    planned_mu: float | None = None
    # The estimated friction the loop planned with first and found no plan for (it then
    # planned with the prior, planned_mu); None when it did not fall back.
    no_plan_at_mu: float | None = None
    # With ``iterate_regrasp(replan_after_approach=...)``: the measured grasp after the
    # move to the first plan's start minus the one that plan was made from [m, m, rad],
    # and whether the loop planned again from there (r_start_* are then that pose's).
    approach_shift: np.ndarray | None = None
    replanned_after_approach: bool = False

    def error_before(self, r_goal) -> np.ndarray:
        ref = self.r_start_true if self.r_start_true is not None else self.r_start_measured
        return pose_error(ref, r_goal)

    def error_after(self, r_goal) -> np.ndarray | None:
        ref = self.r_end_true if self.r_end_true is not None else self.r_end_measured
        return None if ref is None else pose_error(ref, r_goal)


@dataclasses.dataclass
class IterationReport:
    """All iterations of one trial."""

    r_goal: np.ndarray
    records: list
    stopped_because: str

    @property
    def final_error(self) -> np.ndarray | None:
        for record in reversed(self.records):
            err = record.error_after(self.r_goal)
            if err is not None:
                return err
        return self.records[0].error_before(self.r_goal) if self.records else None

    def summary(self) -> dict:
        """JSON-ready per-iteration numbers (mm and degrees, labelled)."""
        rows = []
        for rec in self.records:
            before = rec.error_before(self.r_goal)
            after = rec.error_after(self.r_goal)
            rows.append({
                "iteration": rec.index,
                "plan_success": rec.plan_success,
                "plan_reason": rec.plan_reason,
                "planning_time_s": rec.planning_time,
                "phase_times_s": [float(v) for v in rec.phase_times],
                "error_before_mm_mm_deg": mm_deg(before),
                "error_after_mm_mm_deg": None if after is None else mm_deg(after),
                "execution_success": None if rec.execution is None else rec.execution.success,
                "execution_reason": None if rec.execution is None else rec.execution.reason,
                "sim_time_s": None if rec.execution is None else rec.execution.sim_time,
                "wall_time_s": None if rec.execution is None else rec.execution.wall_time,
            })
            # Only the loops that estimate or feed back report these (the open loop's rows
            # stay as they were).
            if rec.planned_mu is not None:
                rows[-1]["planned_mu"] = rec.planned_mu
            if rec.no_plan_at_mu is not None:
                rows[-1]["no_plan_at_mu"] = rec.no_plan_at_mu
            if rec.r_start_true is not None:
                # What the planner was given (error_before is of the true pose).
                rows[-1]["measured_error_before_mm_mm_deg"] = mm_deg(
                    pose_error(rec.r_start_measured, self.r_goal))
            if rec.approach_shift is not None:
                rows[-1]["approach_shift_mm_mm_deg"] = mm_deg(rec.approach_shift)
                rows[-1]["replanned_after_approach"] = rec.replanned_after_approach
            if rec.friction_estimate is not None:
                rows[-1]["friction_estimate"] = rec.friction_estimate.summary()
            if rec.execution is not None and rec.execution.feedback is not None:
                rows[-1]["feedback"] = rec.execution.feedback.summary()
        final = self.final_error
        return {
            "r_goal_m_m_deg": m_deg(self.r_goal),
            "stopped_because": self.stopped_because,
            "final_error_mm_mm_deg": None if final is None else mm_deg(final),
            "iterations": rows,
        }


def _combined_params(params: PinchGraspParams, estimates: list) -> PinchGraspParams:
    """``params`` with mu the inverse-variance mean of the identifiable estimates (and the
    newest identifiable torsion correction); ``params`` when there is none."""
    usable = [e for e in estimates if e is not None and e.identifiable
              and math.isfinite(e.sigma_mu) and e.sigma_mu > 0]
    if not usable:
        return params
    weights = np.array([1.0 / e.sigma_mu ** 2 for e in usable])
    mu = float(np.sum(weights * np.array([e.mu for e in usable])) / np.sum(weights))
    changes = {"mu": mu}
    torsion = [e for e in usable if e.torsion_identifiable and e.torsion_scale is not None]
    if torsion:
        changes["moment_constant"] = float(params.moment_constant * torsion[-1].torsion_scale)
    return dataclasses.replace(params, **changes)


def iterate_regrasp(
    executor: RegraspExecutor,
    r_goal,
    *,
    iterations: int = 3,
    planner=None,
    planner_kwargs: dict | None = None,
    stop_tolerance: tuple = (2e-4, math.radians(0.05)),
    progress=None,
    estimator=None,
    replan_after_approach: tuple | None = None,
) -> IterationReport:
    """Measure, replan to ``r_goal`` and execute, ``iterations`` times (Sec. 4.7.2).

    ``planner(r_init, r_goal, **planner_kwargs)`` defaults to
    :func:`planning.pinch.regrasp_program.plan_dynamic_regrasp`. The loop stops early when
    the measured grasp is within ``stop_tolerance`` of the goal (nothing left to plan),
    when planning fails (the record says why), when an execution fails, or when the
    executor cannot measure (:class:`MeasurementUnavailable`: no replanning from stale
    data).

    With ``estimator(result, plan, params) -> FrictionEstimate``
    (:func:`planning.pinch.friction_estimate.estimate_friction` on the observation) the
    friction is estimated after every execution and the next plan is made with the
    inverse-variance mean of the identifiable estimates so far
    (:func:`_combined_params`; the prior ``planner_kwargs["params"]`` until one is);
    when no plan exists with the estimate the prior is used again (said in the reason).

    With ``replan_after_approach = (position [m], angle [rad])`` and an executor that has
    ``approach(plan)`` (:meth:`hardware_sim.pinch.executor.StationExecutor.approach`),
    each plan's move to its start is made first and the grasp measured again; when it
    moved more than either tolerance from the pose the plan was made for, the loop plans
    once more from the new measurement (same friction) and runs that plan, whose own move
    is then short; if that plan fails the first one runs from where the object now is.
    """
    if not isinstance(executor, RegraspExecutor):
        raise ValueError(f"executor = {executor!r} does not implement RegraspExecutor")
    if iterations < 1:
        raise ValueError(f"iterations = {iterations} breaks 'iterations >= 1'")
    r_goal = as_float_array("r_goal", r_goal, (3,))
    if planner is None:
        from planning.pinch.regrasp_program import plan_dynamic_regrasp as planner
    planner_kwargs = dict(planner_kwargs or {})
    base_params = planner_kwargs.get("params")
    if estimator is not None and base_params is None:
        base_params = PinchGraspParams()
    records = []
    estimates = []
    stopped = f"completed {iterations} iterations"
    for k in range(iterations):
        try:
            r_meas = np.asarray(executor.measure_relative_pose(), float)
        except MeasurementUnavailable as error:
            stopped = (f"no fresh measurement before iteration {k}, not replanning from stale "
                       f"data: {error}")
            break
        r_true = getattr(executor, "true_relative_pose", lambda: None)()
        err = pose_error(r_meas, r_goal)
        if math.hypot(err[0], err[1]) < stop_tolerance[0] and abs(err[2]) < stop_tolerance[1]:
            stopped = f"measured grasp within tolerance of the goal before iteration {k}"
            break
        kwargs = dict(planner_kwargs)
        if estimator is not None:
            kwargs["params"] = _combined_params(base_params, estimates)
        start = time.perf_counter()
        no_plan_at_mu = None
        try:
            plan = planner(r_meas, r_goal, **kwargs)
            if (estimator is not None and not plan.success
                    and kwargs["params"] is not base_params):
                # The estimate asks for a plan the limits do not allow: plan with the prior.
                no_plan_at_mu = float(kwargs["params"].mu)
                kwargs["params"] = base_params
                plan = planner(r_meas, r_goal, **kwargs)
                plan.reason += "; planned with the prior friction (none with the estimate)"
        except ValueError as error:  # e.g. a measured grasp beyond gamma_max
            plan = None
            reason = str(error)
        planning_time = time.perf_counter() - start
        planned_mu = float(kwargs["params"].mu) if kwargs.get("params") is not None else None
        if plan is None or not plan.success:
            reason = reason if plan is None else plan.reason
            records.append(IterationRecord(k, r_meas, r_true, False, reason, planning_time,
                                           np.zeros(3), None, None, None,
                                           planned_mu=planned_mu, no_plan_at_mu=no_plan_at_mu))
            stopped = f"planning failed at iteration {k}"
            break
        shift, replanned = None, False
        approach = getattr(executor, "approach", None)
        try:
            if replan_after_approach is not None and approach is not None:
                approach(plan)
                r_now = None
                if getattr(executor, "grasp_lost", None) is None:  # else execute reports it
                    try:
                        r_now = np.asarray(executor.measure_relative_pose(), float)
                    except MeasurementUnavailable:
                        pass  # no fresh vision at the start: run the plan as made
                if r_now is not None:
                    shift = r_now - r_meas
                if shift is not None and (
                        math.hypot(shift[0], shift[1]) > replan_after_approach[0]
                        or abs(shift[2]) > replan_after_approach[1]):
                    start = time.perf_counter()
                    try:
                        again = planner(r_now, r_goal, **kwargs)
                    except ValueError:
                        again = None
                    planning_time += time.perf_counter() - start
                    if again is not None and again.success:
                        plan, replanned = again, True
                        r_meas = r_now
                        r_true = getattr(executor, "true_relative_pose", lambda: None)()
            result = executor.execute(plan)
        except ValueError as error:  # the executor refused the plan before running it
            records.append(IterationRecord(k, r_meas, r_true, False,
                                           f"the executor refused the plan: {error}",
                                           planning_time, plan.phase_times, None, None, None,
                                           plan, planned_mu=planned_mu,
                                           no_plan_at_mu=no_plan_at_mu))
            stopped = f"the executor refused the plan at iteration {k}"
            break
        except MeasurementUnavailable as error:  # executed, but its end cannot be measured
            r_end_true = getattr(executor, "true_relative_pose", lambda: None)()
            records.append(IterationRecord(k, r_meas, r_true, True, plan.reason, planning_time,
                                           plan.phase_times, None, None, r_end_true, plan,
                                           planned_mu=planned_mu, no_plan_at_mu=no_plan_at_mu))
            stopped = (f"no fresh measurement after iteration {k}, not replanning from stale "
                       f"data: {error}")
            break
        r_end_true = result.final_r_f_B_true
        estimate = None
        if estimator is not None and result.success:
            estimate = estimator(result, plan, kwargs["params"])
            estimates.append(estimate)
        records.append(IterationRecord(
            k, r_meas, r_true, True, plan.reason, planning_time, plan.phase_times, result,
            result.final_r_f_B_measured, r_end_true, plan, friction_estimate=estimate,
            planned_mu=planned_mu, no_plan_at_mu=no_plan_at_mu,
            approach_shift=shift, replanned_after_approach=replanned,
        ))
        if progress is not None:
            progress(k, records[-1])
        if not result.success:
            stopped = f"execution failed at iteration {k}: {result.reason}"
            break
    return IterationReport(r_goal=r_goal, records=records, stopped_because=stopped)


@dataclasses.dataclass
class AnalyticExecutorConfig:
    """Error sources of the analytic executor (all seeded)."""

    # The "true" friction coefficient of the simulated world (planner uses params.mu).
    true_mu: float = 0.17
    # Standard deviation of the hand-tracking error per axis [m, m, rad]: a smooth
    # random deviation (sum of sinusoids of 1-6 Hz) added to the planned hand motion,
    # faded in and out over fade_time so the grasp starts and ends at rest.
    tracking_error_std: tuple = (5e-4, 5e-4, math.radians(0.15))
    fade_time: float = 0.05
    # Standard deviation of the measurement noise of r_f^B per axis [m, m, rad].
    measurement_noise_std: tuple = (5e-4, 5e-4, math.radians(0.2))
    seed: int = 0
    # Friction held along the consistent slip direction after each slip onset until the
    # relative speed reaches this [m/s] (``simulate_pinch(onset_hold_speed=...)``). The
    # tracking error makes the grasp re-slip smoothly mid-motion, where exact Coulomb
    # friction needs ~1e-8 s steps (measured: 60-80 s for one thesis-example execution);
    # with 1e-4 m/s it takes ~4 s and the final pose moves by ~3 um / 0.004 deg.
    onset_hold_speed: float = 1e-4

    def __post_init__(self):
        check_positive("true_mu", self.true_mu)
        for name in ("tracking_error_std", "measurement_noise_std"):
            values = as_float_array(name, getattr(self, name), (3,))
            if np.any(values < 0):
                raise ValueError(f"{name} = {values} breaks 'all entries >= 0'")


class AnalyticExecutor:
    """Runs plans on the analytic pinch simulator with seeded model and sensing errors."""

    name = "analytic"

    def __init__(self, r_init, *, params: PinchGraspParams | None = None,
                 config: AnalyticExecutorConfig | None = None):
        self.params = PinchGraspParams() if params is None else params
        self.config = AnalyticExecutorConfig() if config is None else config
        self._r_true = as_float_array("r_init", r_init, (3,)).copy()
        self._rng = np.random.default_rng(self.config.seed)

    def true_relative_pose(self) -> np.ndarray:
        return self._r_true.copy()

    def _noise(self) -> np.ndarray:
        return self._rng.normal(0.0, 1.0, 3) * np.asarray(self.config.measurement_noise_std)

    def measure_relative_pose(self) -> np.ndarray:
        return self._r_true + self._noise()

    def _tracking_error(self, duration: float):
        """A smooth seeded deviation e(t) (and its derivatives) faded at both ends."""
        std = np.asarray(self.config.tracking_error_std, float)
        freqs = self._rng.uniform(1.0, 6.0, (3, 5))
        phases = self._rng.uniform(0.0, 2 * math.pi, (3, 5))
        amps = self._rng.normal(0.0, 1.0, (3, 5)) * std[:, None] * math.sqrt(2.0 / 5.0)
        fade = max(min(self.config.fade_time, 0.25 * duration), 1e-6)

        def window(t):
            # C2 smootherstep up over [0, fade] and down over [duration - fade, duration].
            def up(x):
                x = np.clip(x, 0.0, 1.0)
                return x**3 * (10 - 15 * x + 6 * x * x)

            return up(t / fade) * up((duration - t) / fade)

        def evaluate(t):
            t = np.asarray(t, float)
            w = 2 * math.pi * freqs
            arg = w[None] * t[:, None, None] + phases[None]
            e = np.sum(amps[None] * np.sin(arg), axis=2)
            ed = np.sum(amps[None] * w[None] * np.cos(arg), axis=2)
            edd = -np.sum(amps[None] * w[None] ** 2 * np.sin(arg), axis=2)
            # Finite-difference the window (smooth, cheap) for its derivatives.
            h = 1e-5
            s, sp, sm = window(t), window(t + h), window(t - h)
            sd, sdd = (sp - sm) / (2 * h), (sp - 2 * s + sm) / (h * h)
            return (e * s[:, None], ed * s[:, None] + e * sd[:, None],
                    edd * s[:, None] + 2 * ed * sd[:, None] + e * sdd[:, None])

        return evaluate

    def execute(self, plan: DynamicRegraspPlan) -> ExecutionResult:
        plan.require_success()
        start = time.perf_counter()
        t1, t2, _ = plan.phase_times
        planned = HandMotion.from_trajectory(plan.q_hand, breaks=(t1, t1 + t2))
        error = self._tracking_error(plan.total_time)

        def actual(t):
            q, qd, qdd = planned.evaluate_inside(t)
            e, ed, edd = error(t)
            return q + e, qd + ed, qdd + edd

        hand = HandMotion(actual, planned.start, planned.end, planned.breaks)
        sim = simulate_pinch(hand, self._r_true, self.params, mu=self.config.true_mu,
                             settle_time=0.5, onset_hold_speed=self.config.onset_hold_speed)
        noise = self._rng.normal(0.0, 1.0, sim.r_f_B.shape) * np.asarray(
            self.config.measurement_noise_std)
        measured = sim.r_f_B + noise
        q_planned, _, _ = planned(sim.t)
        dev = sim.q_hand - q_planned
        dev[:, 2] = wrap_angle(dev[:, 2])
        if sim.success:
            self._r_true = sim.final_r_f_B.copy()
        final_measured = self.measure_relative_pose() if sim.success else measured[-1]
        return ExecutionResult(
            success=sim.success,
            reason=sim.reason,
            t=sim.t,
            r_f_B_measured=measured,
            final_r_f_B_measured=final_measured,
            r_f_B_true=sim.r_f_B,
            final_r_f_B_true=sim.final_r_f_B.copy(),
            hand_tracking_mean_abs=np.mean(np.abs(dev), axis=0),
            hand_tracking_std=np.std(dev, axis=0),
            sim_time=float(sim.t[-1] - sim.t[0]),
            wall_time=time.perf_counter() - start,
            failure_time=sim.failure_time,
            trace=ExecutionTrace(t=sim.t, q_hand=sim.q_hand, q_object=sim.q_object,
                                 r_f_B=sim.r_f_B),
            events=list(sim.events),
        )
