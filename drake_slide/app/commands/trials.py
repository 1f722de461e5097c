"""``drake-slide trials``: seeded three-iteration regrasp trials on the station (Sec. 4.7.3).

Runs ``--n`` trials (:mod:`hardware_sim.pinch.trials`: the thesis start perturbed by +-3 mm,
+-3 deg, each on its own station in a worker process) as a one-cell sweep (the tasks,
engines -- ``--engine local|dask``, ``--scheduler`` -- and results table of
``drake-slide sweep``), shows a progress bar (stderr),
prints per-iteration error and planning-time statistics and writes to ``--out``:
``summary.json`` (every trial and the distributions), ``fig4_17_errors.png`` (box plots
of the error to the goal per axis, at the start and after each iteration),
``fig4_18_planning_time.png`` (planning time per iteration) and ``results.csv`` (one row
per trial; ``results.parquet`` too with pyarrow), as one output set
(``drake_slide.app.outputs``: ``--out`` and the scenario checked before any work).
The same ``--seed`` gives the same errors whatever ``--workers`` is.
Exit code 0 when every trial completed, 1 otherwise, 2 for bad input.
"""

from __future__ import annotations

import sys
import time

from drake_slide.app.commands.sweep import add_engine_arguments, engine_from_args
from drake_slide.app.outputs import OutputSet, to_json
from drake_slide.app.progress import Progress
from hardware_sim.pinch.scenario import load_scenario, scenario_names

# Upper bounds of the counts (a trial is ~30-60 s of CPU per iteration).
MAX_TRIALS = 1000
MAX_ITERATIONS = 20
MAX_WORKERS = 64

__all__ = ["add_arguments", "run"]


def add_arguments(parser) -> None:
    parser.add_argument("--n", type=int, default=10, help="number of trials (default 10)")
    parser.add_argument("--iterations", type=int, default=3,
                        help="plan-and-execute iterations per trial (default 3)")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the initial placements and the stations' random draws "
                             "(default 0)")
    parser.add_argument("--scenario", default="Default", metavar="NAME",
                        help=f"named scenario (default Default; one of "
                             f"{', '.join(scenario_names())})")
    parser.add_argument("--scenario-text", default="{}", metavar="YAML",
                        help="YAML overriding scenario fields (initial.grasp is set per trial)")
    add_engine_arguments(parser)
    parser.add_argument("--out", default="out/trials", metavar="DIR",
                        help="output folder (default out/trials)")
    parser.add_argument("--json", action="store_true",
                        help="print summary.json on stdout instead of the table")
    parser.add_argument("--loop", default="open", choices=("open", "estimate", "feedback",
                                                            "both"),
                        help="loop mode of every trial (default open; see drake-slide "
                             "regrasp --help)")


def format_table(stats: dict) -> str:
    lines = [f"{stats['completed']}/{stats['trials']} trials completed; "
             f"{stats['within_few_mm_few_deg']} within 'few mm, few deg' (5 mm, 5 deg)",
             f"{'':<8} {'error x mm':>26} {'error y mm':>26} {'error th deg':>26} "
             f"{'planning s':>26}",
             f"{'':<8} " + " ".join([f"{'mean +- std [min, max]':>26}"] * 4)]

    def cell(s, digits=2):
        if s is None:
            return f"{'-':>26}"
        text = (f"{s['mean']:+.{digits}f} +- {s['std']:.{digits}f} "
                f"[{s['min']:+.1f}, {s['max']:+.1f}]")
        return text.rjust(26)

    start = stats["start_error"]
    lines.append(f"{'start':<8} {cell(start['x_mm'])} {cell(start['y_mm'])} "
                 f"{cell(start['theta_deg'])}")
    for row in stats["per_iteration"]:
        e = row["error_after"]
        lines.append(f"{'after ' + str(row['iteration']):<8} {cell(e['x_mm'])} "
                     f"{cell(e['y_mm'])} {cell(e['theta_deg'])} "
                     f"{cell(row['planning_time_s'])}")
    for failure in stats["failures"]:
        lines.append(f"trial {failure['trial']} failed: {failure['failure']}")
    return "\n".join(lines)


def run(args) -> int:
    for name, high in (("n", MAX_TRIALS), ("iterations", MAX_ITERATIONS),
                       ("workers", MAX_WORKERS)):
        value = getattr(args, name, None)
        if value is not None and not 1 <= value <= high:
            raise ValueError(f"--{name} = {value} breaks '1 <= {name} <= {high}'")
    if args.seed < 0:
        raise ValueError(f"--seed = {args.seed} breaks '>= 0'")
    # The workers load the scenario themselves; check it (and --out) here, before any work.
    load_scenario(scenario_name=args.scenario, scenario_text=args.scenario_text)
    with OutputSet(args.out, command="trials") as out:
        code = _run(args, out)
    return code


def _run(args, out: OutputSet) -> int:
    from drake_slide.app.figures.regrasp import (
        planning_time_figure,
        save_figure,
        trial_errors_figure,
    )
    from hardware_sim.pinch.sweep import Sweep, run_sweep, table_columns, trial_row, write_table
    from hardware_sim.pinch.trials import error_array, planning_time_array, trials_summary

    # A one-cell sweep: the same tasks, engines and results table as drake-slide sweep.
    sweep = Sweep(n=args.n, iterations=args.iterations, seed=args.seed,
                  scenario_name=args.scenario, scenario_text=args.scenario_text,
                  loop=args.loop)
    sweep.validate()
    engine = engine_from_args(args, tasks=args.n)
    workers = engine.workers
    start = time.perf_counter()
    with Progress(args.n, "trials") as bar:
        def progress(done, total, planned, trial):
            final = trial.get("final_error_true_mm_mm_deg")
            note = (f"trial {trial['trial']}: " + (
                f"[{final[0]:+.1f}, {final[1]:+.1f}, {final[2]:+.1f}]" if final else "failed"))
            bar.update(1, note)

        def report(message):
            sys.stderr.write("\n" + message + "\n")

        pairs = run_sweep(sweep, engine=engine, progress=progress, report=report)
    trials = [trial for _, trial in pairs]
    wall = time.perf_counter() - start
    stats = trials_summary(trials, iterations=args.iterations)
    out_dir = out.target
    errors = error_array(trials, args.iterations)
    times = planning_time_array(trials, args.iterations)
    save_figure(trial_errors_figure(errors), out.path("fig4_17_errors.png"))
    save_figure(planning_time_figure(times), out.path("fig4_18_planning_time.png"))
    table = write_table(out.path("results.csv"), [trial_row(p, t) for p, t in pairs],
                        table_columns([], args.iterations))
    summary = {
        "job": "trials",
        "n": args.n, "iterations": args.iterations, "workers": workers, "seed": args.seed,
        "engine": {"kind": engine.kind, "workers": engine.workers,
                   "scheduler": engine.scheduler, "description": engine.describe()},
        "scenario": {"name": args.scenario, "text": args.scenario_text},
        **({"loop": args.loop} if args.loop != "open" else {}),
        "wall_time_s": wall,
        "statistics": stats,
        "trials": trials,
        "files": ["summary.json", "fig4_17_errors.png", "fig4_18_planning_time.png",
                  *(p.name for p in table)],
    }
    text = to_json(summary)
    out.write_json("summary.json", summary)
    if args.json:
        print(text)
    else:
        print(format_table(stats))
        print(f"{args.n} trials x {args.iterations} iterations on {engine.describe()}: "
              f"{wall:.1f} s wall; wrote {', '.join(summary['files'])} to {out_dir}")
    if stats["completed"] < stats["trials"]:
        print(f"drake-slide trials: {stats['trials'] - stats['completed']} trial(s) failed",
              file=sys.stderr)
        return 1
    return 0
