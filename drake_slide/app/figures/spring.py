"""Figures of the spring-sliding regrasp (Figs. 5.9-5.12 of the thesis), matplotlib Agg.

Figures are built on ``matplotlib.figure.Figure`` with the Agg canvas (no pyplot global
state, no display) and written atomically (temporary file + rename).
"""


import numpy as np

from drake_slide.app.figures import new_figure, save_figure

__all__ = [
    "fcmap_figure",
    "identification_figure",
    "save_figure",
    "snapshot_figure",
    "trajectory_figure",
]


def fcmap_figure(fcmap, *, curve=None, plan=None, start=None, goal=None):
    """Fig. 5.10: feasible region (green), most robust curve xi* (red), planned path."""
    fig = new_figure(6.0, 5.4)
    ax = fig.add_subplot(1, 1, 1)
    grid = fcmap.grid
    step = grid[1] - grid[0]
    extent = [grid[0] - step / 2, grid[-1] + step / 2, grid[0] - step / 2, grid[-1] + step / 2]
    rgba = np.ones(fcmap.feasible.T.shape + (4,))
    rgba[fcmap.feasible.T] = (0.55, 0.85, 0.55, 1.0)
    ax.imshow(rgba, origin="lower", extent=extent, interpolation="nearest")
    distance = np.where(fcmap.feasible, fcmap.distance, np.nan)
    if np.any(np.isfinite(distance)):
        levels = np.linspace(0.0, np.nanmax(distance), 6)[1:-1]
        cs = ax.contour(grid, grid, distance.T, levels=levels, colors="0.35",
                        linewidths=0.6)
        ax.clabel(cs, fmt="%.3f", fontsize=6)
    if curve is not None:
        ax.plot(curve.y1, curve.y2, "r-", lw=1.8, label="most robust curve $\\xi^*$")
    if plan is not None and plan.planned_heights is not None:
        h = plan.planned_heights
        ax.plot(h[:, 0], h[:, 1], "k-", lw=1.5, label="planned path $\\xi(t)$")
        for point, name in ((plan.s_prime, "S'"), (plan.g_prime, "G'")):
            ax.plot(*point, "ko", ms=4, mfc="w")
            ax.annotate(name, point, textcoords="offset points", xytext=(5, -10), fontsize=8)
    for point, name in ((start, "S"), (goal, "G")):
        if point is not None:
            ax.plot(*point, "ks", ms=6)
            ax.annotate(name, point, textcoords="offset points", xytext=(5, 5), fontsize=9)
    ax.set_xlabel("$y_{f1}^{\\mathcal{B}}$ [m]")
    ax.set_ylabel("$y_{f2}^{\\mathcal{B}}$ [m]")
    ax.set_title(f"FCmap: feasible (green) {100 * fcmap.feasible_fraction:.1f}% of the grid")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left", fontsize=8)
    ax.set_aspect("equal")
    fig.tight_layout()
    return fig


def _draw_state(ax, obj, config, heights, forces, anchors, sliding, goal_points, mu):
    outline = obj.outline()
    ax.fill(outline[:, 0], outline[:, 1], color="0.88", zorder=0)
    ax.plot(outline[:, 0], outline[:, 1], color="0.4", lw=0.8)
    ax.axhline(0.0, color="0.2", lw=1.2)
    points, normals, _ = obj.contact_geometry(heights)
    scale = 0.005  # m per N for the force arrows
    edge_len = 0.03
    for i in range(2):
        p, n = points[i], normals[i]
        t = np.array([-n[1], n[0]])
        for sign in (1.0, -1.0):
            e = n + sign * mu * t
            e = e / np.linalg.norm(e)
            ax.plot([p[0], p[0] + edge_len * e[0]], [p[1], p[1] + edge_len * e[1]], "g-",
                    lw=0.8)
        f = forces[i]
        f_n = (f @ n) * n
        f_t = f - f_n
        for vec, color in ((f, "b"), (f_n, "r"), (f_t, "g")):
            ax.annotate("", xy=p + scale * vec, xytext=p,
                        arrowprops=dict(arrowstyle="->", color=color, lw=1.2))
        ax.plot(*anchors[i], "ks", ms=5, mfc="none")
        ax.plot([anchors[i][0], p[0]], [anchors[i][1], p[1]], color="0.5", lw=0.6, ls=":")
        ax.plot(*p, "o", color="r" if sliding[i] else "b", ms=6, zorder=5)
        ax.plot(*goal_points[i], "ko", ms=3)
    ax.set_xlim(-0.11, 0.11)
    ax.set_ylim(-0.02, 0.24)
    ax.set_xticks(np.arange(-0.1, 0.11, 0.1))
    ax.set_yticks(np.arange(0.0, 0.21, 0.1))
    ax.grid(True, lw=0.3)
    ax.set_aspect("equal")


def snapshot_figure(plan, simulation, *, times=None):
    """Fig. 5.11: snapshots of anchors, contacts, cone edges and force arrows."""
    config = plan.config
    obj = config.extruded_object
    t1 = config.sticking_time
    t21, t22, _ = plan.piece_times
    if times is None:
        times = [0.0, 0.5 * t1, t1 + 0.5 * t21, t1 + t21 + 0.5 * t22, t1 + t21 + t22,
                 plan.total_time]
    sim = simulation.contacts
    goal_points = np.stack([obj.contact_point(1, config.goal[0]),
                            obj.contact_point(2, config.goal[1])])
    columns = 3
    rows = (len(times) + columns - 1) // columns
    fig = new_figure(10.0, 4.4 * rows)
    for k, t in enumerate(times):
        idx = int(np.argmin(np.abs(sim.times - t)))
        ax = fig.add_subplot(rows, columns, k + 1)
        anchors = plan.hand_positions[idx] + np.stack(config.fingers.rest_points)
        _draw_state(ax, obj, config, sim.heights[0, idx], sim.forces[0, idx], anchors,
                    sim.sliding[0, idx], goal_points, config.fingers.mu)
        ax.set_title(f"t = {sim.times[idx]:.1f} s", fontsize=9)
    fig.suptitle("Simulated plan: squares anchors; blue / red contacts sticking / sliding; "
                 "black goal contacts;\ngreen lines cone edges; arrows f_c (blue), f_N (red), "
                 "f_t (green), 5 mm/N; grid 0.1 m", fontsize=9)
    fig.tight_layout()
    return fig


def trajectory_figure(plan, simulation):
    """Contact heights planned (dashed) vs simulated (solid), hand path, robustness."""
    sim = simulation.contacts
    fig = new_figure(7.5, 6.0)
    ax = fig.add_subplot(3, 1, 1)
    for i, color in ((0, "C0"), (1, "C1")):
        ax.plot(sim.times, plan.planned_heights[:, i], "--", color=color,
                label=f"planned $y_{{f{i + 1}}}$")
        ax.plot(sim.times, sim.heights[0, :, i], "-", color=color, lw=0.9,
                label=f"simulated $y_{{f{i + 1}}}$")
    ax.axvline(plan.config.sticking_time, color="0.5", lw=0.6)
    ax.set_ylabel("contact height [m]")
    ax.legend(fontsize=7, ncol=2)
    ax = fig.add_subplot(3, 1, 2)
    ax.plot(sim.times, plan.hand_positions[:, 0], label="$x_h$")
    ax.plot(sim.times, plan.hand_positions[:, 1], label="$y_h$")
    ax.set_ylabel("hand position [m]")
    ax.legend(fontsize=7)
    ax = fig.add_subplot(3, 1, 3)
    ax.plot(sim.times, simulation.distance_along, "k-")
    ax.set_ylabel("robustness d")
    ax.set_xlabel("t [s]")
    fig.tight_layout()
    return fig


def identification_figure(trajectory, result):
    """Fig. 5.9: measured (dashed) and fitted (solid) fingertip positions in B."""
    fig = new_figure(7.5, 5.0)
    t = trajectory.t
    ax = fig.add_subplot(2, 1, 1)
    for i, color in ((0, "C0"), (1, "C1")):
        ax.plot(t, trajectory.fingertips[:, i, 1], ",", color=color, alpha=0.4)
        ax.plot(t, result.fitted_heights[:, i], "-", color=color, lw=1.2,
                label=f"finger {i + 1}")
    ax.set_ylabel("$y_{fi}^{\\mathcal{B}}$ [m]")
    ax.legend(fontsize=8)
    ax.set_title("fingertip positions: measured (dots) and fitted (lines)")
    ax = fig.add_subplot(2, 1, 2)
    for i, color in ((0, "C0"), (1, "C1")):
        ax.plot(t, trajectory.fingertips[:, i, 0], ",", color=color, alpha=0.4)
        ax.plot(t, result.fitted_points[:, i, 0], "-", color=color, lw=1.2)
    ax.set_ylabel("$x_{fi}^{\\mathcal{B}}$ [m]")
    ax.set_xlabel("t [s]")
    fig.tight_layout()
    return fig
