"""Repeatability at scale (Sec. 4.7.3): seeded three-iteration regrasp trials on the station.

Trial ``i`` of a set with seed ``S`` starts from the i-th of
:func:`planning.pinch.problems.trial_initial_grasps` (n, seed=S) -- the thesis start perturbed
by up to +-3 mm, +-3 deg, like the thesis' manual placement -- on its own station whose
random draws (vision delays, spikes, noise) use ``random_seed = 1000 S + i``. A trial
depends only on (S, i) and the scenario, never on which worker runs it or in which
order, so the same seed gives the same errors whatever ``workers`` is (planning and wall
times are measured, so they vary).

:func:`run_trial` is the unit of work (top level; its arguments are plain data, so it
runs in any worker process, which builds its own station);
:func:`hardware_sim.pinch.sweep.run_trials` runs a set as a one-cell sweep on an engine of
:mod:`hardware_sim.common.engine`: a local process pool (or this process for
``workers=1``) or a Dask cluster.
"""

from __future__ import annotations

import math
import time

import numpy as np

from drake_slide.units import mm_deg

__all__ = [
    "error_array",
    "planning_time_array",
    "run_hold",
    "run_trial",
    "trial_seed",
    "trial_start",
    "trials_summary",
]


def trial_seed(seed: int, index: int) -> int:
    """The station's ``random_seed`` of trial ``index`` in a set seeded ``seed``."""
    return 1000 * int(seed) + int(index)


def trial_start(index: int, *, seed: int, position_spread: float = 0.003,
                angle_spread_deg: float = 3.0) -> np.ndarray:
    """Initial grasp r_f^B [m, m, rad] of trial ``index`` of a set seeded ``seed``: the
    ``index``-th of :func:`~planning.pinch.problems.trial_initial_grasps` (its draws are
    sequential, so the i-th start does not depend on how many trials the set has)."""
    from planning.pinch.problems import trial_initial_grasps

    return trial_initial_grasps(int(index) + 1, seed=seed, position_spread=position_spread,
                                angle_spread_deg=angle_spread_deg)[int(index)]


def run_trial(index: int, r_init=None, *, seed: int, iterations: int = 3,
              scenario_name: str = "Default", scenario_text: str = "{}",
              position_spread: float = 0.003, angle_spread_deg: float = 3.0,
              loop: str = "open") -> dict:
    """One trial: station from the scenario with the object at ``r_init`` [m, m, rad]
    (default :func:`trial_start` of ``(index, seed)`` with the spreads [m], [deg]),
    ``iterations`` plan-and-execute iterations to the thesis goal. Every argument is
    plain data, so the call runs in any worker process (it builds its own station).
    Returns JSON-ready numbers; a failed experiment or a refused plan is reported
    (``completed`` False, ``failure``), not raised. ``loop``: see
    :data:`hardware_sim.pinch.regrasp.LOOP_MODES`."""
    from hardware_sim.pinch.regrasp import run_regrasp, summarise
    from hardware_sim.pinch.scenario import GraspPlacement, load_scenario

    start, cpu_start = time.perf_counter(), time.process_time()
    if r_init is None:
        r_init = trial_start(index, seed=seed, position_spread=position_spread,
                             angle_spread_deg=angle_spread_deg)
    r_init = np.asarray(r_init, float)
    scenario = load_scenario(scenario_name=scenario_name, scenario_text=scenario_text)
    scenario.initial.grasp = GraspPlacement(x=float(r_init[0]), y=float(r_init[1]),
                                            theta_deg=math.degrees(r_init[2]))
    scenario.random_seed = trial_seed(seed, index)
    scenario.visualization.meshcat = False
    scenario.visualization.replay_html = ""
    out = {"trial": int(index), "random_seed": scenario.random_seed,
           "r_init_mm_mm_deg": mm_deg(r_init)}
    try:
        run = run_regrasp(scenario=scenario, iterations=iterations, loop=loop)
    except ValueError as error:  # a plan refused by the executor, an invalid placement
        out.update(completed=False, failure=str(error), iterations=[],
                   wall_time_s=time.perf_counter() - start,
                   cpu_time_s=time.process_time() - cpu_start)
        return out
    summary = summarise(run)
    out.update(
        completed=summary["completed"],
        failure=summary["failure"],
        iterations=[{
            "iteration": row["iteration"],
            "error_before_mm_mm_deg": row["error_before_mm_mm_deg"],
            "error_after_mm_mm_deg": row["error_after_mm_mm_deg"],
            "error_after_measured_mm_mm_deg": row["error_after_measured_mm_mm_deg"],
            "planning_time_s": row["planning_time_s"],
            "plan_success": row["plan_success"],
            "sim_time_s": row["sim_time_s"],
            "wall_time_s": row["wall_time_s"],
            "hand_tracking_mean_abs_mm_mm_deg": row.get("hand_tracking_mean_abs_mm_mm_deg"),
            **{key: row[key] for key in ("planned_mu", "friction_estimate", "feedback")
               if key in row},
        } for row in summary["iterations"]],
        final_error_true_mm_mm_deg=summary["final_error_true_mm_mm_deg"],
        within_few_mm_few_deg=summary["thesis_comparison"]["within"],
        elbow_band_used_rad=summary["planner"]["elbow_band_used_rad"],
        wall_time_s=time.perf_counter() - start,
        cpu_time_s=time.process_time() - cpu_start,
    )
    return out


def run_hold(*, seed: int, duration: float = 0.05, scenario_name: str = "Default",
             scenario_text: str = "{}") -> dict:
    """A short-horizon station task: build the station (``random_seed = seed``), hold the
    grasp for ``duration`` [s], and return the last CAF estimate of the object pose from
    the noisy, delayed motion capture (Sec. 3.3; it depends on the seed's draws) and the
    true r_f^B, as plain numbers. Used to check that an engine gives the same numbers as
    this process and to measure an engine's per-task overhead."""
    from hardware_sim.pinch.scenario import load_scenario
    from hardware_sim.pinch.station import build_station

    start, cpu_start = time.perf_counter(), time.process_time()
    scenario = load_scenario(scenario_name=scenario_name, scenario_text=scenario_text)
    scenario.random_seed = int(seed)
    scenario.visualization.meshcat = False
    scenario.visualization.replay_html = ""
    station = build_station(scenario=scenario)
    simulator = station.create_simulator()
    simulator.AdvanceTo(float(duration))
    context = simulator.get_context()
    estimate = station.loggers["object.estimate"].FindLog(context).data()[:, -1]
    r_f_B = station.ground_truth.GetOutputPort("grasp.r_f_B_true").Eval(
        station.ground_truth.GetMyContextFromRoot(context))
    return {"seed": int(seed), "object_estimate": [float(v) for v in estimate],
            "r_f_B_true": [float(v) for v in r_f_B],
            "wall_time_s": time.perf_counter() - start,
            "cpu_time_s": time.process_time() - cpu_start}


def _stats(values) -> dict | None:
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], float)
    if v.size == 0:
        return None
    return {"count": int(v.size), "mean": float(np.mean(v)), "std": float(np.std(v)),
            "median": float(np.median(v)), "p25": float(np.percentile(v, 25)),
            "p75": float(np.percentile(v, 75)), "min": float(np.min(v)),
            "max": float(np.max(v)), "mean_abs": float(np.mean(np.abs(v)))}


def error_array(trials: list[dict], iterations: int) -> np.ndarray:
    """(trials, iterations + 1, 3) true errors [mm, mm, deg]: the start, then after each
    iteration (NaN where an iteration did not run)."""
    out = np.full((len(trials), iterations + 1, 3), np.nan)
    for t, trial in enumerate(trials):
        rows = trial.get("iterations", [])
        if rows:
            out[t, 0] = rows[0]["error_before_mm_mm_deg"]
        for row in rows:
            if row["error_after_mm_mm_deg"] is not None:
                out[t, row["iteration"] + 1] = row["error_after_mm_mm_deg"]
    return out


def planning_time_array(trials: list[dict], iterations: int) -> np.ndarray:
    """(trials, iterations) planning times [s] (NaN where an iteration did not run)."""
    out = np.full((len(trials), iterations), np.nan)
    for t, trial in enumerate(trials):
        for row in trial.get("iterations", []):
            out[t, row["iteration"]] = row["planning_time_s"]
    return out


def trials_summary(trials: list[dict], *, iterations: int) -> dict:
    """Per-iteration distributions of the error per axis, of the relative-pose change
    and of the planning time, over the trials."""
    errors = error_array(trials, iterations)
    times = planning_time_array(trials, iterations)
    axes = ("x_mm", "y_mm", "theta_deg")
    per_iteration = []
    for k in range(iterations):
        change = errors[:, k + 1] - errors[:, k]
        per_iteration.append({
            "iteration": k,
            "error_after": {a: _stats(errors[:, k + 1, i]) for i, a in enumerate(axes)},
            "change": {a: _stats(change[:, i]) for i, a in enumerate(axes)},
            "position_error_norm_mm": _stats(np.hypot(errors[:, k + 1, 0],
                                                      errors[:, k + 1, 1])),
            "planning_time_s": _stats(times[:, k]),
        })
    completed = [t for t in trials if t.get("completed")]
    return {
        "trials": len(trials),
        "completed": len(completed),
        "failures": [{"trial": t["trial"], "failure": t.get("failure")}
                     for t in trials if not t.get("completed")],
        "start_error": {a: _stats(errors[:, 0, i]) for i, a in enumerate(axes)},
        "per_iteration": per_iteration,
        "within_few_mm_few_deg": int(sum(1 for t in trials
                                         if t.get("within_few_mm_few_deg"))),
    }
