"""``drake-slide regrasp``: the main job, the thesis' pinch regrasp on the simulated station.

With no arguments: the one-shot regrasp of Sec. 4.7.1 (r_init = [-0.011 m, -0.022 m,
164 deg] to [0, 0, 180 deg]) followed by replanning, 3 iterations (Sec. 4.7.2), on the
``Default`` scenario (simulated friction 0.17, planner 0.16). Prints progress (stderr)
and the per-iteration table, and writes to ``--out``:

* ``summary.json``: per-iteration errors (true and measured), planning, sim and wall
  times, tracking, the final error against the thesis' "few mm, few deg";
* ``fig4_13_relative_pose.png``: reference vs actual r_f^B(t) of the first iteration,
  sliding phase shaded (Fig. 4.13);
* ``fig4_14_finger_tracking.png``: finger contact frame tracking of the first iteration,
  mean absolute error and std in the title (Fig. 4.14);
* ``fig4_15_iterations.png``: planned vs actual r_f^B per iteration (Fig. 4.15);
* ``replay.html``: the Meshcat recording, self-contained.

``--compare-model`` adds the model-vs-physics table (:mod:`hardware_sim.pinch.model_vs_physics`)
for the executed iterations and ``--compare-plans`` seeded plans. Every file is written
to a temporary name and renamed. Exit code 0 when every iteration ran (whatever the
error), 1 when planning or an experiment failed, 2 for bad input.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from drake_slide.atomic import atomic_path
from hardware_sim.pinch.scenario import load_scenario, scenario_names

__all__ = ["add_arguments", "run", "write_outputs"]


def add_arguments(parser) -> None:
    parser.add_argument("--scenario", default="Default", metavar="NAME",
                        help="named scenario of hardware_sim/scenarios/pinch_station.yaml "
                             f"(default Default; one of {', '.join(scenario_names())})")
    parser.add_argument("--scenario-text", default="{}", metavar="YAML",
                        help="YAML overriding scenario fields, e.g. "
                             "\"{contact: {friction: 0.16}}\" (SI units; *_deg in degrees)")
    parser.add_argument("--iterations", type=int, default=3, metavar="K",
                        help="plan-and-execute iterations (default 3, as in Sec. 4.7.2)")
    parser.add_argument("--out", default="out/regrasp", metavar="DIR",
                        help="output folder (default out/regrasp)")
    parser.add_argument("--meshcat", action="store_true",
                        help="serve Meshcat live (prints its URL; waits for Enter at the end "
                             "only when stdin is a terminal)")
    parser.add_argument("--json", action="store_true",
                        help="print summary.json on stdout instead of the table")
    parser.add_argument("--compare-model", action="store_true",
                        help="also compare the analytic pinch model with the physics for the "
                             "executed hand motions (model_vs_physics in summary.json)")
    parser.add_argument("--compare-plans", type=int, default=3, metavar="N",
                        help="with --compare-model: seeded plans (thesis start perturbed "
                             "+-3 mm, +-3 deg) executed on fresh stations and compared too "
                             "(default 3)")
    parser.add_argument("--loop", default="open", choices=("open", "estimate", "feedback",
                                                            "both"),
                        help="open: the thesis' loop (default); estimate: plan each regrasp "
                             "with the friction estimated from the previous ones; feedback: "
                             "correct r_f^B during each slide at 500 Hz; both")
    parser.add_argument("--quiet", action="store_true", help="no progress lines on stderr")


def _check_args(args) -> None:
    if args.iterations < 1:
        raise ValueError(f"--iterations = {args.iterations} breaks 'iterations >= 1'")
    if args.compare_plans < 0:
        raise ValueError(f"--compare-plans = {args.compare_plans} breaks '>= 0'")


def _write_json(path: Path, data: dict) -> None:
    text = json.dumps(data, indent=2, default=_json_default, allow_nan=True)
    with atomic_path(path) as tmp:
        tmp.write_text(text + "\n", encoding="utf-8")


def _json_default(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def write_outputs(out_dir: Path, run, summary: dict) -> list[str]:
    """Figures and replay of ``run`` into ``out_dir`` (atomic); returns the file names.
    summary.json is written by the caller last."""
    from drake_slide.app.figures.regrasp import (
        finger_tracking_figure,
        iterations_figure,
        relative_pose_figure,
        save_figure,
    )

    out_dir.mkdir(parents=True, exist_ok=True)
    files = []
    executed = [r for r in run.report.records if r.execution is not None and r.plan is not None
                and len(r.execution.t)]
    if executed:
        first = executed[0]
        for name, make in (
            ("fig4_13_relative_pose.png", lambda: relative_pose_figure(
                first, title=f"Relative position r_f^B(t), iteration {first.index} "
                             "(cf. thesis Fig. 4.13)")),
            ("fig4_14_finger_tracking.png", lambda: finger_tracking_figure(
                first, title=f"Finger contact frame, iteration {first.index} "
                             "(cf. thesis Fig. 4.14)")),
            ("fig4_15_iterations.png", lambda: iterations_figure(executed)),
        ):
            save_figure(make(), out_dir / name)
            files.append(name)
    run.executor.save_replay(out_dir / "replay.html")
    files.append("replay.html")
    return files


def _model_vs_physics(run, args, log) -> list[dict]:
    from hardware_sim.pinch.model_vs_physics import compare_execution, seeded_station_motions

    mu = float(run.scenario.contact.friction)
    rows = []
    for record in run.report.records:
        e = record.execution
        if e is None or not e.success:
            continue
        log(f"model vs physics: analytic replay of iteration {record.index}")
        rows.append(compare_execution(f"regrasp iteration {record.index}", e, mu=mu,
                                      plan=record.plan).to_dict())
    # Seeded starts like the trials' (+-3 mm, +-3 deg around the thesis start), seeded
    # one above the scenario's seed so they differ from `drake-slide trials --seed 0`.
    for label, plan, result, why in seeded_station_motions(
            args.compare_plans, seed=int(run.scenario.random_seed) + 1,
            scenario=run.scenario, planner=run.planner, progress=log):
        if result is None or not result.success:
            reason = why or result.reason
            log(f"model vs physics: {label} skipped ({reason})")
            rows.append({"motion": label, "skipped": reason})
            continue
        log(f"model vs physics: analytic replay of {label}")
        rows.append(compare_execution(label, result, mu=mu, plan=plan).to_dict())
    return rows


def run(args) -> int:
    from pydrake.geometry import Meshcat

    from hardware_sim.pinch.model_vs_physics import format_comparison
    from hardware_sim.pinch.regrasp import format_table, run_regrasp, summarise

    wall_start = time.perf_counter()
    _check_args(args)
    scenario = load_scenario(scenario_name=args.scenario, scenario_text=args.scenario_text)

    def log(message: str) -> None:
        if not args.quiet:
            print(f"[{time.perf_counter() - wall_start:7.1f} s] {message}", file=sys.stderr,
                  flush=True)

    meshcat = Meshcat()  # records the replay; served live only with --meshcat
    if args.meshcat:
        print(f"Meshcat: {meshcat.web_url()}", file=sys.stderr, flush=True)
    log(f"scenario {args.scenario!r}: r_init = [{scenario.initial.grasp.x:g} m, "
        f"{scenario.initial.grasp.y:g} m, {scenario.initial.grasp.theta_deg:g} deg], "
        f"simulated friction {scenario.contact.friction:g}, {args.iterations} iteration(s)")
    run_ = run_regrasp(scenario=scenario, iterations=args.iterations, meshcat=meshcat,
                       progress=log, loop=args.loop)
    summary = summarise(run_)
    summary["scenario"] = {"name": args.scenario, "text": args.scenario_text}
    out_dir = Path(args.out)
    start = time.perf_counter()
    log(f"writing figures and replay.html to {out_dir}")
    files = write_outputs(out_dir, run_, summary)
    summary["timing_s"]["outputs"] = time.perf_counter() - start
    if args.compare_model:
        start = time.perf_counter()
        summary["model_vs_physics"] = _model_vs_physics(run_, args, log)
        summary["timing_s"]["model_vs_physics"] = time.perf_counter() - start
    summary["timing_s"]["total_wall"] = time.perf_counter() - wall_start
    summary["files"] = ["summary.json", *files]
    _write_json(out_dir / "summary.json", summary)
    if args.json:
        print(json.dumps(summary, indent=2, default=_json_default))
    else:
        print(format_table(summary))
        if args.compare_model:
            rows = [r for r in summary["model_vs_physics"] if "skipped" not in r]
            print("\nModel vs physics (same executed hand motion, friction "
                  f"{scenario.contact.friction:g}; difference = analytic - physics):")
            print(format_comparison(rows))
        print(f"total {summary['timing_s']['total_wall']:.1f} s wall; wrote "
              f"{', '.join(summary['files'])} to {out_dir}")
    if args.meshcat:
        if sys.stdin.isatty():
            input("Meshcat is serving the recording; press Enter to exit. ")
        else:
            log("not waiting for Meshcat (stdin is not a terminal)")
    if not summary["completed"]:
        print(f"drake-slide regrasp: experiment failed: {summary['failure']}", file=sys.stderr)
        return 1
    final = summary["final_error_true_mm_mm_deg"]
    if final is None or not all(math.isfinite(v) for v in final):
        print("drake-slide regrasp: no final error measured", file=sys.stderr)
        return 1
    return 0
