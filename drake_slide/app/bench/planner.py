"""Benchmarks of the 15-variable dynamic regrasp program; imported by ``drake-slide bench``.

* ``planner.one_shot``: the thesis' one-shot example (Sec. 4.7.1, r_init = [-0.011 m,
  -0.022 m, 164 deg] -> [0, 0, 180 deg]) planned with SNOPT, several repeats, against
  the same program solved by ``scipy.optimize.minimize(method="SLSQP")``
  (``PlannerConfig(solver="slsqp")``, the Python counterpart of the thesis' fmincon SQP)
  in the same run, alternating. Targets (issue 11): median <= 0.3 s, >= 5x SLSQP.
* ``planner.feasible``: 50 feasible-by-construction problems
  (:func:`planning.pinch.feasible_problems.cached_feasible_problems`, seed 0: each reached by
  a simulated arm motion within 0.8 x Table 4.1), SNOPT; SLSQP on the first 5 as the
  same-run baseline. Targets: success >= 95 %, median <= 1 s, p95 <= 3 s. Failures
  here are the planner's, and failures by the give-up rule are its false rejections.
* ``planner.feasible_jax``: the same 50 problems with the compiled rows
  (``PlannerConfig(evaluator="jax")``), alternating with the default dual evaluation.
* ``planner.heldout``: 120 more feasible-by-construction problems (30 each of seeds 1-4;
  the 50 of seed 0 are the set the planner was tuned on; 3 and 4 were first looked at
  after the re-timed slides were chosen on 1 and 2), the default planner
  alternating with ``PlannerConfig(slide_leads=(), slide_warps=())`` (the planner
  before the re-timed slides of 25 Dec): the success rate off the tuning set, and what
  the leads and warps add (they run only where the straight path and the compass
  detours miss, so the other problems get the same plans). The guess order's A/B
  (against ``push_first_score_ratio=0``) was this row's baseline on 25 Dec 00:47
  (README).
* ``planner.random20``: the 20 seeded problems of ``random_problems(20, seed=0)``, each
  planned once with SNOPT and once with SLSQP: successes and failures timed apart
  (target: failures decided in <= 2 s at p95).
* ``planner.replans``: 10 small corrections like the iterative loop's last replans
  (Sec. 4.7.2): r_init within +-1.5 mm and +-1.5 deg of the thesis goal. Target p95 <= 2 s.
* ``planner.station_corrections``: the 203 corrections the station's loop planned or
  tried after its first regrasp in the 25 Dec loop-compare grids
  (:func:`planning.pinch.problems.station_corrections`), at the friction the loop
  planned with, each elbow band in turn as the station does; successes and failures
  timed apart (target: a "no" within 2 s), against the same plans without the
  refinement stop (``refine_stop_unfeasible=False``, re-planned where the stop acted).
  ``--quick``: every 20th problem.

"Planning time" is the planner's own ``plan.solve_time``: heuristic initial guess, NLP
solves (all starts, the robust solve) and, when validation asked for it, the refined
re-solve. The wall time of the whole call (plus building and validating the plan by
forward simulation) and the process CPU time are reported in ``extra`` (the CPU time is
less sensitive to other load on the machine); so are evaluations, starts and the
median seconds of each stage. Every call validates its plan, so success counts are of
validated plans. ``--quick`` uses 3 repeats and 5 problems per set.
"""

from __future__ import annotations

import math
import time

import numpy as np

from drake_slide.app.bench import harness as bench
from planning.pinch.problems import THESIS_GOAL, THESIS_INIT, random_grasp, random_problems
from planning.pinch.regrasp_program import PlannerConfig, plan_dynamic_regrasp

__all__ = ["timed_plan"]

# Issue 11 targets.
PLANNING_TIME_TARGET = 0.3
FEASIBLE_MEDIAN_TARGET = 1.0
DECISION_P95_TARGET = 2.0


def timed_plan(r_init, r_goal, *, solver: str, evaluator: str = "dual",
               **config_fields) -> tuple[object, float, float]:
    """Plan (with validation; further PlannerConfig fields as keywords); return (plan,
    wall seconds, CPU seconds of the call)."""
    start, cpu = time.perf_counter(), time.process_time()
    config = PlannerConfig(solver=solver, evaluator=evaluator, **config_fields)
    plan = plan_dynamic_regrasp(r_init, r_goal, config=config)
    return plan, time.perf_counter() - start, time.process_time() - cpu


def _timed_variant(name: str, r_init, r_goal):
    """timed_plan for a run name "solver" or "solver_jax" (the compiled rows)."""
    solver, _, evaluator = name.partition("_")
    return timed_plan(r_init, r_goal, solver=solver, evaluator=evaluator or "dual")


def _percentiles(values) -> tuple[float, float, float]:
    values = np.asarray(values, float)
    if values.size == 0:
        return math.nan, math.nan, math.nan
    return (float(np.median(values)), float(np.percentile(values, 25)),
            float(np.percentile(values, 75)))


def _p95(values) -> float | None:
    values = np.asarray(values, float)
    return round(float(np.percentile(values, 95)), 3) if values.size else None


def _median(values) -> float | None:
    values = np.asarray(values, float)
    return round(float(np.median(values)), 3) if values.size else None


def _effort(runs) -> dict:
    """Evaluations, starts and median stage seconds over (plan, wall, cpu) runs."""
    plans = [p for p, _, _ in runs]
    stages = sorted({k for p in plans for k in p.stage_times})
    return {
        "evaluations per plan, median [p95]": [_median([p.evaluations for p in plans]),
                                               _p95([p.evaluations for p in plans])],
        "starts tried, median [max]": [_median([p.starts_tried for p in plans]),
                                       int(max(p.starts_tried for p in plans))],
        "median stage seconds (over the plans that ran the stage)": {
            k: _median([p.stage_times[k] for p in plans if k in p.stage_times])
            for k in stages},
        # The robust solve's result: the slip margin of the validated plans (the plan
        # still slides with friction up to (1 + m) x the planner's) and how many are left
        # at the first solve's floor (PlannerConfig.slip_margin).
        "slip margin of validated plans, median [count at the floor]": _margins(plans),
    }


def _margins(plans) -> list:
    margins = [p.constraint_residuals["slip_margin"] for p in plans
               if p.success and "slip_margin" in p.constraint_residuals]
    if not margins:
        return [None, 0]
    floor = PlannerConfig().slip_margin
    return [_median(margins), sum(m <= floor + 1e-9 for m in margins)]


def _result(*, name, description, ours, theirs, repeats, extra, limit,
            limit_on_p95: bool = False,
            baseline_name: str = "same program, scipy.optimize.minimize(method='SLSQP')",
            ) -> bench.BenchResult:
    median, p25, p75 = _percentiles(ours)
    b_median, b_p25, b_p75 = _percentiles(theirs)
    return bench.BenchResult(
        name=name, description=description, unit="s", median=median, p25=p25, p75=p75,
        baseline_name=baseline_name,
        baseline_median=b_median, baseline_p25=b_p25, baseline_p75=b_p75,
        limit=limit, repeats=repeats, extra=extra,
        limit_statistic="p95" if limit_on_p95 else "median",
        limit_value=_p95(ours) if limit_on_p95 else None,
    )


def _split(runs) -> dict:
    """Successes and failures timed apart (planning time, wall, CPU)."""
    out = {}
    for label, keep in (("successes", True), ("failures", False)):
        sel = [(p, w, c) for p, w, c in runs if p.success == keep]
        out[f"{label}: count, median / p95 solve_time [s]"] = [
            len(sel), _median([p.solve_time for p, _, _ in sel]),
            _p95([p.solve_time for p, _, _ in sel])]
        out[f"{label}: median / p95 CPU [s]"] = [_median([c for _, _, c in sel]),
                                                 _p95([c for _, _, c in sel])]
    return out


@bench.register("planner.one_shot",
                "thesis one-shot regrasp (Sec. 4.7.1), 15-variable program, SNOPT")
def bench_one_shot(quick: bool) -> bench.BenchResult:
    repeats = 3 if quick else 7
    timed_plan(THESIS_INIT, THESIS_GOAL, solver="snopt")  # warm-up (imports, caches)
    # The compiled rows (evaluator jax) after their own warm-up: the first plan of a
    # process imports jax and traces (and compiles, without the disk cache).
    start = time.perf_counter()
    timed_plan(THESIS_INIT, THESIS_GOAL, solver="snopt", evaluator="jax")
    jax_first = time.perf_counter() - start
    runs = {"snopt": [], "slsqp": [], "snopt_jax": []}
    for _ in range(repeats):  # alternate so machine noise hits all
        for solver in runs:
            runs[solver].append(_timed_variant(solver, THESIS_INIT, THESIS_GOAL))
    jax_runs = runs.pop("snopt_jax")
    plan = runs["snopt"][-1][0]
    baseline_plan = runs["slsqp"][-1][0]
    extra = {
        "T1/T2/T3 [s] (SNOPT)": [round(float(v), 3) for v in plan.phase_times],
        "T1/T2/T3 [s] (SLSQP)": [round(float(v), 3) for v in baseline_plan.phase_times],
        "thesis T1/T2/T3 [s]": [0.64, 0.29, 1.33],
        "utilisation of Table 4.1 (SNOPT)": round(
            float(plan.constraint_residuals.get("utilisation", math.nan)), 3),
        "validated plans (SNOPT, SLSQP)": [sum(p.success for p, _, _ in runs[s]) for s in runs],
        "wall time with validation, median [s] (SNOPT, SLSQP)": [
            _median([w for _, w, _ in runs[s]]) for s in runs],
        "CPU time with validation, median [s] (SNOPT, SLSQP)": [
            _median([c for _, _, c in runs[s]]) for s in runs],
        "CPU ratio SLSQP / SNOPT": round(
            float(np.median([c for _, _, c in runs["slsqp"]])
                  / np.median([c for _, _, c in runs["snopt"]])), 2),
        "SNOPT effort": _effort(runs["snopt"]),
        "SLSQP evaluations per plan": _median([p.evaluations for p, _, _ in runs["slsqp"]]),
        "SNOPT with evaluator jax: median solve_time [s], ratio to dual SNOPT, to SLSQP": [
            _median([p.solve_time for p, _, _ in jax_runs]),
            round(float(np.median([p.solve_time for p, _, _ in runs["snopt"]])
                        / np.median([p.solve_time for p, _, _ in jax_runs])), 2),
            round(float(np.median([p.solve_time for p, _, _ in runs["slsqp"]])
                        / np.median([p.solve_time for p, _, _ in jax_runs])), 2)],
        "SNOPT with evaluator jax: validated, evaluations per plan, first plan's wall [s]": [
            sum(p.success for p, _, _ in jax_runs),
            _median([p.evaluations for p, _, _ in jax_runs]), round(jax_first, 2)],
    }
    return _result(
        name="planner.one_shot",
        description="plan the thesis one-shot regrasp (solve_time: guess + SNOPT solves)",
        ours=[p.solve_time for p, _, _ in runs["snopt"]],
        theirs=[p.solve_time for p, _, _ in runs["slsqp"]],
        repeats=repeats, extra=extra, limit=PLANNING_TIME_TARGET,
    )


@bench.register("planner.feasible",
                "50 feasible-by-construction regrasps (planning.pinch.feasible_problems), SNOPT")
def bench_feasible(quick: bool) -> bench.BenchResult:
    from planning.pinch.feasible_problems import cached_feasible_problems

    problems = cached_feasible_problems(50, seed=0)
    problems = problems[:5] if quick else problems
    runs = [timed_plan(p.r_init, p.r_goal, solver="snopt") for p in problems]
    baseline = [timed_plan(p.r_init, p.r_goal, solver="slsqp") for p in problems[:5]]
    successes = sum(p.success for p, _, _ in runs)
    failed = [(i, p) for i, (p, _, _) in enumerate(runs) if not p.success]
    sizes = np.array([p.size for p in problems])
    extra = {
        "problems": len(problems),
        "success rate (target >= 0.95)": round(successes / len(problems), 3),
        "p95 solve_time [s] (target <= 3)": _p95([p.solve_time for p, _, _ in runs]),
        **_split(runs),
        **_effort(runs),
        "false rejections by the give-up rule": sum("gave up" in p.reason for _, p in failed),
        "failed problems (index: reason)": {i: p.reason[:160] for i, p in failed},
        "regrasp sizes: translation mm [min, median, max]": [
            round(float(v) * 1e3, 1) for v in np.percentile(sizes[:, 0], [0, 50, 100])],
        "regrasp sizes: rotation deg [min, median, max]": [
            round(math.degrees(float(v)), 1) for v in np.percentile(sizes[:, 1], [0, 50, 100])],
        "SLSQP on the first 5: validated, median solve_time [s]": [
            sum(p.success for p, _, _ in baseline),
            _median([p.solve_time for p, _, _ in baseline])],
    }
    return _result(
        name="planner.feasible",
        description=f"plan {len(problems)} feasible-by-construction regrasps (solve_time)",
        ours=[p.solve_time for p, _, _ in runs], theirs=[p.solve_time for p, _, _ in baseline],
        repeats=1, extra=extra, limit=FEASIBLE_MEDIAN_TARGET,
    )


@bench.register("planner.feasible_jax",
                "the 50 feasible-by-construction regrasps with the compiled rows (evaluator jax)")
def bench_feasible_jax(quick: bool) -> bench.BenchResult:
    """``planner.feasible`` with ``PlannerConfig(evaluator="jax")``, alternating problem by
    problem with the default dual evaluation (the same-run baseline), after one warm-up
    plan (jax's import, tracing and compilation are the first plan's, not counted)."""
    from planning.pinch.feasible_problems import cached_feasible_problems

    problems = cached_feasible_problems(50, seed=0)
    problems = problems[:5] if quick else problems
    start = time.perf_counter()
    timed_plan(THESIS_INIT, THESIS_GOAL, solver="snopt", evaluator="jax")
    first = time.perf_counter() - start
    runs, baseline = [], []
    for k, p in enumerate(problems):
        order = ("jax", "dual") if k % 2 == 0 else ("dual", "jax")
        for evaluator in order:
            out = runs if evaluator == "jax" else baseline
            out.append(timed_plan(p.r_init, p.r_goal, solver="snopt", evaluator=evaluator))
    extra = {
        "problems": len(problems),
        "validated (jax, dual)": [sum(p.success for p, _, _ in runs),
                                  sum(p.success for p, _, _ in baseline)],
        "p95 solve_time [s] (jax, dual; target <= 3)": [
            _p95([p.solve_time for p, _, _ in runs]),
            _p95([p.solve_time for p, _, _ in baseline])],
        **_effort(runs),
        "dual evaluations per plan (median, p95)": [
            _median([p.evaluations for p, _, _ in baseline]),
            _p95([p.evaluations for p, _, _ in baseline])],
        "seconds per evaluation, median over plans (jax, dual)": [
            round(float(np.median([p.solve_time / max(p.evaluations, 1)
                                   for p, _, _ in r])), 4) for r in (runs, baseline)],
        "warm-up plan's wall time [s] (import, trace, compile or disk cache)": round(first, 2),
    }
    return _result(
        name="planner.feasible_jax",
        description=f"plan {len(problems)} feasible-by-construction regrasps, evaluator jax "
                    "(solve_time; baseline: the dual evaluation, alternating)",
        ours=[p.solve_time for p, _, _ in runs], theirs=[p.solve_time for p, _, _ in baseline],
        repeats=1, extra=extra, limit=FEASIBLE_MEDIAN_TARGET,
        baseline_name="same program and solver, the dual evaluation (default), alternating",
    )


def _retimed(runs) -> dict:
    """index -> "lead <lambda>" or "warp <a>" for the validated plans whose slide was
    re-timed (PlannerConfig.slide_leads, slide_warps)."""
    from planning.pinch.plan import slide_lead

    out = {}
    for i, (plan, _, _) in enumerate(runs):
        lead = slide_lead(plan) if plan.success else None
        if lead is not None:
            out[i] = f"lead {lead:.2g}"
        elif plan.success and plan.slide_warp:
            out[i] = f"warp {plan.slide_warp:g}"
    return out


@bench.register("planner.heldout",
                "120 held-out feasible-by-construction regrasps (seeds 1-4): default vs "
                "no re-timed slides, alternating")
def bench_heldout(quick: bool) -> bench.BenchResult:
    from planning.pinch.feasible_problems import cached_feasible_problems

    problems = [p for seed in (1, 2, 3, 4) for p in cached_feasible_problems(30, seed=seed)]
    problems = problems[:5] if quick else problems
    fields = {"default": {}, "no_warps": {"slide_leads": (), "slide_warps": ()}}
    runs = {name: [] for name in fields}
    for k, p in enumerate(problems):
        for name in (("default", "no_warps") if k % 2 == 0 else ("no_warps", "default")):
            runs[name].append(timed_plan(p.r_init, p.r_goal, solver="snopt", **fields[name]))
    times = {name: [p.solve_time for p, _, _ in r] for name, r in runs.items()}
    extra = {
        "problems": len(problems),
        "success rate (default, no leads or warps; target >= 0.95)": [
            round(sum(p.success for p, _, _ in runs[n]) / len(problems), 3) for n in runs],
        "p95 solve_time [s] (default, no leads or warps)": [_p95(times[n]) for n in runs],
        **_split(runs["default"]),
        **_effort(runs["default"]),
        "no leads or warps: evaluations per plan, median [p95]": [
            _median([p.evaluations for p, _, _ in runs["no_warps"]]),
            _p95([p.evaluations for p, _, _ in runs["no_warps"]])],
        "planned re-timed (index: how)": _retimed(runs["default"]),
        "failed problems, default (index: reason)": {
            i: p.reason[:160] for i, (p, _, _) in enumerate(runs["default"]) if not p.success},
        "failed problems, no leads or warps (index)": [
            i for i, (p, _, _) in enumerate(runs["no_warps"]) if not p.success],
    }
    return _result(
        name="planner.heldout",
        description=f"plan {len(problems)} held-out feasible-by-construction regrasps "
                    "(seeds 1-4: indices 0-29, 30-59, 60-89, 90-119; solve_time)",
        ours=times["default"], theirs=times["no_warps"], repeats=1, extra=extra,
        limit=FEASIBLE_MEDIAN_TARGET,
        baseline_name="the same problems with slide_leads=(), slide_warps=() (no re-timed "
                      "slides), alternating",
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
    times = {s: [p.solve_time for p, _, _ in runs[s]] for s in runs}
    successes = {s: sum(p.success for p, _, _ in runs[s]) for s in runs}
    extra = {
        "problems": count,
        "p95 [s] (SNOPT, SLSQP)": [_p95(times[s]) for s in runs],
        "validated plans (SNOPT, SLSQP)": [successes["snopt"], successes["slsqp"]],
        **{"SNOPT " + k: v for k, v in _split(runs["snopt"]).items()},
        **{"SLSQP " + k: v for k, v in _split(runs["slsqp"]).items()},
        "SNOPT failures (index: reason)": {
            i: p.reason[:200] for i, (p, _, _) in enumerate(runs["snopt"]) if not p.success},
        **{"SNOPT " + k: v for k, v in _effort(runs["snopt"]).items()},
    }
    return _result(
        name="planner.random20",
        description=f"plan {count} seeded random regrasps to [0, 0, 180 deg] (solve_time)",
        ours=times["snopt"], theirs=times["slsqp"], repeats=1, extra=extra, limit=None,
    )


def replan_problems(count: int, *, seed: int = 0) -> list:
    """Small corrections like the iterative loop's last replans: r_init within +-1.5 mm
    and +-1.5 deg of the thesis goal (seeded)."""
    from drake_slide.params import PinchGraspParams

    rng = np.random.default_rng(seed)
    params = PinchGraspParams()
    return [(random_grasp(rng, params, position_spread=1.5e-3, angle_spread_deg=1.5),
             THESIS_GOAL.copy()) for _ in range(count)]


@bench.register("planner.replans",
                "10 small corrections (+-1.5 mm, +-1.5 deg from the thesis goal), SNOPT")
def bench_replans(quick: bool) -> bench.BenchResult:
    problems = replan_problems(5 if quick else 10, seed=0)
    timed_plan(THESIS_INIT, THESIS_GOAL, solver="snopt", evaluator="jax")  # jax's warm-up
    runs = {"snopt": [], "slsqp": [], "snopt_jax": []}
    for r_init, r_goal in problems:
        for solver in runs:
            runs[solver].append(_timed_variant(solver, r_init, r_goal))
    jax_runs = runs.pop("snopt_jax")
    times = {s: [p.solve_time for p, _, _ in runs[s]] for s in runs}
    jax_times = [p.solve_time for p, _, _ in jax_runs]
    extra = {
        "problems": len(problems),
        "p95 solve_time [s] (SNOPT, SLSQP) (target <= 2)": [_p95(times[s]) for s in runs],
        "validated plans (SNOPT, SLSQP)": [sum(p.success for p, _, _ in runs[s]) for s in runs],
        **{"SNOPT " + k: v for k, v in _split(runs["snopt"]).items()},
        **{"SNOPT " + k: v for k, v in _effort(runs["snopt"]).items()},
        "SNOPT failures (index: reason)": {
            i: p.reason[:200] for i, (p, _, _) in enumerate(runs["snopt"]) if not p.success},
        "SNOPT with evaluator jax: median, p95 solve_time [s], validated, evaluations": [
            _median(jax_times), _p95(jax_times), sum(p.success for p, _, _ in jax_runs),
            _median([p.evaluations for p, _, _ in jax_runs])],
    }
    return _result(
        name="planner.replans",
        description=f"plan {len(problems)} small corrections (solve_time)",
        ours=times["snopt"], theirs=times["slsqp"], repeats=1, extra=extra,
        limit=DECISION_P95_TARGET, limit_on_p95=True,
    )


def _station_plan(problem: dict, stopped: list | None = None, **config_fields):
    """Plan one station correction with the station's planner
    (:class:`hardware_sim.pinch.regrasp.StationPlanner`: each elbow band in turn until one
    plans; no clearance check, which needs the station's plant): (its plan with the
    bands' summed solve_time, evaluations and stage seconds, wall seconds, CPU seconds).
    Appends True to ``stopped`` when the refinement stop acted in any band, else False."""
    import dataclasses

    from drake_slide.params import PinchGraspParams
    from hardware_sim.pinch.regrasp import StationPlanner

    params = dataclasses.replace(PinchGraspParams(), mu=float(problem["mu"]))
    planner = StationPlanner()
    start, cpu = time.perf_counter(), time.process_time()
    plan = planner(problem["r_init"], problem["r_goal"], params=params,
                   config=PlannerConfig(**config_fields))
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    bands = planner.last_plans
    if stopped is not None:
        stopped.append(any("refinement stopped" in p.solver_status for p in bands))
    stages = {}
    for p in bands:
        for k, v in p.stage_times.items():
            stages[k] = stages.get(k, 0.0) + v
    plan = dataclasses.replace(plan, solve_time=sum(p.solve_time for p in bands),
                               evaluations=sum(p.evaluations for p in bands),
                               stage_times=stages)
    return plan, wall, cpu


@bench.register("planner.station_corrections",
                "203 corrections the station loop planned or tried after its first regrasp "
                "(25 Dec grids), with the station's elbow bands; the refinement stop against none")
def bench_station_corrections(quick: bool) -> bench.BenchResult:
    from planning.pinch.problems import station_corrections

    problems = station_corrections()
    problems = problems[::20] if quick else problems
    flags: list = []
    runs = [_station_plan(p, flags) for p in problems]
    # The refinement stop (PlannerConfig.refine_stop_unfeasible) changes nothing before
    # it acts, so the baseline is re-planned only where it acted (in any elbow band);
    # elsewhere it is the same plan.
    stopped = [i for i, flag in enumerate(flags) if flag]
    without = {i: _station_plan(problems[i], refine_stop_unfeasible=False) for i in stopped}
    baseline = [without.get(i, run) for i, run in enumerate(runs)]
    times = [p.solve_time for p, _, _ in runs]
    extra = {
        "problems": len(problems),
        "planned (target: every 'no' within 2 s)": sum(p.success for p, _, _ in runs),
        **_split(runs),
        **_effort(runs),
        "p95 solve_time [s] (all)": _p95(times),
        "refinement stopped (index: seconds with the stop, without; planned with, without)": {
            i: [round(runs[i][0].solve_time, 2), round(without[i][0].solve_time, 2),
                runs[i][0].success, without[i][0].success] for i in stopped},
        "failures without the stop: count, median / p95 solve_time [s]": [
            sum(not p.success for p, _, _ in baseline),
            _median([p.solve_time for p, _, _ in baseline if not p.success]),
            _p95([p.solve_time for p, _, _ in baseline if not p.success])],
        "failed problems (index: friction, plan, reason)": {
            i: [problems[i]["friction"], problems[i]["plan"], p.reason[:200]]
            for i, (p, _, _) in enumerate(runs) if not p.success},
        "slowest five (index: solve_time [s], planned)": {
            i: [round(runs[i][0].solve_time, 2), runs[i][0].success]
            for i in np.argsort(times)[::-1][:5].tolist()},
    }
    return _result(
        name="planner.station_corrections",
        description=f"plan {len(problems)} station corrections (solve_time over the elbow "
                    "bands tried)",
        ours=times, theirs=[p.solve_time for p, _, _ in baseline], repeats=1, extra=extra,
        limit=DECISION_P95_TARGET, limit_on_p95=True,
        baseline_name="the same plans with refine_stop_unfeasible=False (re-planned where "
                      "the stop acted)",
    )
