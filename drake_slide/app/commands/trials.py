"""``drake-slide trials``: seeded three-iteration regrasp trials on the station (Sec. 4.7.3).

Runs ``--n`` trials (:mod:`hardware_sim.pinch.trials`: the thesis start perturbed by +-3 mm,
+-3 deg, each on its own station in a worker process), shows a progress bar (stderr),
prints per-iteration error and planning-time statistics and writes to ``--out``:
``summary.json`` (every trial and the distributions), ``fig4_17_errors.png`` (box plots
of the error to the goal per axis, at the start and after each iteration) and
``fig4_18_planning_time.png`` (planning time per iteration). Files are written
atomically. The same ``--seed`` gives the same errors whatever ``--workers`` is.
Exit code 0 when every trial completed, 1 otherwise, 2 for bad input.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

from drake_slide.app.progress import Progress
from drake_slide.atomic import atomic_path
from hardware_sim.pinch.scenario import scenario_names

__all__ = ["add_arguments", "run"]


def add_arguments(parser) -> None:
    parser.add_argument("--n", type=int, default=10, help="number of trials (default 10)")
    parser.add_argument("--iterations", type=int, default=3,
                        help="plan-and-execute iterations per trial (default 3)")
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                        help="worker processes, each with its own station (default "
                             "min(2, CPUs); 1 runs in this process)")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the initial placements and the stations' random draws "
                             "(default 0)")
    parser.add_argument("--scenario", default="Default", metavar="NAME",
                        help=f"named scenario (default Default; one of "
                             f"{', '.join(scenario_names())})")
    parser.add_argument("--scenario-text", default="{}", metavar="YAML",
                        help="YAML overriding scenario fields (initial.grasp is set per trial)")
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
    from drake_slide.app.figures.regrasp import (
        planning_time_figure,
        save_figure,
        trial_errors_figure,
    )
    from hardware_sim.pinch.trials import (
        error_array,
        planning_time_array,
        run_trials,
        trials_summary,
    )

    for name in ("n", "iterations", "workers"):
        if getattr(args, name) < 1:
            raise ValueError(f"--{name} = {getattr(args, name)} breaks '>= 1'")
    if args.seed < 0:
        raise ValueError(f"--seed = {args.seed} breaks '>= 0'")
    workers = min(args.workers, args.n)
    start = time.perf_counter()
    with Progress(args.n, "trials") as bar:
        def progress(done, total, trial):
            final = trial.get("final_error_true_mm_mm_deg")
            note = (f"trial {trial['trial']}: " + (
                f"[{final[0]:+.1f}, {final[1]:+.1f}, {final[2]:+.1f}]" if final else "failed"))
            bar.update(1, note)

        trials = run_trials(args.n, iterations=args.iterations, workers=workers,
                            seed=args.seed, scenario_name=args.scenario,
                            scenario_text=args.scenario_text, progress=progress,
                            loop=args.loop)
    wall = time.perf_counter() - start
    stats = trials_summary(trials, iterations=args.iterations)
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    errors = error_array(trials, args.iterations)
    times = planning_time_array(trials, args.iterations)
    save_figure(trial_errors_figure(errors), out_dir / "fig4_17_errors.png")
    save_figure(planning_time_figure(times), out_dir / "fig4_18_planning_time.png")
    summary = {
        "job": "trials",
        "n": args.n, "iterations": args.iterations, "workers": workers, "seed": args.seed,
        "scenario": {"name": args.scenario, "text": args.scenario_text},
        **({"loop": args.loop} if args.loop != "open" else {}),
        "wall_time_s": wall,
        "statistics": stats,
        "trials": trials,
        "files": ["summary.json", "fig4_17_errors.png", "fig4_18_planning_time.png"],
    }
    text = json.dumps(summary, indent=2)
    with atomic_path(out_dir / "summary.json") as tmp:
        tmp.write_text(text + "\n", encoding="utf-8")
    if args.json:
        print(text)
    else:
        print(format_table(stats))
        print(f"{args.n} trials x {args.iterations} iterations with {workers} worker(s): "
              f"{wall:.1f} s wall; wrote {', '.join(summary['files'])} to {out_dir}")
    if stats["completed"] < stats["trials"]:
        print(f"drake-slide trials: {stats['trials'] - stats['completed']} trial(s) failed",
              file=sys.stderr)
        return 1
    return 0
