"""Benchmarks of the 15-variable dynamic regrasp program; imported by ``drake-slide bench``.

* ``planner.one_shot``: the thesis' one-shot example (Sec. 4.7.1, r_init = [-0.011 m,
  -0.022 m, 164 deg] -> [0, 0, 180 deg]) planned with SNOPT, several repeats, against
  the same program solved by ``scipy.optimize.minimize(method="SLSQP")``
  (``PlannerConfig(solver="slsqp")``, the Python counterpart of the thesis' fmincon SQP)
  in the same run, alternating. Target: median <= 0.3 s.
* ``planner.random20``: the 20 seeded problems of ``random_problems(20, seed=0)``, each
  planned once with SNOPT and once with SLSQP: median and p95 planning time and the
  number of validated plans per solver. Target: median <= 0.3 s with SNOPT.

"Planning time" is the planner's own ``plan.solve_time``: heuristic initial guess, NLP
solve (all multi-starts) and, when validation asked for it, the refined re-solve. The
wall time of the whole call (plus building the trajectories and validating them by
forward simulation) is reported in ``extra``. Every call validates its plan, so the
success counts are of validated plans. ``--quick`` uses 3 repeats and 5 problems.
"""

from __future__ import annotations

import math
import time

import numpy as np

from drake_slide.app.bench import harness as bench
from planning.pinch.problems import THESIS_GOAL, THESIS_INIT, random_problems
from planning.pinch.regrasp_program import PlannerConfig, plan_dynamic_regrasp

__all__ = ["timed_plan"]

# Issue 3: median planning time <= 0.3 s with SNOPT.
PLANNING_TIME_TARGET = 0.3


def timed_plan(r_init, r_goal, *, solver: str) -> tuple[object, float]:
    """Plan (with validation) and return (plan, wall seconds of the whole call)."""
    start = time.perf_counter()
    plan = plan_dynamic_regrasp(r_init, r_goal, config=PlannerConfig(solver=solver))
    return plan, time.perf_counter() - start


def _percentiles(values) -> tuple[float, float, float]:
    values = np.asarray(values, float)
    return (float(np.median(values)), float(np.percentile(values, 25)),
            float(np.percentile(values, 75)))


def _p95(values) -> float:
    return float(np.percentile(np.asarray(values, float), 95))


def _result(*, name, description, ours, theirs, repeats, extra) -> bench.BenchResult:
    median, p25, p75 = _percentiles(ours)
    b_median, b_p25, b_p75 = _percentiles(theirs)
    return bench.BenchResult(
        name=name, description=description, unit="s", median=median, p25=p25, p75=p75,
        baseline_name="same program, scipy.optimize.minimize(method='SLSQP')",
        baseline_median=b_median, baseline_p25=b_p25, baseline_p75=b_p75,
        limit=PLANNING_TIME_TARGET, repeats=repeats, extra=extra,
    )


@bench.register("planner.one_shot",
                "thesis one-shot regrasp (Sec. 4.7.1), 15-variable program, SNOPT")
def bench_one_shot(quick: bool) -> bench.BenchResult:
    repeats = 3 if quick else 7
    timed_plan(THESIS_INIT, THESIS_GOAL, solver="snopt")  # warm-up (imports, caches)
    runs = {"snopt": [], "slsqp": []}
    for _ in range(repeats):  # alternate so machine noise hits both
        for solver in runs:
            runs[solver].append(timed_plan(THESIS_INIT, THESIS_GOAL, solver=solver))
    plan = runs["snopt"][-1][0]
    baseline_plan = runs["slsqp"][-1][0]
    extra = {
        "T1/T2/T3 [s] (SNOPT)": [round(float(v), 3) for v in plan.phase_times],
        "T1/T2/T3 [s] (SLSQP)": [round(float(v), 3) for v in baseline_plan.phase_times],
        "thesis T1/T2/T3 [s]": [0.64, 0.29, 1.33],
        "utilisation of Table 4.1 (SNOPT)": round(
            float(plan.constraint_residuals.get("utilisation", math.nan)), 3),
        "validated plans (SNOPT, SLSQP)": [sum(p.success for p, _ in runs[s]) for s in runs],
        "wall time with validation, median [s] (SNOPT, SLSQP)": [
            round(float(np.median([w for _, w in runs[s]])), 3) for s in runs],
    }
    return _result(
        name="planner.one_shot",
        description="plan the thesis one-shot regrasp (solve_time: guess + SNOPT solve)",
        ours=[p.solve_time for p, _ in runs["snopt"]],
        theirs=[p.solve_time for p, _ in runs["slsqp"]],
        repeats=repeats, extra=extra,
    )


@bench.register("planner.random20",
                "20 seeded regrasp problems (random_problems(20, seed=0)), SNOPT")
def bench_random20(quick: bool) -> bench.BenchResult:
    count = 5 if quick else 20
    problems = random_problems(count, seed=0)
    runs = {"snopt": [], "slsqp": []}
    for r_init, r_goal in problems:
        for solver in runs:
            runs[solver].append(timed_plan(r_init, r_goal, solver=solver))
    times = {s: [p.solve_time for p, _ in runs[s]] for s in runs}
    successes = {s: sum(p.success for p, _ in runs[s]) for s in runs}
    over_limit = sum(
        (not p.success) and "needs" in p.reason for p, _ in runs["snopt"])
    extra = {
        "problems": count,
        "p95 [s] (SNOPT, SLSQP)": [round(_p95(times[s]), 3) for s in runs],
        "validated plans (SNOPT, SLSQP)": [successes["snopt"], successes["slsqp"]],
        "SNOPT failures whose best motion exceeds the rate limits": over_limit,
        "median of successful solves [s] (SNOPT, SLSQP)": [
            round(float(np.median([p.solve_time for p, _ in runs[s] if p.success])), 3)
            if successes[s] else None for s in runs],
        "wall time with validation, median [s] (SNOPT, SLSQP)": [
            round(float(np.median([w for _, w in runs[s]])), 3) for s in runs],
    }
    return _result(
        name="planner.random20",
        description=f"plan {count} seeded random regrasps to [0, 0, 180 deg] (solve_time)",
        ours=times["snopt"], theirs=times["slsqp"], repeats=1, extra=extra,
    )
