"""``drake-slide plan``: plan one dynamic pinch regrasp (the 15-variable program, Sec. 4.5).

Solves :func:`planning.pinch.regrasp_program.plan_dynamic_regrasp` from ``--init`` to ``--goal``
(finger pose relative to the object, r_f^B = [x m, y m, theta deg]; defaults: the
thesis' one-shot example of Sec. 4.7.1), validates the plan by forward simulation at the
planning friction, and reports the phase times beside the thesis' T1/T2/T3 = 0.64 /
0.29 / 1.33 s, the solve time, the share of the Table 4.1 rate limits used and the
validated final error; on failure the residual of every named constraint.

``--out FILE`` saves the plan (``.npz``, the ``shared/DESIGN.md`` keys); ``--plot DIR``
writes ``fig4_10_motion.png``, ``fig4_11_trajectories.png`` and ``fig4_12_joints.png``.
Both locations are checked before planning; the plan file is written atomically
(temporary file + rename), the figures as one output set (``drake_slide.app.outputs``).
Exit code 0 for a valid plan, 1 when the planner found
none (the reason is printed), 2 for bad input.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np

from drake_slide.units import m_deg, mm_deg

# The thesis' one-shot example (Sec. 4.7.1) in command-line units [m, m, deg].
THESIS_INIT_M_M_DEG = (-0.011, -0.022, 164.0)
THESIS_GOAL_M_M_DEG = (0.0, 0.0, 180.0)
# Thesis Sec. 4.7.1: T1 = 0.64 s, T2 = 0.29 s, T3 = 1.33 s.
THESIS_PHASE_TIMES = (0.64, 0.29, 1.33)
SOLVER_CHOICES = ("snopt", "ipopt", "slsqp")


def add_arguments(parser) -> None:
    parser.add_argument("--init", nargs=3, type=float, default=list(THESIS_INIT_M_M_DEG),
                        metavar=("X_M", "Y_M", "THETA_DEG"),
                        help="initial finger pose relative to the object r_f^B: x [m], "
                             "y [m], theta [deg] (default: the thesis' -0.011 -0.022 164)")
    parser.add_argument("--goal", nargs=3, type=float, default=list(THESIS_GOAL_M_M_DEG),
                        metavar=("X_M", "Y_M", "THETA_DEG"),
                        help="goal finger pose relative to the object: x [m], y [m], "
                             "theta [deg] (default: the thesis' 0 0 180)")
    parser.add_argument("--mu", type=float, default=None, metavar="MU",
                        help="friction coefficient used in planning [-] (default Table "
                             "4.2's 0.16)")
    parser.add_argument("--solver", default="snopt", choices=SOLVER_CHOICES,
                        help="NLP solver: snopt (default), ipopt, or slsqp (scipy, the "
                             "fmincon-like baseline)")
    parser.add_argument("--evaluator", default="dual", choices=("dual", "jax"),
                        help="how the program's rows are evaluated: dual (numpy duals, "
                             "default) or jax (compiled; ~1.5x faster per plan after a "
                             "one-time compilation, see the README)")
    parser.add_argument("--out", metavar="FILE",
                        help="save the plan to FILE (.npz: t, q_object, q_hand, r_f_B, "
                             "joint_q, phase_times, params_yaml)")
    parser.add_argument("--plot", metavar="DIR",
                        help="write Figs. 4.10-4.12 (PNG) into DIR")
    parser.add_argument("--json", action="store_true",
                        help="print the result as JSON on stdout instead of the report")


def pose_from_cli(name: str, values) -> np.ndarray:
    """[x m, y m, theta deg] from the command line -> [x, y, theta rad]; warn on radians."""
    from planning.pinch.regrasp_program import warn_if_radians

    values = [float(v) for v in values]
    bad = [v for v in values if not math.isfinite(v)]
    if bad:
        raise ValueError(f"--{name} = {values} breaks 'finite numbers [m, m, deg]'")
    if abs(values[2]) > 360.0:
        raise ValueError(f"--{name} theta = {values[2]:g} deg breaks '-360 <= theta <= 360' "
                         "(the planner takes the goal angle nearest the start's: the "
                         "shortest rotation)")
    for axis, value in zip("xy", values[:2]):
        if abs(value) > 0.5:
            raise ValueError(f"--{name} {axis} = {value:g} m breaks '|{axis}| <= 0.5 m' (a "
                             "position on the plate, in metres)")
    warn_if_radians(f"--{name}", values[2])
    return np.array([values[0], values[1], math.radians(values[2])])


def _planning_params(mu):
    from drake_slide.params import PinchGraspParams

    params = PinchGraspParams()
    if mu is not None:
        if not (math.isfinite(mu) and 0 < mu <= 5):
            raise ValueError(f"--mu = {mu} breaks '0 < mu <= 5' (a friction coefficient)")
        params = dataclasses.replace(params, mu=float(mu))
    return params


def plan_summary(plan, *, config, wall_time: float) -> dict:
    """JSON-ready summary of a plan (success or failure), units in the key names."""
    from planning.pinch.plan import slide_lead

    res = dict(plan.constraint_residuals)
    utilisation = res.pop("utilisation", None)
    slip_margin = res.pop("slip_margin", None)
    failed = sorted(k for k, v in res.items() if v > config.feasibility_tolerance)
    summary = {
        "success": bool(plan.success),
        "reason": plan.reason,
        "solver": plan.solver,
        "solver_status": plan.solver_status,
        "r_init_m_m_deg": m_deg(plan.r_init),
        "r_goal_m_m_deg": m_deg(plan.r_goal),
        "planning_mu": float(plan.params.mu),
        "phase_times_s": [float(v) for v in plan.phase_times],
        "thesis_phase_times_s": list(THESIS_PHASE_TIMES),
        "total_time_s": plan.total_time,
        "solve_time_s": float(plan.solve_time),
        "wall_time_s": float(wall_time),
        "utilisation": None if utilisation is None else float(utilisation),
        "utilisation_limit": float(config.limit_scale),
        # The slide still starts with friction up to this fraction above the planner's.
        "slip_margin": None if slip_margin is None else float(slip_margin),
        # Peak offset of the sliding path from the straight line (0, 0 unless detoured).
        "slide_bulge_mm": [float(v) * 1e3 for v in plan.slide_bulge],
        # A bulge along the regrasp's translation: the translation leads (> 0) or lags the
        # rotation by this fraction at mid-slide (PlannerConfig.slide_leads); else None.
        "slide_lead": slide_lead(plan),
        # Time warp of the slide's progress (PlannerConfig.slide_warps; 0 = the cubic).
        "slide_warp": float(plan.slide_warp),
        "residuals": {k: float(v) for k, v in res.items()},
        "failed_constraints": failed,
        "validated": plan.validation is not None,
        "validated_final_error_mm_mm_deg": None,
        "validation_failures": [],
    }
    if plan.validation is not None:
        v = plan.validation
        summary["validated"] = bool(v.valid)
        summary["validated_final_error_mm_mm_deg"] = mm_deg(v.final_error)
        summary["validation_failures"] = list(v.failures)
        summary["sticking_held"] = bool(v.sticking_held)
        summary["joint_limit_margin"] = {k: float(x) for k, x in v.joint_limit_margin.items()}
    return summary


def run(args) -> int:
    from drake_slide.app.outputs import OutputSet, check_output_file, to_json
    from planning.pinch.regrasp_program import PlannerConfig, plan_dynamic_regrasp

    r_init = pose_from_cli("init", args.init)
    r_goal = pose_from_cli("goal", args.goal)
    params = _planning_params(args.mu)
    if args.out:
        check_output_file(args.out, "--out")
    plot = OutputSet(args.plot, command="plan", option="--plot") if args.plot else None
    config = PlannerConfig(solver=args.solver, evaluator=args.evaluator)
    started = time.perf_counter()
    try:
        plan = plan_dynamic_regrasp(r_init, r_goal, params=params, config=config)
    except BaseException:
        if plot is not None:
            plot.discard()
        raise
    wall = time.perf_counter() - started
    summary = plan_summary(plan, config=config, wall_time=wall)
    written = []
    if plot is not None:
        with plot:
            if plan.success:
                from drake_slide.app.figures.pinch import write_plan_figures

                names = [p.name for p in write_plan_figures(plan, plot.staging,
                                                           limit_scale=config.limit_scale)]
                written += [str(plot.final_path(name)) for name in names]
            else:
                plot.discard()
    if plan.success and args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        written.insert(0, str(plan.save(out)))  # temporary file + rename
    summary["written"] = written
    if args.json:
        print(to_json(summary))
    else:
        _report(summary)
    if not plan.success and (args.out or args.plot):
        print("no plan: nothing written", file=sys.stderr)
    return 0 if plan.success else 1


def _report(summary: dict) -> None:
    init, goal = summary["r_init_m_m_deg"], summary["r_goal_m_m_deg"]
    print(f"regrasp r_f^B [{init[0]:.4f} m, {init[1]:.4f} m, {init[2]:.2f} deg] -> "
          f"[{goal[0]:.4f} m, {goal[1]:.4f} m, {goal[2]:.2f} deg], planning mu = "
          f"{summary['planning_mu']:g}, solver {summary['solver']}")
    print(f"success: {summary['success']}")
    print(f"reason: {summary['reason']}")
    print(f"solve time: {summary['solve_time_s']:.3f} s (with validation "
          f"{summary['wall_time_s']:.3f} s)")
    util = summary["utilisation"]
    if util is not None:
        print(f"utilisation: {util:.3f} of the Table 4.1 velocity/acceleration limits "
              f"(allowed {summary['utilisation_limit']:g})")
    if summary.get("slip_margin") is not None:
        print(f"slip margin: the slide starts with friction up to "
              f"{100 * summary['slip_margin']:.0f} % above the planned mu")
    bulge = summary["slide_bulge_mm"]
    if summary.get("slide_lead") is not None:
        lead = summary["slide_lead"]
        print(f"sliding path: re-timed, the translation {'ahead of' if lead > 0 else 'behind'} "
              f"the rotation by {abs(lead):.2f} of the regrasp at mid-slide (the straight path "
              "needs more than the rate limits)")
    elif any(bulge):
        print(f"sliding path: detoured, [{bulge[0]:.1f} mm, {bulge[1]:.1f} mm] off the straight "
              "line at mid-slide (the straight path needs more than the rate limits)")
    if summary.get("slide_warp"):
        print(f"sliding path: re-timed, progress on the warped time tau + "
              f"{summary['slide_warp']:g} tau (1 - tau) (the straight path needs more than the "
              "rate limits)")
    if summary["success"]:
        t1, t2, t3 = summary["phase_times_s"]
        h1, h2, h3 = summary["thesis_phase_times_s"]
        print(f"phase times: T1 = {t1:.3f} s, T2 = {t2:.3f} s, T3 = {t3:.3f} s, total "
              f"{summary['total_time_s']:.3f} s (thesis: {h1} / {h2} / {h3} s, total "
              f"{h1 + h2 + h3:.2f} s)")
        err = summary["validated_final_error_mm_mm_deg"]
        if err is not None:
            print(f"validated final error (forward simulation at mu = "
                  f"{summary['planning_mu']:g}): [{err[0]:.4f} mm, {err[1]:.4f} mm, "
                  f"{err[2]:.4f} deg]; sticking phases stuck: {summary.get('sticking_held')}")
    else:
        print("constraint residuals (largest violation, > 0 violated):")
        for name, value in summary["residuals"].items():
            flag = "  VIOLATED" if name in summary["failed_constraints"] else ""
            print(f"  {name:<20} {value: .4g}{flag}")
        for failure in summary["validation_failures"]:
            print(f"  validation: {failure}")
    for path in summary["written"]:
        print(f"wrote {path}", file=sys.stderr)
