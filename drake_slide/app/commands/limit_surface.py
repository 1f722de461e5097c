"""``drake-slide limit-surface``: pinch-grasp limit surfaces, numeric vs ellipsoid (App. B).

Computes the numeric limit surface of each pad by integrating Eqs. (B.13-B.17) over a
grid of centres of rotation (l_c, psi), compares it with the deformed-ellipsoid
approximation A(gamma) of Eqs. (B.18-B.24) for gamma in [0, gamma_max] (B.12), measures
the convergence of the polar quadrature, and builds the four-finger grasp limit surface
of Fig. 4.7. Writes ``summary.json`` and the figures ``figB3_numeric_vs_ellipsoid.png``,
``figB4_cor_on_y_axis.png`` and ``fig4_7_four_finger_gls.png`` to ``--out`` as one output
set (``drake_slide.app.outputs``: checked before any work, swapped in at the end).

Agreement metrics, per gamma and pad, over the COR grid:

* radial error |sqrt(f^T A_m f) - 1| of each numeric wrench f (how far the numeric
  point is from the ellipsoid along its ray);
* matched-velocity error |S^-1 (f - Gamma(v))|, where v is the finger's sliding twist
  at the pad centre that produces f (the object turns at unit rate about the COR) and
  S = diag(mu f_N, mu f_N, c a mu f_N) normalises by the ellipsoid's semi-axes.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from drake_slide.app.outputs import OutputSet, to_json
from drake_slide.limit_surface import GraspLimitSurface, limit_surface_wrench, wrench_map
from drake_slide.params import PinchGraspParams
from drake_slide.pinch import (
    ellipsoid_matrix_local,
    gamma_max,
    numeric_limit_surface,
    pressure_model,
)

# App. B evaluates gamma_max and Figs. B.3-B.4 with f_g = -0.5 N (Table 4.2 gives
# -m g = -0.480 N).
APPENDIX_B_F_G = -0.5

# Quadrature used for the agreement table (App. B's integrals; error ~5e-4 of mu f_N for
# CORs inside the patch, ~1e-15 outside, see quadrature_convergence).
N_RADIAL = 24
N_ANGULAR = 96


def cor_grid(radius: float, n_distance: int = 24, n_angle: int = 12) -> np.ndarray:
    """A (n_distance * n_angle, 2) grid of centres of rotation (l_c, psi).

    l_c = radius * geomspace(0.02, 50, n_distance) (from near-pure rotation about the pad
    centre to near-pure translation) and psi uniform in [0, 2 pi). With counterclockwise
    rotation this covers one half of the limit surface; the other half is its mirror
    image -f (clockwise rotation about the same COR).
    """
    if n_distance < 2 or n_angle < 1:
        raise ValueError(
            f"n_distance = {n_distance}, n_angle = {n_angle} break 'n_distance >= 2, "
            "n_angle >= 1'"
        )
    lc = radius * np.geomspace(0.02, 50.0, n_distance)
    psi = np.arange(n_angle) * (2 * math.pi / n_angle)
    grid_lc, grid_psi = np.meshgrid(lc, psi, indexing="ij")
    return np.stack([grid_lc.ravel(), grid_psi.ravel()], axis=1)


def matched_velocity(cors) -> np.ndarray:
    """Finger twists [v_x', v_y', omega] at the pad centre in F' for CORs (l_c, psi).

    The object turns counterclockwise at unit rate about c = l_c (-sin psi, cos psi), so
    its velocity at the pad centre is (l_c cos psi, l_c sin psi) (Eq. B.15 at r = 0); the
    finger slides relative to the object with the opposite twist. l_c = +-inf (pure
    translation) gives the unit translation -+(cos psi, sin psi, 0).
    """
    cors = np.atleast_2d(np.asarray(cors, dtype=float))
    lc, psi = cors[:, 0], cors[:, 1]
    finite = np.isfinite(lc)
    lc_f = np.where(finite, lc, 0.0)
    rotating = np.stack([lc_f * np.cos(psi), lc_f * np.sin(psi), np.ones_like(lc)], axis=1)
    sign = np.where(finite, 1.0, np.sign(lc))
    translating = np.stack([sign * np.cos(psi), sign * np.sin(psi), np.zeros_like(lc)], axis=1)
    return -np.where(finite[:, None], rotating, translating)


def pad_scales(params: PinchGraspParams, gamma: float, *, finger: int, f_g: float,
               mu: float | None = None) -> np.ndarray:
    """S = [mu f_N, mu f_N, c a mu f_N]: the ellipsoid semi-axes of a pad (App. B.2.2)."""
    mu = params.mu if mu is None else mu
    model = pressure_model(params, gamma, f_g=f_g)
    f_n = abs(model.f_n1) if finger == 1 else model.f_n2
    return mu * f_n * np.array([1.0, 1.0, params.moment_constant * params.patch_radius])


@dataclasses.dataclass
class Agreement:
    """Numeric vs ellipsoid limit surface of one pad at one gamma."""

    gamma: float
    finger: int
    # Numeric wrenches (N, 3) in F' and their ellipsoid counterparts Gamma(v) (N, 3).
    numeric: np.ndarray
    ellipsoid: np.ndarray
    # |sqrt(f^T A_m f) - 1| (N,) and |S^-1 (f - Gamma(v))| (N,).
    radial_error: np.ndarray
    matched_error: np.ndarray
    scales: np.ndarray

    def row(self, patch_radius: float) -> dict:
        return {
            "gamma": self.gamma,
            "gamma_over_a": self.gamma / patch_radius,
            "finger": self.finger,
            "radial_error_max": float(np.max(self.radial_error)),
            "radial_error_mean": float(np.mean(self.radial_error)),
            "matched_velocity_error_max": float(np.max(self.matched_error)),
            "matched_velocity_error_mean": float(np.mean(self.matched_error)),
        }


def agreement(params: PinchGraspParams, gamma: float, *, finger: int = 2,
              f_g: float = APPENDIX_B_F_G, cors=None, n_radial: int = N_RADIAL,
              n_angular: int = N_ANGULAR) -> Agreement:
    """Compare the numeric limit surface (B.13-B.17) with the ellipsoid A_m (B.24)."""
    cors = cor_grid(params.patch_radius) if cors is None else np.asarray(cors, dtype=float)
    numeric = numeric_limit_surface(params, gamma, cors, finger=finger, f_g=f_g,
                                    n_radial=n_radial, n_angular=n_angular)
    a_m = ellipsoid_matrix_local(params, gamma, finger=finger, f_g=f_g)
    radial = np.abs(np.sqrt(np.einsum("ni,ij,nj->n", numeric, a_m, numeric)) - 1.0)
    ellipsoid = limit_surface_wrench(a_m, matched_velocity(cors))
    scales = pad_scales(params, gamma, finger=finger, f_g=f_g)
    matched = np.linalg.norm((numeric - ellipsoid) / scales, axis=1)
    return Agreement(float(gamma), finger, numeric, ellipsoid, radial, matched, scales)


def quadrature_convergence(params: PinchGraspParams, gamma: float, *,
                           f_g: float = APPENDIX_B_F_G,
                           orders=(4, 8, 16, 32, 64), reference_order: int = 256) -> dict:
    """Error of the polar quadrature (n_radial = n, n_angular = 4 n) vs a fine reference.

    Three groups of CORs: inside the patch (l_c < a: the direction field v-hat jumps at
    the COR, so the integrand is singular and the convergence algebraic), outside it
    (analytic integrand: spectral convergence) and at infinity (pure translation: the
    integrand is a polynomial, exact for any n). Errors are max-norms normalised by
    S = [mu f_N, mu f_N, c a mu f_N]. The rate is the least-squares slope of
    log(error) against log(n) for the inside group.
    """
    a = params.patch_radius
    groups = {
        "inside": np.array([[0.3 * a, 0.4], [0.7 * a, 2.0], [0.5 * a, 4.0], [0.9 * a, 5.5]]),
        "outside": np.array([[1.5 * a, 0.4], [3.0 * a, 2.0], [2.0 * a, 4.0], [10 * a, 5.5]]),
        "translation": np.array([[np.inf, 0.3], [-np.inf, 1.3], [np.inf, 4.0]]),
    }
    scales = pad_scales(params, gamma, finger=2, f_g=f_g)
    out = {"gamma": float(gamma), "orders": [int(n) for n in orders],
           "n_angular_per_n_radial": 4, "reference_order": int(reference_order)}
    for name, cors in groups.items():
        reference = numeric_limit_surface(params, gamma, cors, f_g=f_g,
                                          n_radial=reference_order,
                                          n_angular=4 * reference_order)
        errors = []
        for n in orders:
            w = numeric_limit_surface(params, gamma, cors, f_g=f_g, n_radial=n,
                                      n_angular=4 * n)
            errors.append(float(np.max(np.abs((w - reference) / scales))))
        out[name] = errors
    slope = np.polyfit(np.log(np.asarray(orders, float)), np.log(out["inside"]), 1)[0]
    out["inside_rate"] = float(slope)
    return out


# Fig. 4.7: three fingers on one face of the plate, one on the other. The thesis gives no
# numbers; we choose fingers 1-3 at the corners of a triangle around the CM with equal
# normal forces N and finger 4 at the CM with 3 N, so the normal forces and out-of-plane
# moments balance in a horizontal plane (sum_i N_i r_i = 0, gravity neglected). Each pad
# is a uniform-pressure soft finger: s1 = s2 = mu N_i, s3 = c a mu N_i (App. B.2.2).
FOUR_FINGER_NORMAL_FORCES = np.array([2.0, 2.0, 2.0, 6.0])  # [N]
FOUR_FINGER_POSITIONS = np.array([[-0.03, 0.015], [0.0, -0.03], [0.03, 0.015], [0.0, 0.0]])
FOUR_FINGER_MU = 0.5
FOUR_FINGER_RADIUS = 0.01  # patch radius a [m]
FOUR_FINGER_C = 0.63


def four_finger_example() -> tuple[np.ndarray, np.ndarray]:
    """(A (4, 3, 3) in F_i+, r (4, 2) [m]) of the documented Fig. 4.7 grasp."""
    s1 = FOUR_FINGER_MU * FOUR_FINGER_NORMAL_FORCES
    s3 = FOUR_FINGER_C * FOUR_FINGER_RADIUS * s1
    a = np.stack([np.diag([x**-2, x**-2, z**-2]) for x, z in zip(s1, s3)])
    return a, FOUR_FINGER_POSITIONS.copy()


def _ellipsoid_mesh(a: np.ndarray, n: int = 24) -> np.ndarray:
    """(n, 2n, 3) points of f^T A f = 1 on a latitude-longitude grid."""
    w, q = np.linalg.eigh(a)
    th, ph = np.meshgrid(np.linspace(0, math.pi, n), np.linspace(0, 2 * math.pi, 2 * n),
                         indexing="ij")
    s = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=-1)
    return s @ (q @ np.diag(w**-0.5) @ q.T)


def four_finger_summary(n_points: int = 400, seed: int = 0) -> dict:
    """Numbers behind Fig. 4.7: each mapped LS inside the composite GLS, and its extents."""
    a, r = four_finger_example()
    gls = GraspLimitSurface(a, r)
    rng = np.random.default_rng(seed)
    max_gauge = []
    for i in range(len(a)):
        w, q = np.linalg.eigh(a[i])
        s = rng.normal(size=(n_points, 3))
        s /= np.linalg.norm(s, axis=1)[:, None]
        local = s @ (q @ np.diag(w**-0.5) @ q.T)
        max_gauge.append(float(np.max(gls.gauge(local @ wrench_map(r[i]).T))))
    boundary = gls.boundary_points(n_points)
    extents = gls.support(np.eye(3))
    return {
        "positions": r.tolist(),
        "normal_forces": FOUR_FINGER_NORMAL_FORCES.tolist(),
        "mu": FOUR_FINGER_MU,
        "patch_radius": FOUR_FINGER_RADIUS,
        "c": FOUR_FINGER_C,
        "max_gauge_of_mapped_ls": max_gauge,
        "boundary_gauge_max_deviation": float(np.max(np.abs(gls.gauge(boundary) - 1.0))),
        "gls_extent_fx_fy_mz": extents.tolist(),
    }


# --------------------------------------------------------------------------------------
# Command
# --------------------------------------------------------------------------------------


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


def _figure_b3(plt, data):
    """Fig. B.3: numeric points (both rotation senses) and the ellipsoid, normalised F'."""
    params, f_g = data["params"], data["f_g"]
    gammas = data["gammas"][np.round(np.linspace(0, len(data["gammas"]) - 1, 4)).astype(int)]
    fig = plt.figure(figsize=(10, 9))
    for k, g in enumerate(gammas):
        ax = fig.add_subplot(2, 2, k + 1, projection="3d")
        result = data["by_gamma"][(float(g), 2)]
        s = result.scales
        pts = np.vstack([result.numeric, -result.numeric]) / s
        ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], s=3, color="tab:blue",
                   label="numeric (B.13-B.17)")
        mesh = _ellipsoid_mesh(ellipsoid_matrix_local(params, g, f_g=f_g)) / s
        ax.plot_wireframe(mesh[..., 0], mesh[..., 1], mesh[..., 2], color="tab:green",
                          lw=0.4, alpha=0.6, label="ellipsoid A_m (B.24)")
        ax.set_xlabel("$f_x'/\\mu f_N$", fontsize=8)
        ax.set_ylabel("$f_y'/\\mu f_N$", fontsize=8)
        ax.set_zlabel("$m_z/c a \\mu f_N$", fontsize=8)
        ax.tick_params(labelsize=6)
        ax.set_title(f"$\\gamma$ = {g / params.patch_radius:.3f} a: radial err max "
                     f"{np.max(result.radial_error):.3f}", fontsize=9)
        if k == 0:
            ax.legend(fontsize=7, loc="upper left")
    fig.suptitle("Finger 2 limit surface: numeric integral vs deformed ellipsoid (Fig. B.3)",
                 fontsize=10)
    fig.tight_layout()
    return fig


def _figure_b4(plt, data):
    """Fig. B.4: CORs on the y'-axis (psi = 0 and pi), f_x'-m_z plane."""
    params, f_g = data["params"], data["f_g"]
    a = params.patch_radius
    gammas = data["gammas"][np.round(np.linspace(0, len(data["gammas"]) - 1, 4)).astype(int)]
    lc = a * np.geomspace(0.01, 100.0, 60)
    cors = np.concatenate([np.stack([lc, np.zeros_like(lc)], 1),
                           np.stack([lc, np.full_like(lc, math.pi)], 1),
                           [[np.inf, 0.0], [-np.inf, 0.0]]])
    fig, axes = plt.subplots(2, 2, figsize=(9, 8))
    t = np.linspace(0, 2 * math.pi, 400)
    for ax, g in zip(axes.ravel(), gammas):
        w = numeric_limit_surface(params, g, cors, f_g=f_g, n_radial=N_RADIAL,
                                  n_angular=N_ANGULAR)
        w = np.vstack([w, -w])
        s = pad_scales(params, g, finger=2, f_g=f_g)
        a_m = ellipsoid_matrix_local(params, g, f_g=f_g)
        # Slice f_y = 0 of the ellipsoid: [f_x, m_z] with the 2x2 block of A_m.
        block = a_m[np.ix_([0, 2], [0, 2])]
        ww, q = np.linalg.eigh(block)
        ring = np.stack([np.cos(t), np.sin(t)], 1) @ (q @ np.diag(ww**-0.5) @ q.T)
        ax.plot(w[:, 0] / s[0], w[:, 2] / s[2], ".", ms=4, color="tab:blue",
                label="numeric, COR on y'")
        ax.plot(ring[:, 0] / s[0], ring[:, 1] / s[2], color="tab:green", label="ellipsoid")
        ax.set_xlabel("$f_x'/\\mu f_N$")
        ax.set_ylabel("$m_z/c a \\mu f_N$")
        ax.set_title(f"$\\gamma$ = {g / a:.3f} a", fontsize=9)
        ax.grid(alpha=0.3)
        ax.set_aspect("equal")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("COR moving along the y'-axis, $f_x m_z$-plane (Fig. B.4)", fontsize=10)
    fig.tight_layout()
    return fig


def _figure_4_7(plt):
    """Fig. 4.7: LS of each finger in F_i+, mapped to B+, and the composite GLS."""
    a, r = four_finger_example()
    gls = GraspLimitSurface(a, r)
    fig = plt.figure(figsize=(13, 8))
    ax = fig.add_subplot(2, 4, 1)
    ax.add_patch(plt.Rectangle((-60, -45), 120, 90, fill=False))  # a 120 x 90 mm plate
    for i, (x, y) in enumerate(r * 1e3):
        style = dict(color="tab:red") if i < 3 else dict(color="tab:blue", ls="--")
        ax.add_patch(plt.Circle((x, y), FOUR_FINGER_RADIUS * 1e3, fill=False, **style))
        ax.annotate(f"{i + 1}", (x, y), ha="center", va="center", fontsize=8)
    ax.plot(0, 0, "kd", ms=4)
    ax.set_aspect("equal")
    ax.set_xlim(-70, 70)
    ax.set_ylim(-55, 55)
    ax.set_xlabel("x [mm]", fontsize=7)
    ax.set_ylabel("y [mm]", fontsize=7)
    ax.tick_params(labelsize=6)
    ax.set_title("(a) fingers 1-3 on top (red), 4 below at the CM (blue)", fontsize=8)
    lim = np.max(np.abs(gls.boundary_points(400)), axis=0) * 1.05
    panels = [("(b) LS of fingers 1-3 in $F_i^+$", [_ellipsoid_mesh(a[0])])]
    for i in range(3):
        panels.append((f"({'cde'[i]}) finger {i + 1} mapped to $B^+$",
                       [_ellipsoid_mesh(a[i]) @ wrench_map(r[i]).T]))
    panels.append(("(f) finger 4 ($F_4^+ = B^+$)", [_ellipsoid_mesh(a[3])]))
    panels.append(("(g) all mapped LSs in $B^+$",
                   [_ellipsoid_mesh(a[i]) @ wrench_map(r[i]).T for i in range(4)]))
    n = 24
    th, ph = np.meshgrid(np.linspace(1e-3, math.pi - 1e-3, n), np.linspace(0, 2 * math.pi, 2 * n),
                         indexing="ij")
    u = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1)
    gls_mesh = gls.sliding_wrench((u / gls.scale).reshape(-1, 3)).reshape(u.shape)
    panels.append(("(h) composite GLS (4.12)", [gls_mesh]))
    colors = ["tab:red", "tab:orange", "tab:purple", "tab:blue"]
    for k, (title, meshes) in enumerate(panels):
        ax = fig.add_subplot(2, 4, k + 2, projection="3d")
        for j, mesh in enumerate(meshes):
            color = "tab:green" if k == len(panels) - 1 else colors[j % 4] if len(
                meshes) > 1 else "tab:gray"
            ax.plot_wireframe(mesh[..., 0], mesh[..., 1], mesh[..., 2], lw=0.4, color=color,
                              alpha=0.7)
        ax.set_xlim(-lim[0], lim[0])
        ax.set_ylim(-lim[1], lim[1])
        ax.set_zlim(-lim[2], lim[2])
        ax.set_xlabel("$f_x$ [N]", fontsize=7)
        ax.set_ylabel("$f_y$ [N]", fontsize=7)
        ax.set_zlabel("$m_z$ [N m]", fontsize=7)
        ax.tick_params(labelsize=6)
        ax.set_box_aspect(None, zoom=0.85)  # keep the m_z label inside the panel
        ax.set_title(title, fontsize=8)
    fig.suptitle("Four-finger grasp limit surface (Fig. 4.7): positions and normal forces "
                 "as documented in commands_limit_surface.py", fontsize=10)
    fig.tight_layout()
    return fig


def write_outputs(out: OutputSet, summary: dict, fig_data: dict) -> list[str]:
    """Write the figures, then summary.json (its ``files`` set), into the output set."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figures = (
        ("figB3_numeric_vs_ellipsoid.png", lambda: _figure_b3(plt, fig_data)),
        ("figB4_cor_on_y_axis.png", lambda: _figure_b4(plt, fig_data)),
        ("fig4_7_four_finger_gls.png", lambda: _figure_4_7(plt)),
    )
    names = []
    for name, make in figures:
        fig = make()
        try:
            out.write_figure(name, fig, dpi=110)
        finally:
            plt.close(fig)
        names.append(name)
    summary["files"] = ["summary.json", *names]
    out.write_json("summary.json", summary)
    return summary["files"]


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
