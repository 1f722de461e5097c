"""``drake-slide one-dof``: the 1-DOF sliding template of thesis Sec. 4.1.

Plans the three-phase motion (Eqs. 4.1-4.5), checks Theorem 1, simulates it exactly with
the planned friction and with the worst-case frictions mu0 (1 -+ eps) (App. A), runs
the iterative error reduction of Fig. 4.4 and writes ``summary.json`` plus the figures
``fig4_2_profiles.png``, ``fig4_3_friction_uncertainty.png`` and
``fig4_4_error_reduction.png`` to ``--out`` as one output set (``drake_slide.app.outputs``:
checked before any work, swapped in at the end, so a reader never sees a partial set).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from drake_slide import one_dof
from drake_slide.app.figures import one_dof as figs
from drake_slide.app.outputs import OutputSet, to_json

# Relative tolerance of the self-check "errors stay within rho^k": the loop's ratios are
# exact up to rounding (~1e-15 per iteration), and at a_f equal to the bound the ratio
# equals rho exactly, so the check needs a little slack above rounding.
_BOUND_RTOL = 1e-9


def add_arguments(parser) -> None:
    parser.add_argument("--a-o", type=float, default=1.0, metavar="M_S2",
                        help="planned max object acceleration a_o = mu0 f_N (unit mass) "
                             "[m/s^2] (default 1, so the others read as multiples of a_o)")
    parser.add_argument("--a-f", type=float, default=None, metavar="M_S2",
                        help="max finger acceleration a_f [m/s^2] (default: the Theorem 1 "
                             "bound for --eps, --a, --rho; 1.7 a_o for the thesis example)")
    parser.add_argument("--a", type=float, default=0.4, metavar="M_S2",
                        help="finger acceleration a of the sticking phases [m/s^2] "
                             "(default 0.4, the thesis example 0.4 a_o)")
    parser.add_argument("--eps", type=float, default=0.2,
                        help="friction uncertainty eps: mu in mu0 [1 - eps, 1 + eps] [-] "
                             "(default 0.2)")
    parser.add_argument("--rho", type=float, default=0.5,
                        help="target convergence rate rho of Theorem 1 [-] (default 0.5)")
    parser.add_argument("--d-goal", type=float, default=0.05, metavar="M",
                        help="desired relative displacement d_goal [m] (default 0.05)")
    parser.add_argument("--iterations", type=int, default=6,
                        help="plan-execute iterations per worst case (default 6)")
    parser.add_argument("--out", default="out/one_dof", metavar="DIR",
                        help="output folder for summary.json and PNGs (default out/one_dof)")
    parser.add_argument("--json", action="store_true",
                        help="print the summary JSON on stdout instead of the table")


# --------------------------------------------------------------------------------------
# Computation
# --------------------------------------------------------------------------------------


def _theorem1(args) -> tuple[dict, float]:
    """Theorem 1 status and the a_f to use (the bound when --a-f is not given)."""
    try:
        conditions = one_dof.theorem1_conditions(args.a_o, args.eps, args.a, args.rho)
    except ValueError as err:
        if args.a_f is None:
            raise ValueError(
                f"{err}; Theorem 1 gives no a_f bound here, so give --a-f explicitly"
            ) from err
        return {"satisfied": False, "reason": str(err)}, args.a_f
    a_f = conditions.a_f_min if args.a_f is None else args.a_f
    status = {
        "satisfied": True,
        "reason": None,
        **conditions.to_dict(),
        "a_f_min_appendix_form": one_dof.theorem1_a_f_bound_appendix(
            args.a_o, args.eps, args.a, args.rho
        ),
    }
    try:
        conditions.check_a_f(a_f)
    except ValueError as err:
        status.update(satisfied=False, reason=str(err))
    return status, a_f


def _events(sim: one_dof.OneDofSimulation) -> list[dict]:
    return [{"time": e.time, "kind": e.kind, "mode": e.mode} for e in sim.events]


def compute_summary(args) -> tuple[dict, dict]:
    """The JSON summary and the objects the figures need."""
    if not 1 <= args.iterations <= 1000:
        raise ValueError(f"--iterations = {args.iterations!r} breaks '1 <= iterations <= 1000'")
    theorem, a_f = _theorem1(args)
    plan = one_dof.one_dof_plan(a_f, args.a_o, args.a, args.d_goal)
    if plan.duration == 0.0:
        raise ValueError("--d-goal = 0.0 breaks 'd_goal != 0' (nothing to demonstrate)")
    schedule = plan.schedule()
    nominal = one_dof.simulate_one_dof(schedule, a_o_true=args.a_o)
    d2, d3 = one_dof.worst_case_sliding_errors(
        a_f=a_f, a_o=args.a_o, a=args.a, epsilon=args.eps, d_goal=args.d_goal
    )
    low_mu = one_dof.simulate_one_dof(schedule, a_o_true=args.a_o * (1 - args.eps))
    high_mu = one_dof.simulate_one_dof(schedule, a_o_true=args.a_o * (1 + args.eps))
    low_it, high_it = one_dof.worst_case_error_reduction(
        a_f=a_f, a_o=args.a_o, a=args.a, d_goal=args.d_goal, epsilon=args.eps,
        iterations=args.iterations,
    )
    k = np.arange(args.iterations + 1)
    bound = args.rho**k
    worst = np.maximum(np.abs(low_it.normalized_errors), np.abs(high_it.normalized_errors))
    within = bool(np.all(worst <= bound * (1 + _BOUND_RTOL)))
    s = plan.direction
    summary = {
        "inputs": {
            "a_o": args.a_o,
            "a_f": a_f,
            "a_f_source": "theorem1_bound" if args.a_f is None else "given",
            "a": args.a,
            "epsilon": args.eps,
            "rho": args.rho,
            "d_goal": args.d_goal,
            "iterations": args.iterations,
            "units": "m, s, m/s^2 (unit object mass)",
        },
        "theorem1": theorem,
        "plan": {
            "T1": plan.T1, "T2": plan.T2, "T3": plan.T3, "T4": plan.T4,
            "duration": plan.duration,
            "schedule_durations": list(schedule.durations),
            "schedule_accelerations": list(schedule.accelerations),
        },
        "nominal_simulation": {
            "a_o_true": args.a_o,
            "final_d": nominal.final_d,
            "final_error": args.d_goal - nominal.final_d,
            "final_finger_position": nominal.final_q_f,
            "final_finger_velocity": nominal.final_v_f,
            "events": _events(nominal),
        },
        "worst_case_single_execution": {
            "low_friction": {
                "a_o_true": low_mu.a_o_true,
                "overshoot_d3_eq_A2": d3,
                "overshoot_simulated": s * (low_mu.final_d - args.d_goal),
            },
            "high_friction": {
                "a_o_true": high_mu.a_o_true,
                "undershoot_d2_eq_A1": d2,
                "undershoot_simulated": s * (args.d_goal - high_mu.final_d),
            },
        },
        "error_reduction": {
            "k": k.tolist(),
            "rho_k": bound.tolist(),
            "low_friction": low_it.to_dict(),
            "high_friction": high_it.to_dict(),
            "within_rho_k_bound": within,
        },
    }
    figures = {"plan": plan, "nominal": nominal, "low_mu": low_mu, "high_mu": high_mu,
               "low_it": low_it, "high_it": high_it, "d2": d2, "d3": d3}
    return summary, figures


# --------------------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------------------


def write_outputs(out: OutputSet, summary: dict, fig_data: dict) -> list[str]:
    """Write the figures, then summary.json (its ``files`` set), into the output set."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    inputs = summary["inputs"]
    figures = (
        ("fig4_2_profiles.png", lambda: figs.figure_profiles(plt, fig_data)),
        ("fig4_3_friction_uncertainty.png",
         lambda: figs.figure_uncertainty(plt, fig_data, inputs["epsilon"])),
        ("fig4_4_error_reduction.png", lambda: figs.figure_errors(plt, fig_data, inputs["rho"])),
    )
    return out.write_figures_and_summary(figures, summary, close=plt.close, dpi=120)


def format_table(summary: dict, out_dir: Path) -> str:
    """A short human-readable report of the summary."""
    i, th, p = summary["inputs"], summary["theorem1"], summary["plan"]
    nom, wc = summary["nominal_simulation"], summary["worst_case_single_execution"]
    er = summary["error_reduction"]
    a_o = i["a_o"]
    lines = [
        "1-DOF sliding template (thesis Sec. 4.1), unit object mass",
        f"  a_o = mu0 f_N = {a_o:g} m/s^2, a = {i['a']:g} m/s^2 ({i['a'] / a_o:.3g} a_o), "
        f"a_f = {i['a_f']:.4g} m/s^2 ({i['a_f'] / a_o:.4g} a_o, {i['a_f_source']})",
        f"  eps = {i['epsilon']:g}, rho = {i['rho']:g}, d_goal = {i['d_goal'] * 1e3:.4g} mm",
        "Theorem 1:",
    ]
    if "a_f_min" in th:
        lines.append(
            f"  a in ({th['a_min']:.4g}, {th['a_max']:.4g}) m/s^2, "
            f"rho in ({th['rho_min']:.4g}, 1), a_f >= {th['a_f_min']:.4g} m/s^2 "
            f"({th['a_f_min'] / a_o:.4g} a_o)"
        )
    lines.append("  conditions satisfied" if th["satisfied"]
                 else f"  NOT satisfied: {th['reason']}")
    lines += [
        "Plan (Eqs. 4.1-4.5):",
        f"  T1 = {p['T1']:.4f} s  T2 = {p['T2']:.4f} s  T3 = {p['T3']:.4f} s  "
        f"T4 = {p['T4']:.4f} s  total {p['duration']:.4f} s",
        f"  exact simulation with mu0: d = {nom['final_d'] * 1e3:.6g} mm "
        f"(error {nom['final_error']:.2e} m), finger back at {nom['final_finger_position']:.1e}"
        f" m, {nom['final_finger_velocity']:.1e} m/s",
        "Single execution, worst-case friction (App. A):",
        f"  mu0(1-eps): overshoot  {wc['low_friction']['overshoot_simulated'] * 1e3:8.4f} mm"
        f"   d3 (A.2) = {wc['low_friction']['overshoot_d3_eq_A2'] * 1e3:8.4f} mm",
        f"  mu0(1+eps): undershoot {wc['high_friction']['undershoot_simulated'] * 1e3:8.4f} mm"
        f"   d2 (A.1) = {wc['high_friction']['undershoot_d2_eq_A1'] * 1e3:8.4f} mm",
        "Iterative error reduction (Fig. 4.4), e_k / d_goal:",
        f"  {'k':>3} {'rho^k':>10} {'mu0(1-eps)':>12} {'mu0(1+eps)':>12}",
    ]
    low, high = er["low_friction"]["normalized_errors"], er["high_friction"]["normalized_errors"]
    for k, bound, e_low, e_high in zip(er["k"], er["rho_k"], low, high):
        lines.append(f"  {k:>3} {bound:>10.4g} {e_low:>12.4g} {e_high:>12.4g}")
    lines.append(
        "  |e_k| <= rho^k |e_0| for both cases: " + ("yes" if er["within_rho_k_bound"] else "NO")
    )
    lines.append(f"Wrote {', '.join(summary['files'])} to {out_dir}")
    return "\n".join(lines)


def run(args) -> int:
    for name in ("a_o", "a", "eps", "rho", "d_goal"):
        value = getattr(args, name)
        if not math.isfinite(value):
            raise ValueError(f"--{name.replace('_', '-')} = {value!r} breaks 'finite'")
    with OutputSet(args.out, command="one-dof") as out:  # checked before any work
        summary, fig_data = compute_summary(args)
        write_outputs(out, summary, fig_data)
    out_dir = out.target
    if args.json:
        print(to_json(summary))
    else:
        print(format_table(summary, out_dir))
    if summary["theorem1"]["satisfied"] and not summary["error_reduction"]["within_rho_k_bound"]:
        print("error: Theorem 1 holds but the simulated errors exceed rho^k; this is a bug",
              file=sys.stderr)
        return 1
    return 0
