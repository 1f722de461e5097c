"""``drake-slide limit-surface``: pinch-grasp limit surfaces, numeric vs ellipsoid (App. B).

Runs :mod:`drake_slide.limit_surface_study` (numeric limit surface vs the ellipsoid
A(gamma), quadrature convergence, the Fig. 4.7 four-finger example) and writes
``summary.json`` and the figures ``figB3_numeric_vs_ellipsoid.png``,
``figB4_cor_on_y_axis.png`` and ``fig4_7_four_finger_gls.png`` to ``--out`` as one output
set (``drake_slide.app.outputs``: checked before any work, swapped in at the end).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from drake_slide.app.figures import limit_surface as figs
from drake_slide.app.outputs import OutputSet, to_json
from drake_slide.limit_surface_study import (
    APPENDIX_B_F_G,
    N_ANGULAR,
    N_RADIAL,
    agreement,
    cor_grid,
    four_finger_summary,
    quadrature_convergence,
)
from drake_slide.params import PinchGraspParams
from drake_slide.pinch import (
    gamma_max,
)

# Upper bound of --gammas: each value costs two numeric limit surfaces.
MAX_GAMMAS = 200


def add_arguments(parser) -> None:
    parser.add_argument("--out", default="out/limit_surface", metavar="DIR",
                        help="output folder for summary.json and PNGs "
                             "(default out/limit_surface)")
    parser.add_argument("--json", action="store_true",
                        help="print the summary JSON on stdout instead of the table")
    parser.add_argument("--f-g", type=float, default=APPENDIX_B_F_G, metavar="N",
                        help="out-of-plane gravity f_g [N] (default -0.5 N as in App. B; "
                             "Table 4.2 gives -m g = -0.480 N)")
    parser.add_argument("--gammas", type=int, default=7, metavar="K",
                        help="number of gamma values in [0, gamma_max] for the table "
                             "(default 7)")


def compute_summary(params: PinchGraspParams, *, f_g: float, n_gammas: int) -> tuple:
    """The report's numbers (summary dict) and the data its figures need."""
    if not (math.isfinite(f_g) and f_g < 0):
        raise ValueError(f"--f-g = {f_g!r} breaks 'f_g < 0' (gravity pushes the object down)")
    if not 2 <= n_gammas <= MAX_GAMMAS:
        raise ValueError(f"--gammas = {n_gammas} breaks '2 <= gammas <= {MAX_GAMMAS}' (each "
                         "gamma integrates two numeric limit surfaces over the COR grid)")
    a = params.patch_radius
    g_max = gamma_max(params, f_g=f_g)
    gammas = np.linspace(0.0, g_max, n_gammas)
    rows, by_gamma = [], {}
    for g in gammas:
        for finger in (1, 2):
            result = agreement(params, g, finger=finger, f_g=f_g)
            rows.append(result.row(a))
            by_gamma[(float(g), finger)] = result
    finger2 = [r for r in rows if r["finger"] == 2]
    summary = {
        "params": dataclasses.asdict(params) | {
            "object_size": params.object_size.tolist(),
            "link_lengths": params.link_lengths.tolist()},
        "f_g": f_g,
        "gamma_max": g_max,
        "gamma_max_over_a": g_max / a,
        "gamma_max_over_a_appendix_b": gamma_max(params, f_g=APPENDIX_B_F_G) / a,
        "gamma_max_over_a_table_4_2": gamma_max(params) / a,
        "cor_grid": {"n_distance": 24, "n_angle": 12,
                     "l_c_over_a": [0.02, 50.0], "psi": "uniform in [0, 2 pi)"},
        "quadrature": {"n_radial": N_RADIAL, "n_angular": N_ANGULAR},
        "agreement": rows,
        "agreement_worst_finger2": {
            "radial_error_max": max(r["radial_error_max"] for r in finger2),
            "radial_error_mean": max(r["radial_error_mean"] for r in finger2),
            "matched_velocity_error_max": max(r["matched_velocity_error_max"]
                                              for r in finger2),
        },
        "quadrature_convergence": quadrature_convergence(params, 0.8 * g_max, f_g=f_g),
        "four_finger_fig4_7": four_finger_summary(),
    }
    return summary, {"gammas": gammas, "by_gamma": by_gamma, "params": params, "f_g": f_g}


def write_outputs(out: OutputSet, summary: dict, fig_data: dict) -> list[str]:
    """Write the figures, then summary.json (its ``files`` set), into the output set."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figures = (
        ("figB3_numeric_vs_ellipsoid.png", lambda: figs.figure_b3(plt, fig_data)),
        ("figB4_cor_on_y_axis.png", lambda: figs.figure_b4(plt, fig_data)),
        ("fig4_7_four_finger_gls.png", lambda: figs.figure_4_7(plt)),
    )
    return out.write_figures_and_summary(figures, summary, close=plt.close, dpi=110)


def format_table(summary: dict, out_dir: Path) -> str:
    """A short human-readable report of the summary."""
    a = summary["params"]["patch_radius"]
    lines = [
        "Pinch-grasp limit surfaces (thesis App. B), Table 4.2 parameters",
        f"  f_g = {summary['f_g']:g} N: gamma_max = {summary['gamma_max'] * 1e3:.3f} mm = "
        f"{summary['gamma_max_over_a']:.4f} a (Eq. B.12; thesis: 1.279 a at f_g = -0.5 N)",
        f"  Table 4.2 f_g = -m g: gamma_max = {summary['gamma_max_over_a_table_4_2']:.4f} a",
        f"Ellipsoid A(gamma) (B.18-B.24, c = {summary['params']['moment_constant']:g}) vs "
        f"numeric integral (B.13-B.17), {len(cor_grid(a))} CORs, "
        f"{N_RADIAL} x {N_ANGULAR} polar Gauss nodes",
        f"  {'gamma/a':>8} {'pad':>4} {'radial max':>11} {'radial mean':>12} "
        f"{'matched max':>12} {'matched mean':>13}",
    ]
    for r in summary["agreement"]:
        lines.append(
            f"  {r['gamma_over_a']:>8.3f} {r['finger']:>4d} {r['radial_error_max']:>11.4f} "
            f"{r['radial_error_mean']:>12.4f} {r['matched_velocity_error_max']:>12.4f} "
            f"{r['matched_velocity_error_mean']:>13.4f}"
        )
    c = summary["quadrature_convergence"]
    lines += [
        f"Quadrature convergence at gamma = {c['gamma'] / a:.3f} a (error / [mu f_N, mu f_N, "
        f"c a mu f_N] vs n = {c['reference_order']}):",
        f"  {'n_radial':>8} {'n_angular':>9} {'COR inside':>11} {'outside':>10} "
        f"{'translation':>12}",
    ]
    for n, e_in, e_out, e_tr in zip(c["orders"], c["inside"], c["outside"],
                                    c["translation"]):
        lines.append(f"  {n:>8d} {4 * n:>9d} {e_in:>11.2e} {e_out:>10.2e} {e_tr:>12.2e}")
    lines.append(
        f"  inside the patch the integrand is singular at the COR: observed rate "
        f"n^{c['inside_rate']:.2f}; outside it converges spectrally, translations are exact"
    )
    f4 = summary["four_finger_fig4_7"]
    lines += [
        "Four-finger GLS (Fig. 4.7): max gauge of each mapped LS = "
        + ", ".join(f"{g:.3f}" for g in f4["max_gauge_of_mapped_ls"])
        + " (< 1: inside the composite GLS)",
        f"Wrote {', '.join(summary['files'])} to {out_dir}",
    ]
    return "\n".join(lines)


def run(args) -> int:
    params = PinchGraspParams()
    with OutputSet(args.out, command="limit-surface") as out:  # checked before any work
        summary, fig_data = compute_summary(params, f_g=args.f_g, n_gammas=args.gammas)
        write_outputs(out, summary, fig_data)
    out_dir = out.target
    if args.json:
        print(to_json(summary))
    else:
        print(format_table(summary, out_dir))
    return 0
