"""``drake-slide fcmap``: the spring-sliding regrasp of Sec. 5.7.3 end to end.

Computes the FCmap (LP 5.41 at every grid point), the most robust curve xi*, the robust
three-piece path (5.42), the hand and anchor trajectories, and forward-simulates the plan
(Fig. 5.11) with the planning model and, as a model-mismatch check, with Table 5.1's
initial-guess fingers. Writes to ``--out`` (default ``out/fcmap``): ``summary.json``,
``plan.npz`` and the figures ``fcmap.png`` (Fig. 5.10), ``snapshots.png`` (Fig. 5.11),
``trajectories.png`` (Fig. 5.12-like), as one output set (``drake_slide.app.outputs``:
``--out`` checked before any work, a staging folder swapped in at the end, so a failed
run never leaves an earlier run's ``plan.npz`` beside its summary).

A goal outside the feasible region is refused before planning: the map and its figure
are still written, the summary says ``goal_feasible: false`` and the exit code is 1.
"""

import sys
import time
from pathlib import Path

import numpy as np

from drake_slide.app.outputs import OutputSet, to_json
from drake_slide.app.progress import Progress
from drake_slide.params import SpringGraspParams, dump_params, load_params


def add_arguments(parser) -> None:
    parser.add_argument("--out", default="out/fcmap", metavar="DIR",
                        help="output folder (default: out/fcmap)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument("--config", metavar="FILE",
                        help="YAML file of SpringRegraspConfig fields (metres, seconds)")
    parser.add_argument("--config-text", metavar="YAML",
                        help="YAML text overriding SpringRegraspConfig fields, e.g. "
                             "'goal: [0.06, 0.04]' (metres)")
    parser.add_argument("--grid-size", type=int, metavar="N",
                        help="FCmap grid points per axis (default 100)")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")


def _load_config(args):
    from planning.spring.fcmap import SpringRegraspConfig

    if args.config and args.config_text:
        raise ValueError("give at most one of --config and --config-text")
    if args.config:
        config = load_params(SpringRegraspConfig, filename=args.config)
    elif args.config_text:
        config = load_params(SpringRegraspConfig, data=args.config_text)
    else:
        config = SpringRegraspConfig()
    if args.grid_size is not None:
        config.grid_size = int(args.grid_size)
        config.validate()
    return config


def _write_npz(path: Path, **arrays) -> None:
    with open(path, "wb") as stream:
        np.savez(stream, **arrays)


def _floats(values) -> list:
    return [float(v) for v in np.ravel(values)]


def run(args) -> int:
    started = time.perf_counter()
    config = _load_config(args)
    with OutputSet(args.out, command="fcmap") as out:  # checked before any work
        code, summary = _run(args, config, out, started)
    _report(args, summary, out.target)
    return code


def _run(args, config, out: OutputSet, started: float) -> tuple[int, dict]:
    from drake_slide.app.figures import spring as figs
    from planning.spring.fcmap import compute_fcmap, grasp_feasibility, most_robust_curve
    from planning.spring.regrasp import plan_spring_regrasp, simulate_spring_plan

    summary: dict = {"config_yaml": dump_params(config)}
    with Progress(5, "fcmap", enabled=not args.json) as bar:
        feasible_goal, goal_reason, goal_d = grasp_feasibility(config.goal, config=config)
        feasible_start, start_reason, start_d = grasp_feasibility(config.start, config=config)
        fcmap = compute_fcmap(config)
        bar.update(1, "map")
        summary.update({
            "goal_feasible": bool(feasible_goal), "goal_reason": goal_reason,
            "goal_distance": goal_d, "start_feasible": bool(feasible_start),
            "start_reason": start_reason, "start_distance": start_d,
            "feasible_fraction": fcmap.feasible_fraction, "grid_size": int(fcmap.grid.size),
            "fcmap_time_s": fcmap.total_time, "fcmap_lp_time_s": fcmap.lp_time,
            "lp_solves": fcmap.lp_solves, "lp_solver": fcmap.solver,
        })
        if not (feasible_goal and feasible_start):
            summary["planned"] = False
            if not args.no_figures:
                figs.save_figure(figs.fcmap_figure(fcmap, start=config.start, goal=config.goal),
                                 out.path("fcmap.png"))
            out.write_json("summary.json", summary)
            return 1, summary
        curve = most_robust_curve(config, fcmap)
        bar.update(1, "xi*")
        plan = plan_spring_regrasp(config, fcmap=fcmap, curve=curve)
        bar.update(1, "path")
        summary.update({
            "planned": bool(plan.success), "plan_reason": plan.reason,
            "xi_star_fit_error_m": curve.fit_error, "xi_star_time_s": curve.solve_time,
            "path_solver": plan.solver, "path_solver_status": plan.solver_status,
            "path_solve_time_s": plan.solve_time,
        })
        if not plan.success:
            out.write_json("summary.json", summary)
            return 1, summary
        sim = simulate_spring_plan(plan)
        mismatch = simulate_spring_plan(plan, fingers=SpringGraspParams.initial_guess())
        bar.update(1, "simulation")
        peak = plan.peak_speeds
        summary.update({
            "s_prime_m": _floats(plan.s_prime), "g_prime_m": _floats(plan.g_prime),
            "piece_times_s": _floats(plan.piece_times),
            "arc_length_on_xi_star_m": plan.arc_length,
            "peak_sliding_speed_m_per_s": float(np.max(peak)),
            "peak_sliding_speeds_m_per_s": _floats(peak),
            "min_planned_distance": plan.min_path_distance,
            "travel_distances_m": _floats(sim.travel_distances),
            "simulated_final_heights_m": _floats(sim.final_heights),
            "simulated_final_errors_m": _floats(sim.final_position_errors),
            "simulated_final_relative_errors": _floats(
                sim.final_position_errors / sim.travel_distances),
            "simulated_max_tracking_error_m": _floats(sim.max_tracking_error),
            "force_balance_ok": sim.force_balance_ok,
            "min_force_balance_distance": sim.min_distance,
            "min_normal_force_N": sim.min_normal_force,
            "max_cone_residual_while_sliding": sim.max_cone_residual,
            "slide_onset_s": _floats(sim.slide_onset),
            "simulation_time_s": sim.wall_time,
            "mismatch_fingers": "Table 5.1 initial guess",
            "mismatch_final_errors_m": _floats(mismatch.final_position_errors),
            "mismatch_final_relative_errors": _floats(
                mismatch.final_position_errors / mismatch.travel_distances),
            "mismatch_force_balance_ok": mismatch.force_balance_ok,
        })
        _write_npz(
            out.path("plan.npz"), t=plan.times, hand=plan.hand_positions,
            hand_dot=plan.hand_velocities,
            anchors=plan.hand_positions[:, None, :] + np.stack(config.fingers.rest_points),
            planned_heights=plan.planned_heights, simulated_heights=sim.contacts.heights[0],
            phase_times=plan.phase_times, piece_times=plan.piece_times,
            config_yaml=np.array(dump_params(config)),
        )
        if not args.no_figures:
            figs.save_figure(figs.fcmap_figure(fcmap, curve=curve, plan=plan,
                                               start=config.start, goal=config.goal),
                             out.path("fcmap.png"))
            figs.save_figure(figs.snapshot_figure(plan, sim), out.path("snapshots.png"))
            figs.save_figure(figs.trajectory_figure(plan, sim), out.path("trajectories.png"))
        bar.update(1, "figures")
    summary["wall_time_s"] = time.perf_counter() - started
    out.write_json("summary.json", summary)
    return 0, summary


def _report(args, summary: dict, out: Path) -> None:
    if args.json:
        printable = {k: v for k, v in summary.items() if k != "config_yaml"}
        print(to_json(printable))
        return
    print(f"goal feasible: {summary['goal_feasible']} ({summary['goal_reason']}); "
          f"start feasible: {summary['start_feasible']}")
    print(f"FCmap {summary['grid_size']}x{summary['grid_size']}: "
          f"{100 * summary['feasible_fraction']:.1f}% feasible, "
          f"{summary['fcmap_time_s']:.3f} s ({summary['lp_solves']} LPs, {summary['lp_solver']})")
    if summary.get("planned"):
        print(f"path: arc length on xi* {1e3 * summary['arc_length_on_xi_star_m']:.1f} mm, "
              f"peak sliding speed {1e3 * summary['peak_sliding_speed_m_per_s']:.1f} mm/s, "
              f"pieces {np.round(summary['piece_times_s'], 2)} s")
        errors = 1e3 * np.array(summary["simulated_final_errors_m"])
        travel = 1e3 * np.array(summary["travel_distances_m"])
        mism = 1e3 * np.array(summary["mismatch_final_errors_m"])
        print(f"simulated final errors {np.array2string(errors, precision=3)} mm of travel "
              f"{np.round(travel, 1)} mm; "
              f"force balance along the way: {summary['force_balance_ok']} "
              f"(min d = {summary['min_force_balance_distance']:.4f})")
        print(f"with Table 5.1's initial-guess fingers: final errors {np.round(mism, 2)} mm")
    print(f"wrote {out}/", file=sys.stderr)
