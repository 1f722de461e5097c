"""``drake-slide loop-compare``: the loop modes over true frictions on the station (issue 14).

For each true friction of ``--frictions`` (the planner's prior stays 0.16) and each of
``--starts`` seeded starts (start 0 is the thesis start, the others the trials'
+-3 mm, +-3 deg perturbations), runs ``--iterations`` regrasps in each loop mode of
``--loops`` (:mod:`hardware_sim.pinch.loop_comparison`; one station per case, in
``--workers`` processes). Prints one line per case and writes to ``--out``:
``summary.json`` (every case), ``cases/`` (each case's JSON and its first execution's
observation ``.npz``, written as it finishes), ``fig_first_regrasp_feedback.png`` (the
first regrasp's
r_f^B(t) open loop vs with feedback at ``--figure-friction``, cf. thesis Fig. 4.13).

The full grid (5 frictions x 10 starts x 4 modes) is ~200 station runs; the defaults
are a reduced grid. Iteration 0 of "estimate" equals "open" and of "both" equals
"feedback" (same plan, same seeds), so ``--loops estimate,both`` gives all four first
regrasps. ``--feedback-law tvlqr`` runs the feedback loops with the time-varying LQR
(:mod:`hardware_sim.pinch.slide_lqr`) instead of the PD; ``--saturation task`` keeps a
correction within the rate limits by the joints' nearest hand acceleration instead of
one common scale (``feedback.saturation``); ``--plan-limit-scale`` plans with a smaller
share of the rate limits (``planning.limit_scale``), leaving the feedback headroom;
``--plan-friction`` and ``--stick-margin`` plan with another friction prior and sticking
margin (``planning.mu``, ``planning.stick_margin``: which true frictions one plan
covers); ``--measure-window`` averages the raw motion-capture frames of that many seconds
at rest for every measurement between regrasps (``executor.measure_window``);
``--approach station`` moves to each plan's start at the executor's own speed instead of
the grid's faster one; ``--replan-after-approach`` measures again after that move and
plans from there when the grasp moved (``executor.replan_after_approach``);
``--hold-in-sticking`` lets the feedback's PD hold r_f^B in the sticking phases too
(``feedback.hold_in_sticking``) and ``--stop-time`` sets how long past the slide the
feedback acts (``feedback.stop_time``), ``--stop-profile ramp`` brakes the correction after
the feedback's window at a constant deceleration instead of exponentially
(``feedback.stop_profile``; ``--stop-ramp-time S`` its length, ``feedback.stop_ramp_time``);
``--plan-position-margin`` keeps the plans that far from the
joints' stops (``planning.position_margin``; the feedback loops' default 0.25 rad) and
``--no-joint-stop-guard`` lets the correction run into them (``feedback.joint_stop_guard``;
both with ``--plan-position-margin 0.05`` reproduce the grids before 25 Dec evening);
``--plan-torsion-scale`` scales the planner's
maximum frictional moment (``planning.torsion_scale``). Exit
code 0 when every case completed, 1 otherwise, 2 for bad input.
"""

from __future__ import annotations

import math
import os
import sys
import time

from drake_slide.app.outputs import OutputSet

# Upper bounds of the grid (each case is one station run, ~30-60 s of CPU per iteration).
MAX_CASES = 1000
MAX_ITERATIONS = 20
MAX_WORKERS = 64
# Longest measurement hold (each simulated second costs about a second of CPU or more).
MAX_WINDOW = 2.0

__all__ = ["add_arguments", "run"]


def add_arguments(parser) -> None:
    parser.add_argument("--frictions", default="0.13,0.15,0.17,0.19,0.21", metavar="LIST",
                        help="true frictions of the physics, comma separated (default "
                             "0.13,0.15,0.17,0.19,0.21)")
    parser.add_argument("--loops", default="estimate,both", metavar="LIST",
                        help="loop modes, comma separated, of open, estimate, feedback, both "
                             "(default estimate,both)")
    parser.add_argument("--starts", type=int, default=1,
                        help="seeded starts per friction (default 1: the thesis start)")
    parser.add_argument("--iterations", type=int, default=2,
                        help="regrasps per case (default 2)")
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                        help="worker processes (default min(2, CPUs))")
    parser.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    parser.add_argument("--figure-friction", type=float, default=0.17,
                        help="friction of the figure's runs (default 0.17)")
    parser.add_argument("--feedback-law", default="pd", choices=("pd", "tvlqr"),
                        help="slide feedback law of the feedback loops (feedback.law; "
                             "default pd)")
    parser.add_argument("--saturation", default="scale", choices=("scale", "task"),
                        help="how the feedback's correction is kept within the rate limits "
                             "(feedback.saturation: scale = one common factor, task = the "
                             "joints' nearest hand acceleration; default scale)")
    parser.add_argument("--plan-limit-scale", type=float, default=None, metavar="S",
                        help="share of the Table 4.1 rate limits the plans may use "
                             "(planning.limit_scale, 0.1-1; default the planner's 0.9)")
    parser.add_argument("--plan-friction", type=float, default=None, metavar="MU",
                        help="the planner's friction prior (planning.mu; default 0.16)")
    parser.add_argument("--stick-margin", type=float, default=None, metavar="M",
                        help="the plans' sticking margin (planning.stick_margin, 0-0.9; "
                             "default 0.15)")
    parser.add_argument("--measure-window", type=float, default=None, metavar="S",
                        help="hold still S seconds at each measurement between regrasps and "
                             "average the raw motion-capture frames (executor.measure_window;"
                             " default 0: the CAF's estimate at that instant)")
    parser.add_argument("--approach", default="fast", choices=("fast", "station"),
                        help="the move to each plan's start: fast (peak 1 rad/s, 3 rad/s^2; "
                             "default) or station (the executor's own 0.3 rad/s, 1 rad/s^2, "
                             "~3x the simulated time; the object creeps less in the grasp)")
    parser.add_argument("--replan-after-approach", action="store_true",
                        help="measure again after each move to a plan's start and replan "
                             "from there when the grasp moved (executor.replan_after_approach;"
                             " with --measure-window)")
    parser.add_argument("--hold-in-sticking", action="store_true",
                        help="the feedback's PD also holds r_f^B in the sticking phases "
                             "before and after the slide (feedback.hold_in_sticking)")
    parser.add_argument("--stop-time", type=float, default=None, metavar="S",
                        help="how long past the planned slide the feedback acts "
                             "(feedback.stop_time; default 0.05 s)")
    parser.add_argument("--stop-profile", default="exponential", choices=("exponential", "ramp"),
                        help="how the correction is braked after the feedback's window "
                             "(feedback.stop_profile; default exponential)")
    parser.add_argument("--stop-ramp-time", type=float, default=None, metavar="S",
                        help="with --stop-profile ramp, how long the brake lasts "
                             "(feedback.stop_ramp_time; default 1 / decay_frequency; it "
                             "always ends by 0.08 s past the plan's end)")
    parser.add_argument("--plan-position-margin", type=float, default=None, metavar="RAD",
                        help="the plans' margin from the joints' stops (planning."
                             "position_margin, 0-1 rad; default 0.25 in the feedback loops, "
                             "the planner's 0.05 otherwise)")
    parser.add_argument("--no-joint-stop-guard", action="store_true",
                        help="do not brake the feedback's correction short of the joints' "
                             "stops (feedback.joint_stop_guard false; with "
                             "--plan-position-margin 0.05, the grids before 25 Dec evening)")
    parser.add_argument("--plan-torsion-scale", type=float, default=None, metavar="S",
                        help="the planner's maximum frictional moment times S "
                             "(planning.torsion_scale, 0.1-10; default 1)")
    parser.add_argument("--out", default="out/loop_compare", metavar="DIR",
                        help="output folder (default out/loop_compare)")


def _starts(count: int, seed: int):
    from planning.pinch.problems import THESIS_INIT, trial_initial_grasps

    starts = [("thesis", THESIS_INIT.copy())]
    if count > 1:
        extra = trial_initial_grasps(count - 1, seed=seed + 1)
        starts += [(f"seeded{k}", r) for k, r in enumerate(extra)]
    return starts


def run(args) -> int:
    try:
        frictions = [float(v) for v in args.frictions.split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"--frictions = {args.frictions!r} breaks 'comma-separated "
                         "numbers'") from None
    bad = [mu for mu in frictions if not (math.isfinite(mu) and 0 < mu <= 5)]
    if not frictions or bad:
        raise ValueError(f"--frictions = {args.frictions!r} breaks 'one or more frictions, "
                         "each 0 < mu <= 5'")
    loops = [v.strip() for v in args.loops.split(",") if v.strip()]
    unknown = [v for v in loops if v not in ("open", "estimate", "feedback", "both")]
    if not loops or unknown:
        raise ValueError(f"--loops = {args.loops!r} breaks 'one or more of open, estimate, "
                         "feedback, both'")
    for name, high in (("starts", MAX_CASES), ("iterations", MAX_ITERATIONS),
                       ("workers", MAX_WORKERS)):
        if not 1 <= getattr(args, name) <= high:
            raise ValueError(f"--{name} = {getattr(args, name)} breaks '1 <= {name} <= {high}'")
    cases = len(frictions) * len(loops) * args.starts
    if cases > MAX_CASES:
        raise ValueError(f"--frictions x --loops x --starts = {cases} cases breaks '<= "
                         f"{MAX_CASES}'")
    if not (math.isfinite(args.figure_friction) and 0 < args.figure_friction <= 5):
        raise ValueError(f"--figure-friction = {args.figure_friction} breaks '0 < mu <= 5'")
    # Optional numbers: (flag, value, low, high, low bound open, symbol in the message).
    for flag, value, low, high, low_open, symbol in (
            ("--plan-limit-scale", args.plan_limit_scale, 0.1, 1.0, False, "S"),
            ("--plan-friction", args.plan_friction, 0.0, 5.0, True, "mu"),
            ("--stick-margin", args.stick_margin, 0.0, 0.9, False, "M"),
            ("--plan-torsion-scale", args.plan_torsion_scale, 0.1, 10.0, False, "S"),
            ("--plan-position-margin", args.plan_position_margin, 0.0, 1.0, False, "RAD"),
            ("--stop-ramp-time", args.stop_ramp_time, 0.0, MAX_WINDOW, True, "S"),
            ("--stop-time", args.stop_time, 0.0, MAX_WINDOW, False, "S"),
            ("--measure-window", args.measure_window, 0.0, MAX_WINDOW, False, "S")):
        if value is None:
            continue
        above = value > low if low_open else value >= low
        if not (math.isfinite(value) and above and value <= high):
            raise ValueError(f"{flag} = {value} breaks '{low:g} {'<' if low_open else '<='} "
                             f"{symbol} <= {high:g}'")
    with OutputSet(args.out, command="loop-compare") as out:  # checked before any work
        code, table, files, wall = _run(args, out, frictions, loops)
    print(table)
    print(f"{cases} cases in {wall:.1f} s wall; wrote {', '.join(files)} to {out.target}")
    return code


def _run(args, out: OutputSet, frictions: list, loops: list):
    from drake_slide.app.figures.regrasp import feedback_comparison_figure, save_figure
    from hardware_sim.pinch.loop_comparison import compare_loops, comparison_table

    start = time.perf_counter()

    def progress(done, total, case):
        print(f"[{time.perf_counter() - start:7.1f} s] {done}/{total}: mu {case['friction']:.2f}"
              f" {case['loop']} {case.get('start', '')}: "
              f"{'completed' if case.get('completed') else 'FAILED'}", file=sys.stderr,
              flush=True)

    results = compare_loops(frictions, loops, _starts(args.starts, args.seed), seed=args.seed,
                            iterations=args.iterations, workers=args.workers,
                            progress=progress, save_dir=str(out.path("cases")),
                            feedback_law=args.feedback_law, saturation=args.saturation,
                            plan_limit_scale=args.plan_limit_scale,
                            plan_mu=args.plan_friction, stick_margin=args.stick_margin,
                            measure_window=args.measure_window,
                            fast_approach=args.approach == "fast",
                            replan_after_approach=args.replan_after_approach,
                            hold_in_sticking=args.hold_in_sticking,
                            stop_time=args.stop_time,
                            torsion_scale=args.plan_torsion_scale,
                            stop_profile=args.stop_profile,
                            position_margin=args.plan_position_margin,
                            joint_stop_guard=not args.no_joint_stop_guard,
                            stop_ramp_time=args.stop_ramp_time)
    wall = time.perf_counter() - start
    files = ["summary.json"]
    traces = {}
    for case in results:
        if abs(case["friction"] - args.figure_friction) < 1e-9 and case.get("first_trace") \
                and case.get("start") == "thesis":
            label = "feedback" if case["loop"] in ("feedback", "both") else "open loop"
            traces.setdefault(label, case["first_trace"])
    if traces:
        fig = feedback_comparison_figure(
            dict(sorted(traces.items(), key=lambda kv: kv[0] != "open loop")),
            title=f"First regrasp r_f^B(t), true friction {args.figure_friction:g} (planner "
                  "0.16): open loop vs slide feedback")
        save_figure(fig, out.path("fig_first_regrasp_feedback.png"))
        files.append("fig_first_regrasp_feedback.png")
    table = comparison_table(results)
    summary = {"job": "loop-compare", "frictions": frictions, "loops": loops,
               "starts": args.starts, "iterations": args.iterations, "seed": args.seed,
               "feedback_law": args.feedback_law, "measure_window": args.measure_window,
               "approach": args.approach, "replan_after_approach": args.replan_after_approach,
               "hold_in_sticking": args.hold_in_sticking, "stop_time": args.stop_time,
               "plan_torsion_scale": args.plan_torsion_scale,
               "stop_profile": args.stop_profile,
               "plan_position_margin": args.plan_position_margin,
               "joint_stop_guard": not args.no_joint_stop_guard,
               "stop_ramp_time": args.stop_ramp_time,
               "wall_time_s": wall,
               "table": table.splitlines(), "cases": results, "files": files}
    out.write_json("summary.json", summary)
    return 0 if all(case.get("completed") for case in results) else 1, table, files, wall
