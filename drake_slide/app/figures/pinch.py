"""Figures of the dynamic regrasp planner and the iterative loop (Figs. 4.10-4.18).

* :func:`motion_figure` (Fig. 4.10): object CM path, finger contacts and orientations
  every 60 ms, the sliding region, and the grasp in the object's body frame;
* :func:`trajectory_figure` (Fig. 4.11): q_f and q_o, their velocities (q_f dot and
  G^T q_o dot, the velocity of the object point under the contact centre) and
  accelerations, sliding phase shaded;
* :func:`joint_figure` (Fig. 4.12): WAM joints 1, 4, 6 positions, velocities and
  accelerations against the Table 4.1 limits;
* :func:`iteration_figure` (Fig. 4.15): planned and actual r_f^B(t) of each iteration
  of one trial;
* :func:`repeatability_figure` (Fig. 4.17) and :func:`planning_time_figure` (Fig. 4.18):
  box plots over trials per iteration (box 25th-75th percentile, whiskers to the
  extreme points, red line the mean, as in the thesis).

Figures are ``matplotlib.figure.Figure`` objects on the Agg canvas (no pyplot state, no
display; matplotlib is imported only when a figure is made) and are written atomically
with :func:`save_figure`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from drake_slide.app.figures import new_figure, save_figure
from drake_slide.units import mm_deg_rows, rot2, wrap_angle

__all__ = [
    "iteration_figure",
    "joint_figure",
    "motion_figure",
    "planning_time_figure",
    "repeatability_figure",
    "trajectory_figure",
    "write_plan_figures",
]

# Thesis Fig. 4.10 shows a frame every 60 ms.
SNAPSHOT_DT = 0.06
# Length of the brown finger-orientation line (along the gripper arm) [m].
FINGER_LINE = 0.03
_ITERATION_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown",
                     "tab:pink", "tab:olive", "tab:cyan")
_SLIDE_COLOR = (0.55, 0.85, 0.55)


def _sample(trajectory, t, derivative: int = 0) -> np.ndarray:
    """(N, rows) values of a PiecewisePolynomial (or its derivative) at times t."""
    traj = trajectory if derivative == 0 else trajectory.derivative(derivative)
    return np.asarray(traj.vector_values(np.asarray(t, dtype=float))).T


def _times(plan, count: int = 700) -> np.ndarray:
    t1, t12 = plan.sliding_interval
    t = np.linspace(0.0, plan.total_time, count)
    return np.unique(np.concatenate([t, [t1, t12]]))


def _shade_slide(ax, plan, *, label: str | None = None) -> None:
    t1, t12 = plan.sliding_interval
    ax.axvspan(t1, t12, color=_SLIDE_COLOR, alpha=0.5, lw=0, label=label)


def _object_outline(q_o, size) -> np.ndarray:
    """Closed polygon (5, 2) of the plate outline at pose q_o = [x, y, theta]."""
    lx, ly = 0.5 * np.asarray(size, float)
    corners = np.array([[lx, ly], [-lx, ly], [-lx, -ly], [lx, -ly], [lx, ly]])
    return q_o[:2] + corners @ rot2(q_o[2]).T


def _finger_line(q_f, length: float = FINGER_LINE) -> np.ndarray:
    """Segment (2, 2) from the contact centre back along the gripper arm (finger -y)."""
    arm = np.array([-math.sin(q_f[2]), math.cos(q_f[2])])  # finger frame y-axis in W
    return np.array([q_f[:2], q_f[:2] - length * arm])


def _draw_body_axes(ax, q_o, length: float = 0.03) -> None:
    rot = rot2(q_o[2])
    for column, color in ((0, "red"), (1, "green")):
        d = rot[:, column] * length
        ax.annotate("", xy=(q_o[0] + d[0], q_o[1] + d[1]), xytext=(q_o[0], q_o[1]),
                    arrowprops=dict(arrowstyle="->", color=color, lw=1.0))


def _draw_motion(ax, plan, times, *, outlines: bool) -> None:
    q_o = _sample(plan.q_object, times)
    q_f = _sample(plan.q_hand, times)
    size = plan.params.object_size
    for k in range(len(times)):
        if outlines:
            poly = _object_outline(q_o[k], size)
            ax.plot(poly[:, 0], poly[:, 1], color="0.8", lw=0.5, zorder=1)
        seg = _finger_line(q_f[k])
        ax.plot(seg[:, 0], seg[:, 1], color="saddlebrown", lw=1.0, zorder=3)
    ax.plot(q_f[:, 0], q_f[:, 1], "o", color="red", ms=2.5, zorder=4)


def motion_figure(plan, *, snapshot_dt: float = SNAPSHOT_DT):
    """Fig. 4.10: whole motion, sliding-phase detail, and the grasp in the body frame."""
    plan.require_success()
    fig = new_figure(14.0, 5.0)
    axes = [fig.add_subplot(1, 3, i + 1) for i in range(3)]
    t = _times(plan)
    t1, t12 = plan.sliding_interval
    q_o = _sample(plan.q_object, t)
    sliding = (t >= t1) & (t <= t12)
    # (a) The whole motion, a frame every snapshot_dt.
    ax = axes[0]
    ax.plot(q_o[:, 0], q_o[:, 1], color="0.55", lw=1.2, label="object CM path")
    ax.plot(q_o[sliding, 0], q_o[sliding, 1], color="black", lw=3.0, label="sliding")
    snaps = np.append(np.arange(0.0, plan.total_time, snapshot_dt), plan.total_time)
    _draw_motion(ax, plan, snaps, outlines=True)
    _draw_body_axes(ax, q_o[0])
    _draw_body_axes(ax, q_o[-1])
    ax.plot([], [], "o", color="red", ms=3, label="finger contact")
    ax.plot([], [], color="saddlebrown", label="finger orientation")
    ax.set_title(f"whole motion, frames every {1e3 * snapshot_dt:.0f} ms", fontsize=9)
    ax.legend(fontsize=7, loc="best")
    # (b) The sliding phase in detail.
    ax = axes[1]
    ax.plot(q_o[sliding, 0], q_o[sliding, 1], color="black", lw=2.0, label="object CM (slide)")
    snaps = np.linspace(t1, t12, 9)
    _draw_motion(ax, plan, snaps, outlines=True)
    _draw_body_axes(ax, _sample(plan.q_object, [t1])[0])
    _draw_body_axes(ax, _sample(plan.q_object, [t12])[0])
    ax.set_title(f"sliding phase T1 = {t1:.3f} s to T1 + T2 = {t12:.3f} s "
                 f"(frames every {1e3 * (t12 - t1) / 8:.0f} ms)", fontsize=9)
    ax.legend(fontsize=7, loc="best")
    for ax in axes[:2]:
        ax.set_xlabel("world x [m]")
        ax.set_ylabel("world y [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    # (c) The grasp in the object's body frame: the plate, gamma_max and r_f^B(t).
    ax = axes[2]
    lx, ly = 0.5 * np.asarray(plan.params.object_size, float)
    outline = _object_outline(np.zeros(3), plan.params.object_size)
    ax.fill(outline[:, 0] * 1e3, outline[:, 1] * 1e3, color="0.92", ec="0.4")
    from drake_slide.pinch import gamma_max

    g = gamma_max(plan.params)
    phi = np.linspace(0.0, 2 * math.pi, 200)
    ax.plot(1e3 * g * np.cos(phi), 1e3 * g * np.sin(phi), ls="--", color="0.5", lw=0.8,
            label=f"gamma_max = {1e3 * g:.1f} mm")
    r_b = _sample(plan.r_f_B, t)
    ax.plot(1e3 * r_b[:, 0], 1e3 * r_b[:, 1], color="black", lw=2.0, label="finger path r_f^B")
    from planning.pinch.plan import slide_lead

    bulge = np.asarray(getattr(plan, "slide_bulge", np.zeros(2)), float)
    lead = slide_lead(plan)
    if np.any(bulge) and lead is None:
        ends = np.array([plan.r_init[:2], plan.r_goal[:2]]) * 1e3
        ax.plot(ends[:, 0], ends[:, 1], ls=":", color="tab:blue", lw=1.5,
                label=f"straight path (detoured by [{1e3 * bulge[0]:.1f}, "
                      f"{1e3 * bulge[1]:.1f}] mm)")
    elif lead is not None:
        ax.plot([], [], ls="", label=f"translation leading the rotation by {lead:.2f} "
                                     "(slide re-timed)")
    for r, marker, name in ((plan.r_init, "^", "initial"), (plan.r_goal, "o", "goal")):
        seg = _finger_line(np.asarray(r, float), 0.015)
        ax.plot(1e3 * seg[:, 0], 1e3 * seg[:, 1], color="saddlebrown", lw=1.5)
        ax.plot(1e3 * r[0], 1e3 * r[1], marker, color="red", ms=6,
                label=f"{name} [{1e3 * r[0]:.1f} mm, {1e3 * r[1]:.1f} mm, "
                      f"{math.degrees(r[2]):.1f} deg]")
    ax.annotate("", xy=(25, 0), xytext=(0, 0), arrowprops=dict(arrowstyle="->", color="red"))
    ax.annotate("", xy=(0, 25), xytext=(0, 0), arrowprops=dict(arrowstyle="->", color="green"))
    ax.set_xlim(-1.1e3 * lx, 1.1e3 * lx)
    ax.set_ylim(-1.1e3 * ly, 1.1e3 * ly)
    ax.set_aspect("equal")
    ax.set_xlabel("body x [mm]")
    ax.set_ylabel("body y [mm]")
    ax.set_title("grasp in the object frame B", fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(alpha=0.3)
    t1, t2, t3 = plan.phase_times
    fig.suptitle(f"Planned regrasp (Fig. 4.10): T1 = {t1:.3f} s, T2 = {t2:.3f} s, "
                 f"T3 = {t3:.3f} s (thesis 0.64 / 0.29 / 1.33 s)", fontsize=10)
    fig.tight_layout()
    return fig


def contact_point_motion(plan, t) -> tuple[np.ndarray, np.ndarray]:
    """G^T q_o dot and its time derivative: the object point under the contact centre.

    Velocity [vx - w dy, vy + w dx, w] and acceleration
    [ax - alpha dy - w d(dy)/dt, ay + alpha dx + w d(dx)/dt, alpha] with (dx, dy) the
    contact centre relative to the CM in world axes (the total derivative, as Fig. 4.11).
    """
    q_o, v_o, a_o = (_sample(plan.q_object, t, k) for k in range(3))
    q_f, v_f = (_sample(plan.q_hand, t, k) for k in range(2))
    d = q_f[:, :2] - q_o[:, :2]
    d_dot = v_f[:, :2] - v_o[:, :2]
    w, alpha = v_o[:, 2], a_o[:, 2]
    vel = np.stack([v_o[:, 0] - w * d[:, 1], v_o[:, 1] + w * d[:, 0], w], axis=1)
    acc = np.stack([a_o[:, 0] - alpha * d[:, 1] - w * d_dot[:, 1],
                    a_o[:, 1] + alpha * d[:, 0] + w * d_dot[:, 0], alpha], axis=1)
    return vel, acc


def trajectory_figure(plan):
    """Fig. 4.11: finger (blue) and object (red dashed) poses, velocities, accelerations."""
    plan.require_success()
    t = _times(plan)
    q_f, v_f, a_f = (_sample(plan.q_hand, t, k) for k in range(3))
    q_o = _sample(plan.q_object, t)
    v_p, a_p = contact_point_motion(plan, t)
    fig = new_figure(13.0, 8.0)
    names = ("x", "y", "theta")
    columns = (
        (q_f, q_o, "$q_f$", "$q_o$", ("m", "m", "rad")),
        (v_f, v_p, "$\\dot q_f$", "$G^T \\dot q_o$", ("m/s", "m/s", "rad/s")),
        (a_f, a_p, "$\\ddot q_f$", "$d(G^T \\dot q_o)/dt$", ("m/s$^2$", "m/s$^2$",
                                                               "rad/s$^2$")),
    )
    for col, (finger, obj, f_label, o_label, units) in enumerate(columns):
        for row in range(3):
            ax = fig.add_subplot(3, 3, 3 * row + col + 1)
            _shade_slide(ax, plan, label="planned sliding" if row == 0 else None)
            ax.plot(t, finger[:, row], color="tab:blue", lw=1.4, label=f"finger {f_label}")
            ax.plot(t, obj[:, row], color="tab:red", ls="--", lw=1.2, label=f"object {o_label}")
            ax.set_ylabel(f"{names[row]} [{units[row]}]")
            ax.grid(alpha=0.3)
            if row == 0:
                ax.legend(fontsize=7, loc="best")
            if row == 2:
                ax.set_xlabel("time [s]")
    fig.suptitle("Planned finger and object trajectories (Fig. 4.11); green: sliding phase",
                 fontsize=10)
    fig.tight_layout()
    return fig


def joint_figure(plan, *, limit_scale: float | None = None):
    """Fig. 4.12: WAM joints 1, 4, 6 against the Table 4.1 limits (green dashed).

    With ``limit_scale`` the planner's working limits (that fraction of Table 4.1) are
    drawn dotted as well.
    """
    plan.require_success()
    t = _times(plan)
    lim = plan.limits
    kinds = (
        ("position", "rad", lim.position_min, lim.position_max),
        ("velocity", "rad/s", lim.velocity_min, lim.velocity_max),
        ("acceleration", "rad/s$^2$", lim.acceleration_min, lim.acceleration_max),
    )
    fig = new_figure(12.0, 8.0)
    for row, (kind, unit, low, high) in enumerate(kinds):
        values = _sample(plan.joint_q, t, row)
        for col, joint in enumerate((1, 4, 6)):
            ax = fig.add_subplot(3, 3, 3 * row + col + 1)
            _shade_slide(ax, plan)
            ax.plot(t, values[:, col], color="tab:blue", lw=1.4)
            ax.axhline(low[col], color="green", ls="--", lw=1.0)
            ax.axhline(high[col], color="green", ls="--", lw=1.0,
                       label="Table 4.1" if kind != "position" else "mechanical stop")
            if limit_scale is not None and kind != "position":
                for level in (low[col], high[col]):
                    ax.axhline(limit_scale * level, color="0.5", ls=":", lw=0.9)
            peak = float(np.max(np.abs(values[:, col])))
            ax.set_title(f"joint {joint} {kind}: peak |.| {peak:.3g} {unit}", fontsize=8)
            ax.set_ylabel(f"{kind} [{unit}]", fontsize=8)
            ax.grid(alpha=0.3)
            if row == 2:
                ax.set_xlabel("time [s]")
            if col == 0:
                ax.legend(fontsize=7, loc="best")
    scale_note = "" if limit_scale is None else f"; dotted: {limit_scale:g} x Table 4.1"
    fig.suptitle("Planned WAM joint trajectories (Fig. 4.12); green dashed: limits"
                 + scale_note, fontsize=10)
    fig.tight_layout()
    return fig


def write_plan_figures(plan, out_dir, *, limit_scale: float | None = None) -> list[Path]:
    """Write Figs. 4.10-4.12 of ``plan`` into ``out_dir``; return the paths."""
    out_dir = Path(out_dir)
    return [
        save_figure(motion_figure(plan), out_dir / "fig4_10_motion.png"),
        save_figure(trajectory_figure(plan), out_dir / "fig4_11_trajectories.png"),
        save_figure(joint_figure(plan, limit_scale=limit_scale), out_dir / "fig4_12_joints.png"),
    ]


def iteration_figure(report):
    """Fig. 4.15: planned (dashed) and actual (solid) r_f^B(t) of each iteration, two views.

    "Actual" is the executor's ground truth when it has one, else its measurement.
    Triangles mark where each iteration starts, circles where it ends.
    """
    fig = new_figure(12.0, 5.5)
    views = ((25, -60), (10, 20))
    axes = [fig.add_subplot(1, 2, i + 1, projection="3d") for i in range(2)]
    goal = mm_deg_rows(report.r_goal)[0]
    for ax, (elev, azim) in zip(axes, views):
        for rec in report.records:
            if rec.plan is None or rec.execution is None:
                continue
            color = _ITERATION_COLORS[rec.index % len(_ITERATION_COLORS)]
            plan = rec.plan
            planned = mm_deg_rows(_sample(plan.r_f_B, _times(plan, 300)))
            ex = rec.execution
            actual = ex.r_f_B_true if ex.r_f_B_true is not None else ex.r_f_B_measured
            actual = mm_deg_rows(actual)
            actual[:, 2] = np.degrees(np.unwrap(np.radians(actual[:, 2])))
            ax.plot(*planned.T, ls="--", color=color, lw=1.0)
            ax.plot(*actual.T, color=color, lw=1.6, label=f"iteration {rec.index}")
            ax.scatter(*actual[0], marker="^", color=color, s=30)
            ax.scatter(*actual[-1], marker="o", color=color, s=30)
        ax.scatter(*goal, marker="*", color="black", s=80, label="goal")
        ax.view_init(elev=elev, azim=azim)
        ax.set_xlabel("x [mm]", fontsize=8)
        ax.set_ylabel("y [mm]", fontsize=8)
        ax.set_zlabel("theta [deg]", fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0].legend(fontsize=7, loc="upper left")
    fig.suptitle("Iterative planning and execution (Fig. 4.15): planned (dashed) and actual "
                 "(solid) $r_f^B(t)$ per iteration", fontsize=10)
    return fig


def _boxes(ax, groups, labels) -> None:
    """Thesis-style boxes: 25th-75th percentile, whiskers to the extremes, red mean."""
    data = [np.asarray(g, float) for g in groups]
    positions = np.arange(1, len(data) + 1)
    keep = [i for i, d in enumerate(data) if d.size]
    if not keep:
        return
    parts = ax.boxplot([data[i] for i in keep], positions=positions[keep], whis=(0, 100),
                       showmeans=True, meanline=True, patch_artist=True, widths=0.6,
                       medianprops=dict(linewidth=0), meanprops=dict(color="red", ls="-",
                                                                     lw=1.5))
    for i, box in zip(keep, parts["boxes"]):
        box.set_facecolor(_ITERATION_COLORS[i % len(_ITERATION_COLORS)])
        box.set_alpha(0.55)
    ax.set_xticks(positions)
    ax.set_xticklabels(labels, fontsize=8)
    ax.grid(alpha=0.3, axis="y")


def repeatability_figure(reports):
    """Fig. 4.17: per axis and iteration, the relative-position change and the error left.

    Top row: change r^B(after) - r^B(before) in iteration k; bottom row: error to the goal
    after iteration k (iteration "start" = the initial error). True poses when the
    executor knows them.
    """
    iterations = max((len(r.records) for r in reports), default=0)
    change = [[] for _ in range(iterations)]
    error = [[] for _ in range(iterations + 1)]
    for report in reports:
        if report.records:
            error[0].append(mm_deg_rows(report.records[0].error_before(report.r_goal))[0])
        for rec in report.records:
            after = rec.error_after(report.r_goal)
            if after is None:
                continue
            before = rec.error_before(report.r_goal)
            delta = after - before
            delta[2] = wrap_angle(delta[2])
            change[rec.index].append(mm_deg_rows(delta)[0])
            error[rec.index + 1].append(mm_deg_rows(after)[0])
    fig = new_figure(12.0, 7.0)
    axis_names = ("x [mm]", "y [mm]", "theta [deg]")
    for col in range(3):
        ax = fig.add_subplot(2, 3, col + 1)
        _boxes(ax, [[row[col] for row in g] for g in change],
               [f"iter {k}" for k in range(iterations)])
        ax.set_title(f"relative-position change, {axis_names[col]}", fontsize=9)
        ax = fig.add_subplot(2, 3, col + 4)
        _boxes(ax, [[row[col] for row in g] for g in error],
               ["start"] + [f"after {k}" for k in range(iterations)])
        ax.axhline(0.0, color="black", lw=0.8)
        ax.set_title(f"error to the goal, {axis_names[col]}", fontsize=9)
    fig.suptitle(f"{len(reports)} trials (Fig. 4.17): boxes 25th-75th percentile, whiskers to "
                 "the extremes, red line the mean", fontsize=10)
    fig.tight_layout()
    return fig


def planning_time_figure(reports):
    """Fig. 4.18: planning time per iteration over the trials."""
    iterations = max((len(r.records) for r in reports), default=0)
    times = [[] for _ in range(iterations)]
    for report in reports:
        for rec in report.records:
            times[rec.index].append(rec.planning_time)
    fig = new_figure(6.0, 4.5)
    ax = fig.add_subplot(1, 1, 1)
    _boxes(ax, times, [f"iteration {k}" for k in range(iterations)])
    ax.set_ylabel("planning time [s]")
    ax.set_title(f"Planning time of {len(reports)} trials (Fig. 4.18); red line: mean",
                 fontsize=9)
    fig.tight_layout()
    return fig
