"""``drake-slide sweep``: Monte-Carlo robustness maps of the station regrasp.

``--fields`` (YAML text or a .yaml file) names scenario fields and their values, e.g.
``'{contact.friction: [0.13, 0.15, 0.17, 0.19, 0.21]}'``; every combination is a cell
(or, with ``--samples K``, K cells drawn with ``--sample-seed``: a field
``{low: a, high: b}`` uniform, a list a choice). Each cell runs ``--n`` seeded trials,
each a full ``--iterations`` regrasp on its own station (:mod:`hardware_sim.pinch.sweep`),
on ``--engine local`` (process pool of ``--workers``) or ``--engine dask`` (the cluster
at ``--scheduler``, or an embedded LocalCluster of ``--workers``). Bad fields and values
are refused before any trial starts. Writes to ``--out``:

* ``results.csv`` (and ``results.parquet`` with pyarrow): one row per trial -- inputs,
  per-iteration true errors, success, planning and simulation times; each row is
  appended as its trial finishes, so an interrupted sweep run again on the same folder
  runs only the trials not yet in the table;
* ``summary.json``: the sweep, the engine, per-cell success rates and error statistics;
* ``sweep_cells.png`` (error bars for one field, heat maps for two) and
  ``sweep_iterations.png`` (error per iteration, cf. Fig. 4.17).

Exit code 0 when every trial's task ran (a regrasp that fails is a result), 1 when a
task failed twice, 2 for bad input, 130 when interrupted (Ctrl-C: the table, summary and
figures are written from the trials finished so far).
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

from drake_slide.app.progress import Progress
from drake_slide.atomic import atomic_path
from hardware_sim.common.engine import ENGINES
from hardware_sim.pinch.scenario import scenario_names

__all__ = ["add_arguments", "add_engine_arguments", "engine_from_args", "run"]


def add_engine_arguments(parser) -> None:
    """``--engine``, ``--workers``, ``--scheduler`` (shared by trials and sweep)."""
    parser.add_argument("--engine", choices=ENGINES, default="local",
                        help="where the trials run: 'local' process pool (default) or "
                             "'dask' (--scheduler, or an embedded LocalCluster)")
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                        help="worker processes of the local pool or the embedded Dask "
                             "LocalCluster, each with its own station (default min(2, "
                             "CPUs); local 1 runs in this process)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="address of a running Dask scheduler, e.g. tcp://host:8786 "
                             "(with --engine dask; see the README's multi-machine recipe)")


def engine_from_args(args, *, tasks: int):
    from hardware_sim.common.engine import Engine

    if args.workers < 1:
        raise ValueError(f"--workers = {args.workers} breaks '>= 1'")
    if args.scheduler is not None and args.engine != "dask":
        raise ValueError(f"--scheduler = {args.scheduler!r} needs --engine dask")
    workers = max(1, min(args.workers, tasks))
    engine = Engine(args.engine, workers=workers, scheduler=args.scheduler)
    engine.validate()
    return engine


def add_arguments(parser) -> None:
    parser.add_argument("--fields", default="{}", metavar="YAML",
                        help="swept fields: YAML mapping (or a .yaml file) of dotted "
                             "scenario fields to value lists, e.g. '{contact.friction: "
                             "[0.13, 0.17, 0.21]}'; also trial.grasp_position_spread [m] "
                             "and trial.grasp_angle_spread_deg [deg] (start perturbation)")
    parser.add_argument("--samples", type=int, default=None, metavar="K",
                        help="draw K random cells instead of the grid (a field {low: a, "
                             "high: b} is uniform, a list a choice)")
    parser.add_argument("--sample-seed", type=int, default=0,
                        help="seed of the random cells (default 0)")
    parser.add_argument("--n", type=int, default=10, help="trials per cell (default 10)")
    parser.add_argument("--iterations", type=int, default=3,
                        help="plan-and-execute iterations per trial (default 3)")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the trials' starts and station draws, the same in "
                             "every cell (default 0)")
    parser.add_argument("--scenario", default="Default", metavar="NAME",
                        help=f"base scenario (default Default; one of "
                             f"{', '.join(scenario_names())})")
    parser.add_argument("--scenario-text", default="{}", metavar="YAML",
                        help="YAML overriding base scenario fields")
    parser.add_argument("--loop", default="open", choices=("open", "estimate", "feedback",
                                                            "both"),
                        help="loop mode of every trial (default open; see drake-slide "
                             "regrasp --help)")
    add_engine_arguments(parser)
    parser.add_argument("--out", default="out/sweep", metavar="DIR",
                        help="output folder; a sweep run again on it resumes (default "
                             "out/sweep)")
    parser.add_argument("--json", action="store_true",
                        help="print summary.json on stdout instead of the table")


def build_sweep(args):
    from hardware_sim.pinch.sweep import Sweep, grid_cells, parse_fields, random_cells

    for name in ("n", "iterations"):
        if getattr(args, name) < 1:
            raise ValueError(f"--{name} = {getattr(args, name)} breaks '>= 1'")
    if args.seed < 0:
        raise ValueError(f"--seed = {args.seed} breaks '>= 0'")
    fields = parse_fields(args.fields)
    if args.samples is not None:
        if args.samples < 1:
            raise ValueError(f"--samples = {args.samples} breaks '>= 1'")
        cells = random_cells(fields, samples=args.samples, seed=args.sample_seed)
    else:
        cells = grid_cells(fields)
    sweep = Sweep(n=args.n, iterations=args.iterations, seed=args.seed,
                  scenario_name=args.scenario, scenario_text=args.scenario_text,
                  cells=cells, loop=args.loop)
    sweep.validate()
    return sweep, fields


def format_table(summary: dict) -> str:
    fields = summary["fields"]
    width = max([12, *(len(f) for f in fields)])
    head = " ".join(f"{f:>{width}}" for f in fields)
    lines = [f"{head} {'trials':>6} {'success':>8} {'final |xy| mm mean+-std':>24} "
             f"{'final |th| deg mean+-std':>25}"]

    def cell(s):
        return "-" if s is None else f"{s['mean']:.2f} +- {s['std']:.2f}"

    for c in summary["cells"]:
        values = " ".join(f"{c['fields'][f]!s:>{width}}" for f in fields)
        rate = "-" if c["success_rate"] is None else f"{c['success']}/{c['trials']}"
        lines.append(f"{values} {c['trials']:>6} {rate:>8} "
                     f"{cell(c['final_position_error_mm']):>24} "
                     f"{cell(c['final_abs_angle_error_deg']):>25}")
    lines.append(f"success: {summary['criterion']}")
    if "all_trials_succeed_at" in summary:
        lines.append(f"every trial succeeded at {fields[0]} = "
                     f"{summary['all_trials_succeed_at']}")
    return "\n".join(lines)


def run(args) -> int:
    from drake_slide.app.figures.sweep import (
        cells_figure,
        iteration_errors_figure,
        save_figure,
    )
    from hardware_sim.pinch.sweep import (
        append_rows,
        read_table,
        run_sweep,
        sweep_summary,
        table_columns,
        trial_row,
        write_table,
    )

    sweep, fields = build_sweep(args)
    planned = sweep.planned()
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    table = out_dir / "results.csv"
    columns = table_columns(sweep.fields, sweep.iterations)
    old = read_table(table)
    planned_ids = {task.key for _, _, task in planned}
    done = {r["task_id"] for r in old if r.get("task_id") in planned_ids
            and not r.get("crashed")}
    todo = len(planned) - len(done)
    engine = engine_from_args(args, tasks=max(todo, 1))
    print(f"drake-slide sweep: {len(sweep.cells)} cell(s) x {sweep.n} trial(s); "
          f"{len(done)} already in {table}, running {todo} on {engine.describe()}",
          file=sys.stderr)
    start = time.perf_counter()
    failed = 0
    with Progress(max(todo, 1), "sweep") as bar:
        def progress(count, total, planned_trial, trial):
            nonlocal failed
            append_rows(table, [trial_row(planned_trial, trial)], columns)
            failed += bool(trial.get("crashed"))
            final = trial.get("final_error_true_mm_mm_deg")
            c = planned_trial[0]
            note = f"cell {c} trial {trial['trial']}: " + (
                f"[{final[0]:+.1f}, {final[1]:+.1f}, {final[2]:+.1f}]" if final else "failed")
            bar.update(1, note)

        def report(message):
            sys.stderr.write("\n" + message + "\n")

        interrupted = False
        try:
            if todo:
                run_sweep(sweep, engine=engine, done=done, progress=progress,
                          report=report)
        except KeyboardInterrupt:
            interrupted = True
    wall = time.perf_counter() - start
    # The whole table, one row per task id (a rerun of a crashed task replaces it).
    rows_by_id = {}
    for row in read_table(table):
        rows_by_id[row.get("task_id")] = row
    rows = list(rows_by_id.values())
    order = {task.key: i for i, (_, _, task) in enumerate(planned)}
    rows.sort(key=lambda r: (order.get(r.get("task_id"), len(order)), str(r.get("task_id"))))
    all_columns = columns + [c for r in rows for c in r if c not in columns]
    all_columns = list(dict.fromkeys(all_columns))
    written = write_table(table, rows, all_columns)
    stats = sweep_summary(sweep, rows)
    save_figure(cells_figure(stats, grid=args.samples is None), out_dir / "sweep_cells.png")
    save_figure(iteration_errors_figure(stats), out_dir / "sweep_iterations.png")
    files = [p.name for p in written] + ["summary.json", "sweep_cells.png",
                                         "sweep_iterations.png"]
    summary = {
        "job": "sweep",
        "fields": fields, "samples": args.samples, "sample_seed": args.sample_seed,
        "n": sweep.n, "iterations": sweep.iterations, "seed": sweep.seed,
        "loop": sweep.loop,
        "scenario": {"name": sweep.scenario_name, "text": sweep.scenario_text},
        "engine": {"kind": engine.kind, "workers": engine.workers,
                   "scheduler": engine.scheduler, "description": engine.describe()},
        "trials_run_now": todo, "trials_resumed": len(done), "wall_time_s": wall,
        "interrupted": interrupted,
        "statistics": stats,
        "files": files,
    }
    text = json.dumps(summary, indent=2)
    with atomic_path(out_dir / "summary.json") as tmp:
        tmp.write_text(text + "\n", encoding="utf-8")
    if interrupted:
        print(f"drake-slide sweep: interrupted; {stats['trials']} of "
              f"{stats['trials_planned']} trial(s) are in {table} (summary and figures "
              "written from them): run the same command again to resume", file=sys.stderr)
        return 130
    if args.json:
        print(text)
    else:
        print(format_table(stats))
        print(f"{todo} trial(s) run in {wall:.1f} s wall on {engine.describe()} "
              f"({len(done)} resumed); wrote {', '.join(files)} to {out_dir}")
    if failed:
        print(f"drake-slide sweep: {failed} trial task(s) failed twice (see results.csv "
              "'failure'; they run again when the sweep is resumed)", file=sys.stderr)
        return 1
    return 0
