"""Loop modes compared on the station: open, estimate, feedback, both (thesis ch. 4 topics 5-6).

For each true friction of the physics (the planner's prior stays 0.16) and each seeded
start (the trials' distribution around the thesis start; start 0 is the thesis start
itself), :func:`run_case` runs the iterative loop (:func:`hardware_sim.pinch.regrasp.run_regrasp`)
in one loop mode and returns JSON-ready numbers: the true error after each iteration,
the iterations needed to reach ``TOLERANCE`` (2 mm per position axis, 2 deg), planning,
estimation and wall times, the friction estimates and the feedback's tick counts, and
the first regrasp's r_f^B(t) (planned, true, measured; every 5 ms) for the figure.

:func:`compare_loops` runs the cases in worker processes (each builds its own station).
``fast_approach`` raises the executor's approach limits (peak 1 rad/s, 3 rad/s^2 instead
of 0.3 rad/s, 1 rad/s^2: hand accelerations still far below the sticking limit) so the
slow move between regrasps does not dominate the run time. It is not free: the move
shifts the object in the grasp after the measurement the plan was made from, one-signed,
by 0.1-0.6 mm (0.03-0.16 mm at the executor's own speeds; measured on 25 Dec at 0.19,
four starts, both regrasps); ``replan_after_approach`` measures again after the move and
plans from there.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

__all__ = ["TOLERANCE", "compare_loops", "comparison_table", "run_case"]

# "Reached" for the iterations-to-tolerance count: |x|, |y| <= 2 mm and |theta| <= 2 deg.
TOLERANCE = (2.0, 2.0)


def _mm_deg(e):
    return None if e is None else [float(e[0] * 1e3), float(e[1] * 1e3),
                                   float(math.degrees(e[2]))]


def _trace(record, step: float = 0.005) -> dict | None:
    e = record.execution
    if e is None or e.trace is None:
        return None
    t = np.asarray(e.trace.t, float)
    r = np.asarray(e.trace.r_f_B, float)
    keep = np.searchsorted(t, np.arange(t[0], t[-1], step))
    plan = record.plan
    planned = np.array([plan.r_f_B.value(min(max(ti, plan.r_f_B.start_time()),
                                             plan.r_f_B.end_time()))[:, 0] for ti in t[keep]])
    tm = np.asarray(e.t, float)
    rm = np.asarray(e.r_f_B_measured, float)
    keep_m = np.searchsorted(tm, np.arange(tm[0], tm[-1], step)) if tm.size else []
    return {"t": t[keep].tolist(), "r_true": r[keep].tolist(), "r_planned": planned.tolist(),
            "t_measured": tm[keep_m].tolist(), "r_measured": rm[keep_m].tolist(),
            "sliding_interval": list(plan.sliding_interval)}


def run_case(friction: float, loop: str, r_init, *, seed: int, iterations: int = 2,
             fast_approach: bool = True, label: str = "", save_dir: str | None = None,
             feedback_law: str = "pd", saturation: str = "scale",
             plan_limit_scale: float | None = None, plan_mu: float | None = None,
             stick_margin: float | None = None, measure_window: float | None = None,
             replan_after_approach: bool = False, hold_in_sticking: bool = False,
             stop_time: float | None = None, torsion_scale: float | None = None,
             stop_profile: str = "exponential",
             position_margin: float | None = None, joint_stop_guard: bool = True,
             stop_ramp_time: float | None = None) -> dict:
    """One loop run on a fresh station (see the module notes); never raises for a failed
    experiment or a refused plan (``completed`` False and ``failure``). With ``save_dir``
    the case is written there at once (``<friction>_<loop>_<label>.json``) with the first
    execution's observation (``.npz``: hand trace, measured r_f^B, phase times), so a
    long grid keeps what finished and the friction can be estimated offline.
    ``feedback_law`` is the slide feedback's law (``feedback.law``: "pd" or "tvlqr"),
    ``saturation`` its ``feedback.saturation`` ("scale" or "task"), ``plan_limit_scale``
    the plans' share of the rate limits (``planning.limit_scale``; None: the planner's),
    ``plan_mu`` and ``stick_margin`` the planner's friction prior and sticking margin
    (``planning.mu``, ``planning.stick_margin``; None: 0.16 and 0.15), ``measure_window``
    the executor's averaging hold at each measurement (``executor.measure_window``; None:
    0, the CAF's estimate), ``replan_after_approach`` the executor's
    ``executor.replan_after_approach`` (measure again after each move to a plan's start and
    replan from there), ``hold_in_sticking`` the feedback's ``feedback.hold_in_sticking``
    (its PD also holds r_f^B in the sticking phases), ``stop_time`` its
    ``feedback.stop_time`` (how long past the slide the feedback acts; None: 0.05 s),
    ``torsion_scale`` the planner's ``planning.torsion_scale``, ``stop_profile`` the
    feedback's ``feedback.stop_profile`` (how the correction is braked after its window),
    ``position_margin`` the plans' ``planning.position_margin`` (room at the joint stops),
    ``joint_stop_guard`` the feedback's ``feedback.joint_stop_guard`` and
    ``stop_ramp_time`` its ``feedback.stop_ramp_time`` (the ramp brake's length)."""
    from hardware_sim.pinch.regrasp import run_regrasp, summarise
    from hardware_sim.pinch.scenario import GraspPlacement, load_scenario

    start = time.perf_counter()
    r_init = np.asarray(r_init, float)
    scenario = load_scenario()
    scenario.contact.friction = float(friction)
    scenario.random_seed = int(seed)
    scenario.feedback.law = feedback_law
    scenario.feedback.saturation = saturation
    scenario.feedback.hold_in_sticking = bool(hold_in_sticking)
    if stop_time is not None:
        scenario.feedback.stop_time = float(stop_time)
    scenario.feedback.stop_profile = stop_profile
    scenario.feedback.joint_stop_guard = bool(joint_stop_guard)
    scenario.feedback.stop_ramp_time = stop_ramp_time
    scenario.feedback.validate("feedback")
    scenario.planning.limit_scale = plan_limit_scale
    scenario.planning.mu = plan_mu
    scenario.planning.stick_margin = stick_margin
    scenario.planning.torsion_scale = torsion_scale
    scenario.planning.position_margin = position_margin
    scenario.planning.validate("planning")
    if measure_window is not None:
        scenario.executor.measure_window = float(measure_window)
    scenario.executor.replan_after_approach = bool(replan_after_approach)
    scenario.executor.validate("executor")
    scenario.initial.grasp = GraspPlacement(x=float(r_init[0]), y=float(r_init[1]),
                                            theta_deg=math.degrees(r_init[2]))
    if fast_approach:
        scenario.executor.approach_max_velocity = 1.0
        scenario.executor.approach_max_acceleration = 3.0
    out = {"friction": float(friction), "loop": loop, "start": label, "random_seed": int(seed),
           "r_init_mm_mm_deg": _mm_deg(r_init)}
    if feedback_law != "pd":
        out["feedback_law"] = feedback_law
    if saturation != "scale":
        out["feedback_saturation"] = saturation
    if replan_after_approach:
        out["replan_after_approach"] = True
    if hold_in_sticking:
        out["hold_in_sticking"] = True
    if stop_time is not None:
        out["feedback_stop_time"] = float(stop_time)
    if stop_profile != "exponential":
        out["feedback_stop_profile"] = stop_profile
    if not joint_stop_guard:
        out["joint_stop_guard"] = False
    for name, value in (("plan_limit_scale", plan_limit_scale), ("plan_mu", plan_mu),
                        ("stick_margin", stick_margin), ("measure_window", measure_window),
                        ("plan_torsion_scale", torsion_scale),
                        ("plan_position_margin", position_margin),
                        ("feedback_stop_ramp_time", stop_ramp_time)):
        if value is not None:
            out[name] = float(value)
    try:
        run = run_regrasp(scenario=scenario, iterations=iterations, loop=loop)
    except ValueError as error:
        out.update(completed=False, failure=str(error), iterations=[],
                   wall_time_s=time.perf_counter() - start)
        return out
    summary = summarise(run)
    rows = []
    for row in summary["iterations"]:
        rows.append({
            "iteration": row["iteration"],
            "error_before_mm_mm_deg": row["error_before_mm_mm_deg"],
            "error_after_mm_mm_deg": row["error_after_mm_mm_deg"],
            "planning_time_s": row["planning_time_s"],
            "planned_mu": row.get("planned_mu"),
            # The estimate the loop tried first and found no plan for (None: it did not
            # fall back to the prior), the planner's reason, and the measured error the
            # planner was given (error_before is the true pose's).
            "no_plan_at_mu": row.get("no_plan_at_mu"),
            "plan_reason": row.get("plan_reason"),
            "measured_error_before_mm_mm_deg": row.get("measured_error_before_mm_mm_deg"),
            "approach_creep_mm_mm_deg": row.get("approach_creep_mm_mm_deg"),
            "approach_shift_mm_mm_deg": row.get("approach_shift_mm_mm_deg"),
            "replanned_after_approach": row.get("replanned_after_approach"),
            "friction_estimate": row.get("friction_estimate"),
            "feedback": row.get("feedback"),
            "wall_time_s": row.get("wall_time_s"),
        })
    reached = None
    for row in rows:
        e = row["error_after_mm_mm_deg"]
        if e is not None and abs(e[0]) <= TOLERANCE[0] and abs(e[1]) <= TOLERANCE[0] \
                and abs(e[2]) <= TOLERANCE[1]:
            reached = row["iteration"] + 1
            break
    first = next((r for r in run.report.records if r.execution is not None), None)
    out.update(completed=summary["completed"], failure=summary["failure"], iterations=rows,
               iterations_to_tolerance=reached,
               first_trace=None if first is None else _trace(first),
               timing_s=summary["timing_s"], wall_time_s=time.perf_counter() - start)
    if save_dir is not None:
        _save(Path(save_dir), out, first)
    return out


def _save(folder: Path, case: dict, first) -> None:
    import json

    from drake_slide.atomic import atomic_path

    folder.mkdir(parents=True, exist_ok=True)
    stem = f"{case['friction']:.2f}_{case['loop']}_{case['start']}"
    with atomic_path(folder / f"{stem}.json") as tmp:
        tmp.write_text(json.dumps(case) + "\n", encoding="utf-8")
    e = None if first is None else first.execution
    if e is not None and e.trace is not None and e.success:
        with atomic_path(folder / f"{stem}.npz", suffix=".npz") as tmp:
            np.savez(tmp, t_hand=e.trace.t, q_hand=e.trace.q_hand,
                     v_hand=e.trace.v_hand if e.trace.v_hand is not None else np.zeros(0),
                     t_measured=e.t, r_f_B_measured=e.r_f_B_measured,
                     phase_times=first.plan.phase_times, r_f_B_true=e.trace.r_f_B)


def compare_loops(frictions, loops, starts, *, seed: int = 0, iterations: int = 2,
                  workers: int = 2, fast_approach: bool = True, progress=None,
                  save_dir: str | None = None, feedback_law: str = "pd",
                  saturation: str = "scale", plan_limit_scale: float | None = None,
                  plan_mu: float | None = None, stick_margin: float | None = None,
                  measure_window: float | None = None,
                  replan_after_approach: bool = False,
                  hold_in_sticking: bool = False,
                  stop_time: float | None = None,
                  torsion_scale: float | None = None,
                  stop_profile: str = "exponential",
                  position_margin: float | None = None,
                  joint_stop_guard: bool = True,
                  stop_ramp_time: float | None = None) -> list[dict]:
    """Every (friction, loop, start) case; ``starts`` is a list of (label, r_init).
    Cases run on the local engine of :mod:`hardware_sim.common.engine` with ``workers``
    processes (1: in this process); a case whose worker fails twice is reported with its
    inputs and returned as a failed case, the others complete. ``feedback_law`` is the
    feedback loops' ``feedback.law`` ("pd" or "tvlqr") and ``saturation`` their
    ``feedback.saturation`` ("scale" or "task"), ``plan_limit_scale`` the plans'
    ``planning.limit_scale`` (None: the planner's 0.9), ``plan_mu`` / ``stick_margin`` its
    ``planning.mu`` / ``planning.stick_margin``, ``measure_window`` the executor's
    ``executor.measure_window`` and ``replan_after_approach`` its
    ``executor.replan_after_approach``, ``hold_in_sticking`` the feedback's
    ``feedback.hold_in_sticking``, ``stop_time`` its ``feedback.stop_time``,
    ``torsion_scale`` the planner's ``planning.torsion_scale``, ``stop_profile`` the
    feedback's ``feedback.stop_profile``, ``position_margin`` the plans'
    ``planning.position_margin``, ``joint_stop_guard`` the feedback's
    ``feedback.joint_stop_guard``, ``stop_ramp_time`` its ``feedback.stop_ramp_time``, all
    checked first."""
    from hardware_sim.pinch.scenario import ExecutorConfig, PlanningConfig, SlideFeedbackConfig

    SlideFeedbackConfig(law=feedback_law, saturation=saturation, stop_profile=stop_profile,
                        stop_ramp_time=stop_ramp_time,
                        **({} if stop_time is None else {"stop_time": stop_time})
                        ).validate("feedback")
    PlanningConfig(limit_scale=plan_limit_scale, mu=plan_mu, stick_margin=stick_margin,
                   torsion_scale=torsion_scale,
                   position_margin=position_margin).validate("planning")
    if measure_window is not None:
        ExecutorConfig(measure_window=measure_window).validate("executor")
    from hardware_sim.common.engine import Engine, Task, run_tasks
    from hardware_sim.pinch.regrasp import LOOP_MODES

    for loop in loops:
        if loop not in LOOP_MODES:
            raise ValueError(f"loop = {loop!r} is not one of {list(LOOP_MODES)}")
    for mu in frictions:
        if not 0.0 < float(mu) < 1.0:
            raise ValueError(f"friction = {mu!r} breaks '0 < friction < 1'")
    engine = Engine("local", workers=workers)
    engine.validate()
    cases = [(float(mu), loop, label, r, 1000 * seed + k)
             for mu in frictions for k, (label, r) in enumerate(starts) for loop in loops]
    tasks = [Task(f"{mu:.3f}-{loop}-{label}-{i}",
                  dict(friction=mu, loop=loop, r_init=np.asarray(r, float).tolist(), seed=s,
                       label=label, iterations=iterations, fast_approach=fast_approach,
                       save_dir=save_dir, feedback_law=feedback_law,
                       saturation=saturation, plan_limit_scale=plan_limit_scale,
                       plan_mu=plan_mu, stick_margin=stick_margin,
                       measure_window=measure_window,
                       replan_after_approach=replan_after_approach,
                       hold_in_sticking=hold_in_sticking, stop_time=stop_time,
                       torsion_scale=torsion_scale, stop_profile=stop_profile,
                       position_margin=position_margin,
                       joint_stop_guard=joint_stop_guard, stop_ramp_time=stop_ramp_time))
             for i, (mu, loop, label, r, s) in enumerate(cases)]

    def failed(task, error):
        kw = task.kwargs
        return {"friction": kw["friction"], "loop": kw["loop"], "start": kw["label"],
                "completed": False, "failure": f"worker failed: {error}", "iterations": []}

    def report(outcome, done, total):
        if progress is not None:
            progress(done, total, outcome.result if outcome.ok else
                     failed(outcome.task, outcome.error))

    outcomes = run_tasks(run_case, tasks, engine=engine, progress=report)
    return [o.result if o.ok else failed(o.task, o.error) for o in outcomes]


def comparison_table(results: list[dict]) -> str:
    """One line per case: true error after each iteration, iterations to 2 mm / 2 deg, the
    friction estimated after the first regrasp, feedback ticks, planning time; then the
    iterations whose correction the joint-stop guard braked, and a failure's reason."""
    head = (f"{'mu':>5} {'loop':<8} {'start':<7} {'after 0 (x mm, y mm, th deg)':>28} "
            f"{'after 1':>24} {'to 2mm/2deg':>11} {'mu_hat(0)':>15} {'fb ticks/sat/stale':>18}"
            f" {'plan s':>7}")
    lines = [head, "-" * len(head)]

    def cell(e, width):
        return f"{'-':>{width}}" if e is None else \
            f"{e[0]:+6.2f} {e[1]:+6.2f} {e[2]:+6.2f}".rjust(width)

    for r in results:
        rows = r.get("iterations", [])
        e0 = rows[0]["error_after_mm_mm_deg"] if rows else None
        e1 = rows[1]["error_after_mm_mm_deg"] if len(rows) > 1 else None
        est = rows[0].get("friction_estimate") if rows else None
        mu_hat = "-" if est is None else (f"{est['mu']:.4f}+-{est['sigma_mu']:.4f}"
                                          if est["identifiable"] else "not ident.")
        fb = rows[0].get("feedback") if rows else None
        fb_text = "-" if fb is None else \
            f"{fb['ticks_active']}/{fb['ticks_saturated']}/{fb['ticks_stale']}"
        reached = r.get("iterations_to_tolerance")
        plan = sum(row["planning_time_s"] for row in rows) if rows else float("nan")
        line = (f"{r['friction']:5.2f} {r['loop']:<8} {str(r.get('start', '')):<7} "
                f"{cell(e0, 28)} {cell(e1, 24)} {('-' if reached is None else reached):>11} "
                f"{mu_hat:>15} {fb_text:>18} {plan:7.2f}")
        braked = [f"{n} ticks in iteration {row.get('iteration', k)}"
                  for k, row in enumerate(rows)
                  if (n := (row.get("feedback") or {}).get("ticks_position_limited", 0))]
        if braked:
            line += "  joint-stop guard: " + ", ".join(braked)
        if not r.get("completed", False):
            line += f"  FAILED: {r.get('failure')}"
        lines.append(line)
    return "\n".join(lines)


def estimate_saved_case(npz_path, *, prior_mu: float = 0.16) -> dict:
    """The friction estimate (:func:`planning.pinch.friction_estimate.estimate_friction`,
    prior ``prior_mu``) from a case's saved first-execution observation (``_save``)."""
    import dataclasses

    from drake_slide.params import PinchGraspParams
    from planning.pinch.friction_estimate import SlideObservation, estimate_friction

    with np.load(npz_path) as data:
        v = data["v_hand"]
        obs = SlideObservation(t_hand=data["t_hand"], q_hand=data["q_hand"],
                               v_hand=v if v.size else np.gradient(data["q_hand"],
                                                                   data["t_hand"], axis=0),
                               t_measured=data["t_measured"],
                               r_f_B_measured=data["r_f_B_measured"],
                               phase_times=data["phase_times"])
    params = dataclasses.replace(PinchGraspParams(), mu=float(prior_mu))
    return estimate_friction(obs, params=params).summary()
