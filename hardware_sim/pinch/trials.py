"""Repeatability at scale (Sec. 4.7.3): seeded three-iteration regrasp trials on the station.

Trial ``i`` of a set with seed ``S`` starts from the i-th of
:func:`planning.pinch.problems.trial_initial_grasps` (n, seed=S) -- the thesis start perturbed
by up to +-3 mm, +-3 deg, like the thesis' manual placement -- on its own station whose
random draws (vision delays, spikes, noise) use ``random_seed = 1000 S + i``. A trial
depends only on (S, i) and the scenario, never on which worker runs it or in which
order, so the same seed gives the same errors whatever ``workers`` is (planning and wall
times are measured, so they vary).

:func:`run_trial` is the unit of work (top level, picklable); :func:`run_trials` runs
them in worker processes (``concurrent.futures.ProcessPoolExecutor`` with the
forkserver context on Linux, spawn elsewhere; each worker builds its own station) or in
this process for ``workers=1``.
"""

from __future__ import annotations

import concurrent.futures
import math
import multiprocessing
import sys
import time
import traceback

import numpy as np

from drake_slide.units import mm_deg

__all__ = [
    "error_array",
    "planning_time_array",
    "run_trial",
    "run_trials",
    "trial_seed",
    "trials_summary",
]


def trial_seed(seed: int, index: int) -> int:
    """The station's ``random_seed`` of trial ``index`` in a set seeded ``seed``."""
    return 1000 * int(seed) + int(index)


def run_trial(index: int, r_init, *, seed: int, iterations: int = 3,
              scenario_name: str = "Default", scenario_text: str = "{}",
              loop: str = "open") -> dict:
    """One trial: station from the scenario with the object at ``r_init`` [m, m, rad],
    ``iterations`` plan-and-execute iterations to the thesis goal. Returns JSON-ready
    numbers; a failed experiment or a refused plan is reported (``completed`` False,
    ``failure``), not raised. ``loop``: see :data:`hardware_sim.pinch.regrasp.LOOP_MODES`."""
    from hardware_sim.pinch.regrasp import run_regrasp, summarise
    from hardware_sim.pinch.scenario import GraspPlacement, load_scenario

    start, cpu_start = time.perf_counter(), time.process_time()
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


def _pool_context():
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


def run_trials(n: int = 10, *, iterations: int = 3, workers: int = 2, seed: int = 0,
               scenario_name: str = "Default", scenario_text: str = "{}",
               progress=None, loop: str = "open") -> list[dict]:
    """Run ``n`` seeded trials (see the module notes); ``progress(done, n, trial)`` is
    called as each finishes. Returns the trials in index order."""
    from hardware_sim.pinch.scenario import load_scenario
    from planning.pinch.problems import trial_initial_grasps

    for name, value, low in (("n", n, 1), ("iterations", iterations, 1),
                             ("workers", workers, 1), ("seed", seed, 0)):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ValueError(f"{name} = {value!r} breaks 'an integer >= {low}'")
    load_scenario(scenario_name=scenario_name, scenario_text=scenario_text)  # fail early
    starts = trial_initial_grasps(n, seed=seed)
    kwargs = dict(seed=seed, iterations=iterations, scenario_name=scenario_name,
                  scenario_text=scenario_text)
    if loop != "open":  # the open loop's calls stay as they were
        from hardware_sim.pinch.regrasp import LOOP_MODES

        if loop not in LOOP_MODES:
            raise ValueError(f"loop = {loop!r} is not one of {list(LOOP_MODES)}")
        kwargs["loop"] = loop
    results: dict[int, dict] = {}

    def done(trial):
        results[trial["trial"]] = trial
        if progress is not None:
            progress(len(results), n, trial)

    if workers == 1:
        for i, r in enumerate(starts):
            done(run_trial(i, r, **kwargs))
    else:
        with concurrent.futures.ProcessPoolExecutor(max_workers=min(workers, n),
                                                    mp_context=_pool_context()) as pool:
            futures = {pool.submit(run_trial, i, r, **kwargs): i
                       for i, r in enumerate(starts)}
            for future in concurrent.futures.as_completed(futures):
                i = futures[future]
                try:
                    done(future.result())
                except Exception as error:  # a worker crashed: report, keep the others
                    print(f"trial {i} crashed: {error}", file=sys.stderr)
                    traceback.print_exception(error, file=sys.stderr)
                    done({"trial": i, "completed": False, "failure": f"worker crashed: "
                          f"{error!r}", "iterations": [], "r_init_mm_mm_deg":
                          mm_deg(starts[i]), "random_seed": trial_seed(seed, i)})
    return [results[i] for i in range(n)]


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
