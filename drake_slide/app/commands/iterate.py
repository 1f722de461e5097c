"""``drake-slide iterate``: iterative planning and execution on the analytic simulator.

Repeatability trials of Secs. 4.7.2-4.7.3: trial 0 starts at the thesis' one-shot grasp
r_init = [-0.011 m, -0.022 m, 164 deg], the others at seeded perturbations of it
(:func:`planning.pinch.problems.trial_initial_grasps`, "placed at approximately the same
initial configuration"); every trial runs :func:`planning.pinch.iterate.iterate_regrasp` to
the goal [0, 0, 180 deg] with an :class:`planning.pinch.iterate.AnalyticExecutor` whose "true"
friction (``--true-mu``) differs from the planner's 0.16, with hand-tracking error and
measurement noise, all seeded from ``--seed``.

Writes to ``--out`` (default ``out/iterate``): ``summary.json`` (every iteration of
every trial, and per-iteration statistics), ``fig4_15_trial0.png`` (planned vs actual
r_f^B(t) of trial 0), ``fig4_17_repeatability.png`` (relative-position change and error
per axis per iteration) and ``fig4_18_planning_time.png``, as one output set
(``drake_slide.app.outputs``: ``--out`` checked before any work, swapped in at the end).
Exit code 0 when every trial ran all its iterations (or reached the goal early), 1
otherwise (the summary says why).
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from drake_slide.app.outputs import OutputSet, to_json
from drake_slide.app.progress import Progress

# Upper bounds of the counts (each iteration plans and simulates for ~1 s of CPU).
MAX_TRIALS = 1000
MAX_ITERATIONS = 100


def add_arguments(parser) -> None:
    parser.add_argument("--trials", type=int, default=10, metavar="N",
                        help="number of trials (default 10, as Sec. 4.7.3)")
    parser.add_argument("--iterations", type=int, default=3, metavar="K",
                        help="plan-execute iterations per trial (default 3)")
    parser.add_argument("--true-mu", type=float, default=None, metavar="MU",
                        help="friction coefficient of the simulated world [-] (default "
                             "0.17; the planner uses Table 4.2's 0.16)")
    parser.add_argument("--seed", type=int, default=0, metavar="S",
                        help="seed of the initial grasps and of every executor (default 0)")
    parser.add_argument("--out", default="out/iterate", metavar="DIR",
                        help="output folder for summary.json and PNGs (default out/iterate)")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--json", action="store_true",
                        help="print the summary JSON on stdout instead of the table")


def trial_seed(seed: int, trial: int) -> int:
    """Executor seed of one trial: independent streams from (seed, trial)."""
    return int(np.random.SeedSequence([seed, trial]).generate_state(1)[0])


def trial_starts(trials: int, seed: int) -> list:
    """Trial 0 at the thesis' r_init, the others at seeded perturbations of it."""
    from planning.pinch.problems import THESIS_INIT, trial_initial_grasps

    starts = [THESIS_INIT.copy()]
    if trials > 1:
        starts += trial_initial_grasps(trials - 1, seed=seed)
    return starts


def _check_args(args) -> None:
    if not 1 <= args.trials <= MAX_TRIALS:
        raise ValueError(f"--trials = {args.trials} breaks '1 <= trials <= {MAX_TRIALS}'")
    if not 1 <= args.iterations <= MAX_ITERATIONS:
        raise ValueError(f"--iterations = {args.iterations} breaks "
                         f"'1 <= iterations <= {MAX_ITERATIONS}'")
    if args.true_mu is not None and not (math.isfinite(args.true_mu) and args.true_mu > 0):
        raise ValueError(f"--true-mu = {args.true_mu} breaks 'a finite friction coefficient > 0'")


def _stats(values) -> dict | None:
    values = np.asarray(values, float)
    if values.size == 0:
        return None
    return {"mean": float(np.mean(values)), "median": float(np.median(values)),
            "p25": float(np.percentile(values, 25)), "p75": float(np.percentile(values, 75)),
            "min": float(np.min(values)), "max": float(np.max(values)), "count": int(values.size)}


def per_iteration_statistics(reports, iterations: int) -> list:
    """Per iteration over the trials: |error| per axis after it (mm, mm, deg), planning time."""
    rows = []
    for k in range(iterations):
        errors, norms, times, planned = [], [], [], 0
        for report in reports:
            recs = [r for r in report.records if r.index == k]
            if not recs:
                continue
            rec = recs[0]
            times.append(rec.planning_time)
            planned += int(rec.plan_success)
            after = rec.error_after(report.r_goal)
            if after is not None:
                errors.append([1e3 * after[0], 1e3 * after[1], math.degrees(after[2])])
                norms.append(1e3 * math.hypot(after[0], after[1]))
        errors = np.abs(np.array(errors)).reshape(-1, 3)
        rows.append({
            "iteration": k,
            "trials_reached": len(times),
            "plans_found": planned,
            "abs_error_after_x_mm": _stats(errors[:, 0]),
            "abs_error_after_y_mm": _stats(errors[:, 1]),
            "abs_error_after_theta_deg": _stats(errors[:, 2]),
            "position_error_after_mm": _stats(norms),
            "planning_time_s": _stats(times),
        })
    return rows


def run(args) -> int:
    _check_args(args)
    with OutputSet(args.out, command="iterate") as out:  # checked before any work
        summary, trials = _run(args, out)
    if args.json:
        print(to_json(summary))
    else:
        _report(summary)
    return 0 if all(t["completed"] for t in trials) else 1


def _run(args, out: OutputSet) -> tuple[dict, list]:
    from drake_slide.app.figures.pinch import (
        iteration_figure,
        planning_time_figure,
        repeatability_figure,
        save_figure,
    )
    from drake_slide.params import PinchGraspParams
    from planning.pinch.iterate import AnalyticExecutor, AnalyticExecutorConfig, iterate_regrasp
    from planning.pinch.problems import THESIS_GOAL

    started = time.perf_counter()
    defaults = AnalyticExecutorConfig()
    true_mu = defaults.true_mu if args.true_mu is None else float(args.true_mu)
    starts = trial_starts(args.trials, args.seed)
    reports, trials = [], []
    total = args.trials * args.iterations
    with Progress(total, "iterate", enabled=not args.json) as bar:
        for trial, r_init in enumerate(starts):
            seed = trial_seed(args.seed, trial)
            executor = AnalyticExecutor(
                r_init, config=AnalyticExecutorConfig(true_mu=true_mu, seed=seed))
            done_before = bar.done

            def step(k, record, trial=trial):
                err = record.error_after(THESIS_GOAL)
                note = "" if err is None else f"{1e3 * math.hypot(err[0], err[1]):.1f} mm"
                bar.update(1, f"trial {trial} it {k} {note}")

            trial_start = time.perf_counter()
            report = iterate_regrasp(executor, THESIS_GOAL, iterations=args.iterations,
                                     progress=step)
            # Iterations skipped (early stop or failure) still advance the bar.
            bar.update(done_before + args.iterations - bar.done, f"trial {trial} done")
            reports.append(report)
            trials.append({
                "trial": trial,
                "executor_seed": seed,
                "r_init_m_m_deg": [float(r_init[0]), float(r_init[1]),
                                   float(math.degrees(r_init[2]))],
                "wall_time_s": time.perf_counter() - trial_start,
                "completed": _completed(report, args.iterations),
                **report.summary(),
            })
    summary = {
        "trials": args.trials,
        "iterations": args.iterations,
        "seed": args.seed,
        "true_mu": true_mu,
        "planning_mu": float(PinchGraspParams().mu),
        "executor": "analytic pinch simulator (AnalyticExecutor)",
        "per_iteration": per_iteration_statistics(reports, args.iterations),
        "trial_results": trials,
    }
    written = []
    if not args.no_figures:
        for name, fig in (("fig4_15_trial0.png", iteration_figure(reports[0])),
                          ("fig4_17_repeatability.png", repeatability_figure(reports)),
                          ("fig4_18_planning_time.png", planning_time_figure(reports))):
            save_figure(fig, out.path(name))
            written.append(out.final_path(name))
    summary["wall_time_s"] = time.perf_counter() - started
    summary["written"] = [str(p) for p in written] + [str(out.final_path("summary.json"))]
    out.write_json("summary.json", summary)
    return summary, trials


def _completed(report, iterations: int) -> bool:
    return (report.stopped_because == f"completed {iterations} iterations"
            or report.stopped_because.startswith("measured grasp within tolerance"))


def _fmt(stats, digits: int = 2) -> str:
    if stats is None:
        return "-"
    return f"{stats['mean']:.{digits}f} [{stats['min']:.{digits}f}, {stats['max']:.{digits}f}]"


def _report(summary: dict) -> None:
    print(f"{summary['trials']} trials x {summary['iterations']} iterations, true mu = "
          f"{summary['true_mu']:g} (planning mu = {summary['planning_mu']}), seed "
          f"{summary['seed']}")
    print("mean [min, max] over trials of |error to the goal| after each iteration:")
    print(f"{'iter':>4} {'plans':>6} {'|x| mm':>22} {'|y| mm':>22} {'|theta| deg':>22} "
          f"{'planning s':>22}")
    for row in summary["per_iteration"]:
        print(f"{row['iteration']:>4} {row['plans_found']:>3}/{row['trials_reached']:<2} "
              f"{_fmt(row['abs_error_after_x_mm']):>22} {_fmt(row['abs_error_after_y_mm']):>22} "
              f"{_fmt(row['abs_error_after_theta_deg']):>22} "
              f"{_fmt(row['planning_time_s'], 3):>22}")
    for trial in summary["trial_results"]:
        if not trial["completed"]:
            print(f"trial {trial['trial']}: {trial['stopped_because']}")
    print(f"wall time {summary['wall_time_s']:.1f} s")
    for path in summary["written"]:
        print(f"wrote {path}", file=sys.stderr)
