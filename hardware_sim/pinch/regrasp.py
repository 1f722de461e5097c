"""The main job: the thesis' pinch regrasp planned and executed on the station (Sec. 4.7).

:func:`run_regrasp` builds a :class:`~hardware_sim.pinch.executor.StationExecutor` from a
scenario (default: the thesis' one-shot start r_init = [-0.011 m, -0.022 m, 164 deg],
simulated friction 0.17 against the planner's 0.16) and runs the iterative loop of
Sec. 4.7.2 (:func:`planning.pinch.iterate.iterate_regrasp`) to the goal [0, 0, 180 deg]:
measure (vision + CAF, encoders + FK), plan (the 15-variable program), execute on the
physics, repeat. :func:`summarise` turns the run into JSON-ready numbers and
:func:`format_table` into the per-iteration table.

Plans for the station come from :class:`StationPlanner`: the 3R model with the
station's exact DH link lengths (Table 4.2 rounds them by up to 0.3 mm), and the elbow
kept ``min_elbow_angle`` away from both the stretched and the folded singularity, trying
the bands of ``STATION_ELBOW_BANDS`` (1.2 rad, then 1.0 rad) until a feasible plan keeps
the object ``executor.min_clearance`` away from the WAM's links. Why: the planner's
default band (0.15 rad) lets the optimiser start the regrasp with the elbow folded
(WAM joint 4 at 2.7-3.0 rad), which puts the plate inside the WAM's shoulder and upper
arm. Measured with the planner of commit d32fcaa (robust slip-margin solve) on the
thesis start and 4 perturbed starts (+-3 mm, +-3 deg): at 0.15 rad the thesis start
clears the arm by 140 mm but the perturbed ones penetrate it by 72-76 mm; at 1.0 rad
they clear it by 44-142 mm, at 1.2 rad by 125-142 mm (planned in 0.5-3 s). The
narrower band costs feasibility far from the thesis start: of 6 seeded random problems
(``planning.pinch.problems.random_problems``) 2 are infeasible at every band and a third at
1.2 rad only. The executor refuses any plan (or approach)
that still comes within ``executor.min_clearance``.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time

import numpy as np
from pydrake.geometry import Meshcat

from drake_slide.units import mm_deg
from hardware_sim.pinch.clearance import ClearanceChecker
from hardware_sim.pinch.executor import StationExecutor
from hardware_sim.pinch.models import exact_arm3r
from hardware_sim.pinch.scenario import Scenario
from planning.pinch.arm3r import Arm3R
from planning.pinch.iterate import IterationReport, iterate_regrasp, pose_error
from planning.pinch.problems import THESIS_GOAL

__all__ = [
    "LOOP_MODES",
    "FEW_MM",
    "FEW_DEG",
    "STATION_ELBOW_BANDS",
    "RegraspRun",
    "StationPlanner",
    "format_table",
    "run_regrasp",
    "station_arm",
    "summarise",
]

# Elbow bands tried for plans run on the station, most clearance first: the smallest
# planar elbow angle from both singularities [rad] (see the module notes: the planner's
# default 0.15 folds the plate into the arm).
STATION_ELBOW_BANDS = (1.2, 1.0)
# The thesis' "a few millimetres in linear position and a few degrees in orientation"
# (Sec. 4.7.3), read as: every position axis within 5 mm and the angle within 5 deg.
FEW_MM = 5.0
FEW_DEG = 5.0
# Loop modes of run_regrasp: the thesis' open-loop regrasps, + friction estimation
# between regrasps (planning.pinch.friction_estimate), + feedback during the slide
# (hardware_sim.pinch.slide_feedback), or both.
LOOP_MODES = ("open", "estimate", "feedback", "both")


def station_friction_estimator(result, plan, params):
    """The friction estimate of one station execution (encoders + vision only)."""
    from planning.pinch.friction_estimate import estimate_friction, observation_from_execution

    return estimate_friction(observation_from_execution(result, plan), params=params)


def scenario_for_loop(scenario: Scenario, loop: str) -> Scenario:
    """``scenario`` with the slide feedback switched on for the feedback loops."""
    if loop not in LOOP_MODES:
        raise ValueError(f"loop = {loop!r} is not one of {list(LOOP_MODES)}")
    if loop in ("feedback", "both") and not scenario.feedback.enabled:
        scenario = copy.deepcopy(scenario)
        scenario.feedback.enabled = True
    return scenario


def station_arm(min_elbow_angle: float = STATION_ELBOW_BANDS[0]) -> Arm3R:
    """The planner's 3R model of the station's WAM (exact DH lengths, elbow band)."""
    return exact_arm3r(min_elbow_angle=min_elbow_angle)


class StationPlanner:
    """:func:`~planning.pinch.regrasp_program.plan_dynamic_regrasp` for plans run on the station.

    Plans with the 3R model of the station's WAM and each elbow band of ``bands`` in
    turn; returns the first feasible plan whose object stays ``min_clearance`` away from
    the WAM's links (checked with ``checker``, skipped when it is None), or a failed plan
    whose reason lists every attempt. ``used`` records the band of each plan returned,
    ``last_plans`` the plan of every band tried in the latest call (their effort, e.g.).
    """

    def __init__(self, checker: ClearanceChecker | None = None, *,
                 min_clearance: float = 0.005, bands=STATION_ELBOW_BANDS):
        self.checker = checker
        self.min_clearance = float(min_clearance)
        self.bands = tuple(float(b) for b in bands)
        if not self.bands:
            raise ValueError("bands = () breaks 'at least one elbow band'")
        self.used: list = []
        self.last_plans: list = []
        # Sampling period of the clearance check [s] (the executor's, when made for one,
        # so that the executor finds each plan already checked).
        self.check_period = 0.01

    @classmethod
    def for_executor(cls, executor: StationExecutor) -> StationPlanner:
        config = executor.scenario.executor
        planner = cls(executor.clearance_checker, min_clearance=config.min_clearance)
        planner.check_period = config.clearance_check_period
        return planner

    def __call__(self, r_init, r_goal, **kwargs):
        from planning.pinch.regrasp_program import plan_dynamic_regrasp

        if "arm" in kwargs:
            raise ValueError("StationPlanner chooses the arm model; do not pass arm=")
        attempts, last = [], None
        self.last_plans = []
        for band in self.bands:
            plan = plan_dynamic_regrasp(r_init, r_goal, arm=station_arm(band), **kwargs)
            last = plan
            self.last_plans.append(plan)
            if not plan.success:
                attempts.append(f"min_elbow_angle {band:g} rad: {plan.reason}")
                continue
            if self.checker is not None:
                distance, link, t = self.checker.plan_closest(
                    plan, dt=self.check_period, max_distance=self.min_clearance + 0.1)
                if distance < self.min_clearance:
                    attempts.append(
                        f"min_elbow_angle {band:g} rad: the object comes {1e3 * distance:.1f} "
                        f"mm from WAM {link} at t = {t:.3f} s (limit "
                        f"{1e3 * self.min_clearance:g} mm)")
                    continue
                clearance = (f"{1e3 * distance:.0f} mm" if math.isfinite(distance) else
                             f"> {1e3 * (self.min_clearance + 0.1):.0f} mm")
                plan.reason += f"; min_elbow_angle {band:g} rad, object-arm clearance {clearance}"
            else:
                plan.reason += f"; min_elbow_angle {band:g} rad"
            self.used.append(band)
            return plan
        self.used.append(None)
        return dataclasses.replace(
            last, success=False, reason="no plan for the station: " + "; ".join(attempts),
            phase_times=np.zeros(3), q_object=None, q_hand=None, r_f_B=None, joint_q=None)


@dataclasses.dataclass
class RegraspRun:
    """One run of the main job."""

    scenario: Scenario
    r_goal: np.ndarray
    iterations: int
    report: IterationReport
    executor: StationExecutor
    planner: StationPlanner
    # Wall seconds: building the station, and the whole iterative loop.
    build_time: float
    loop_time: float
    # The loop mode (LOOP_MODES).
    loop: str = "open"


def run_regrasp(*, scenario: Scenario, iterations: int = 3, r_goal=THESIS_GOAL,
                meshcat: Meshcat | None = None, planner_kwargs: dict | None = None,
                progress=None, loop: str = "open") -> RegraspRun:
    """Plan and execute ``iterations`` regrasps from the scenario's grasp to ``r_goal``.

    Plans come from a :class:`StationPlanner` (``planner_kwargs`` go on to
    ``plan_dynamic_regrasp``, e.g. ``config=``). ``progress(message)`` receives a line
    per planning and execution step. ``loop`` (:data:`LOOP_MODES`) adds friction
    estimation between the regrasps ("estimate"), feedback during each slide
    ("feedback"), or both; "open" is the thesis' loop. Raises ``ValueError`` for bad input
    (including a plan the executor refuses).
    """
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
        raise ValueError(f"iterations = {iterations!r} breaks 'an integer >= 1'")
    r_goal = np.asarray(r_goal, float)
    scenario = scenario_for_loop(scenario, loop)
    start = time.perf_counter()
    executor = StationExecutor(scenario=scenario, meshcat=meshcat)
    station_planner = StationPlanner.for_executor(executor)
    build_time = time.perf_counter() - start
    count = {"k": 0}

    def planner(r_init, goal, **kw):
        k = count["k"]
        if progress is not None:
            progress(f"iteration {k}: planning from {_fmt(mm_deg(pose_error(r_init, goal)))}"
                     " (error, mm mm deg)")
        plan = station_planner(r_init, goal, **kw)
        count["k"] += 1
        if progress is not None:
            what = (f"planned T = {np.round(plan.phase_times, 3).tolist()} s; simulating"
                    if plan.success else f"planning failed: {plan.reason}")
            progress(f"iteration {k}: {what}")
        return plan

    def after(k, record):
        if progress is None:
            return
        e = record.execution
        error = record.error_after(r_goal)
        progress(f"iteration {k}: executed in {e.wall_time:.1f} s wall for {e.sim_time:.2f} s "
                 f"sim; error {_fmt(mm_deg(error))}" if e.success else
                 f"iteration {k}: experiment failed: {e.reason}")

    start = time.perf_counter()
    estimator = station_friction_estimator if loop in ("estimate", "both") else None
    planner_kwargs = dict(planner_kwargs or {})
    config = scenario.planning.planner_config(feedback=scenario.feedback.enabled)
    if config is not None:
        planner_kwargs.setdefault("config", config)
    params = scenario.planning.planner_params()
    if params is not None:
        planner_kwargs.setdefault("params", params)
    config = scenario.executor
    report = iterate_regrasp(
        executor, r_goal, iterations=iterations, planner=planner,
        planner_kwargs=planner_kwargs, progress=after, estimator=estimator,
        replan_after_approach=(config.replan_tolerance,
                               math.radians(config.replan_tolerance_deg))
        if config.replan_after_approach else None)
    return RegraspRun(scenario=scenario, r_goal=r_goal, iterations=iterations, report=report,
                      executor=executor, planner=station_planner,
                      build_time=build_time, loop_time=time.perf_counter() - start, loop=loop)


def _fmt(values) -> str:
    return "[" + ", ".join(f"{v:+.2f}" for v in values) + "]"


def _failed(run: RegraspRun) -> str | None:
    """Why the experiment did not complete (None when every iteration ran)."""
    for record in run.report.records:
        if not record.plan_success:
            return f"planning failed at iteration {record.index}: {record.plan_reason}"
        if record.execution is not None and not record.execution.success:
            return f"execution failed at iteration {record.index}: {record.execution.reason}"
    if run.report.stopped_because.startswith("no fresh measurement"):
        return run.report.stopped_because
    return None


def summarise(run: RegraspRun) -> dict:
    """JSON-ready numbers of a run: per iteration (errors true and measured, planning,
    sim and wall time, tracking), the final error and the thesis comparison."""
    scenario = run.scenario
    goal = run.r_goal
    rows = []
    for record, base in zip(run.report.records, run.report.summary()["iterations"]):
        row = dict(base)
        row["r_start_measured_mm_mm_deg"] = mm_deg(record.r_start_measured)
        row["error_before_measured_mm_mm_deg"] = mm_deg(
            pose_error(record.r_start_measured, goal))
        row["error_after_measured_mm_mm_deg"] = (
            None if record.r_end_measured is None
            else mm_deg(pose_error(record.r_end_measured, goal)))
        e = record.execution
        if e is not None:
            row["approach_duration_s"] = float(e.approach_duration)
            row["plan_duration_s"] = float(np.sum(record.phase_times))
            row["hand_tracking_mean_abs_mm_mm_deg"] = mm_deg(e.hand_tracking_mean_abs)
            row["hand_tracking_std_mm_mm_deg"] = mm_deg(e.hand_tracking_std)
            row["vision_stale_fraction"] = e.vision_stale_fraction
            if e.trace is not None and len(e.trace.t) and record.r_start_true is not None:
                # The grasp creeps during the slow approach (after the measurement).
                row["approach_creep_mm_mm_deg"] = mm_deg(e.trace.r_f_B[0] - record.r_start_true)
        rows.append(row)
    final_true = run.report.final_error
    last = next((r for r in reversed(run.report.records) if r.r_end_measured is not None), None)
    final_measured = None if last is None else pose_error(last.r_end_measured, goal)
    final = mm_deg(final_true)
    failed = _failed(run)
    within = None if final is None else bool(
        abs(final[0]) <= FEW_MM and abs(final[1]) <= FEW_MM and abs(final[2]) <= FEW_DEG)
    planning = [r.planning_time for r in run.report.records]
    sim = [r.execution.sim_time for r in run.report.records if r.execution is not None]
    out = {
        "job": "regrasp",
        "completed": failed is None,
        "failure": failed,
        "stopped_because": run.report.stopped_because,
        "r_init_m_m_deg": [float(scenario.initial.grasp.x), float(scenario.initial.grasp.y),
                           float(scenario.initial.grasp.theta_deg)],
        "r_goal_m_m_deg": [float(goal[0]), float(goal[1]), float(math.degrees(goal[2]))],
        "friction": {"simulated_true": float(scenario.contact.friction),
                     "planner": (_planner_mu() if scenario.planning.mu is None
                                 else float(scenario.planning.mu))},
        "planner": {"elbow_bands_tried_rad": list(run.planner.bands),
                    "elbow_band_used_rad": list(run.planner.used),
                    "link_lengths_m": [float(v) for v in station_arm().link_lengths],
                    "min_clearance_m": run.planner.min_clearance},
        "iterations_requested": run.iterations,
        "iterations": rows,
        "final_error_true_mm_mm_deg": final,
        "final_error_measured_mm_mm_deg": mm_deg(final_measured),
        "thesis_comparison": {
            "thesis": "a few millimetres in linear position and a few degrees in orientation "
                      "(Sec. 4.7.3)",
            "criterion": f"|x|, |y| <= {FEW_MM:g} mm and |theta| <= {FEW_DEG:g} deg (true "
                         "final error)",
            "within": within,
        },
        "timing_s": {
            "station_build": run.build_time,
            "loop": run.loop_time,
            "planning_total": float(np.sum(planning)),
            "sim_total": float(np.sum(sim)),
        },
    }
    if run.loop != "open":  # the open loop's summary stays as it was
        out["loop"] = run.loop
        out["timing_s"]["estimation_total"] = float(sum(
            r.friction_estimate.wall_time for r in run.report.records
            if r.friction_estimate is not None))
    return out


def _planner_mu() -> float:
    from drake_slide.params import PinchGraspParams

    return float(PinchGraspParams().mu)


def format_table(summary: dict) -> str:
    """The per-iteration table: start and final error per axis (true; measured final),
    planning, sim and wall time."""
    head = (f"{'iter':>4}  {'start error (true)':>24}  {'final error (true)':>24}  "
            f"{'final (measured)':>24}  {'plan s':>6}  {'sim s':>6}  {'wall s':>6}")
    units = f"{'':>4}  {'x mm   y mm   th deg':>24}  {'x mm   y mm   th deg':>24}  " \
            f"{'x mm   y mm   th deg':>24}"
    lines = [head, units, "-" * len(head)]

    def cells(v):
        return f"{'-':>24}" if v is None else f"{v[0]:7.2f} {v[1]:7.2f} {v[2]:8.2f}"

    for row in summary["iterations"]:
        sim = row.get("sim_time_s")
        wall = row.get("wall_time_s")
        lines.append(
            f"{row['iteration']:>4}  {cells(row['error_before_mm_mm_deg'])}  "
            f"{cells(row['error_after_mm_mm_deg'])}  "
            f"{cells(row.get('error_after_measured_mm_mm_deg'))}  "
            f"{row['planning_time_s']:6.2f}  {'-' if sim is None else f'{sim:6.2f}':>6}  "
            f"{'-' if wall is None else f'{wall:6.2f}':>6}")
    if summary.get("loop"):
        lines.append(f"loop: {summary['loop']}")
        for row in summary["iterations"]:
            parts = []
            if row.get("planned_mu") is not None:
                parts.append(f"planned with mu {row['planned_mu']:.4f}")
            est = row.get("friction_estimate")
            if est is not None:
                parts.append(f"estimated mu {est['mu']:.4f} +- {est['sigma_mu']:.4f}" if
                             est["identifiable"] else f"mu not used ({est['reason']})")
            fb = row.get("feedback")
            if fb is not None:
                parts.append(f"feedback ({fb.get('law', 'pd')}) {fb['ticks_active']} ticks at "
                             f"{fb['rate_hz']:.0f} Hz, "
                             f"{fb['ticks_saturated']} saturated, {fb['ticks_stale']} stale"
                             + (f", {fb['ticks_position_limited']} braked short of a joint "
                                "stop" if fb.get("ticks_position_limited") else "")
                             + (" (fell back to open loop)" if fb["fell_back_to_open_loop"]
                                else ""))
            lines.append(f"{row['iteration']:>4}  " + "; ".join(parts))
    final = summary["final_error_true_mm_mm_deg"]
    if final is not None:
        verdict = summary["thesis_comparison"]["within"]
        lines.append(
            f"final error (true): [{final[0]:.2f} mm, {final[1]:.2f} mm, {final[2]:.2f} deg] "
            f"-> {'within' if verdict else 'NOT within'} the thesis' 'few mm, few deg' "
            f"({summary['thesis_comparison']['criterion']})")
    return "\n".join(lines)
