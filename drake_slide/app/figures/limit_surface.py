"""Figures of ``drake-slide limit-surface``: Figs. B.3, B.4 and 4.7."""

from __future__ import annotations

import math

import numpy as np

from drake_slide.limit_surface import GraspLimitSurface, wrench_map
from drake_slide.limit_surface_study import (
    FOUR_FINGER_RADIUS,
    N_ANGULAR,
    N_RADIAL,
    ellipsoid_mesh,
    four_finger_example,
    pad_scales,
)
from drake_slide.pinch import ellipsoid_matrix_local, numeric_limit_surface


def figure_b3(plt, data):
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
        mesh = ellipsoid_mesh(ellipsoid_matrix_local(params, g, f_g=f_g)) / s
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


def figure_b4(plt, data):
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


def figure_4_7(plt):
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
    panels = [("(b) LS of fingers 1-3 in $F_i^+$", [ellipsoid_mesh(a[0])])]
    for i in range(3):
        panels.append((f"({'cde'[i]}) finger {i + 1} mapped to $B^+$",
                       [ellipsoid_mesh(a[i]) @ wrench_map(r[i]).T]))
    panels.append(("(f) finger 4 ($F_4^+ = B^+$)", [ellipsoid_mesh(a[3])]))
    panels.append(("(g) all mapped LSs in $B^+$",
                   [ellipsoid_mesh(a[i]) @ wrench_map(r[i]).T for i in range(4)]))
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
                 "as documented in drake_slide/limit_surface_study.py", fontsize=10)
    fig.tight_layout()
    return fig
