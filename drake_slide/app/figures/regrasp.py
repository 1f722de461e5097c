"""Figures of the station experiments, after thesis Figs. 4.13-4.15, 4.17 and 4.18.

Built on ``matplotlib.figure.Figure`` with the Agg canvas (no pyplot state, no display)
and written atomically (temporary file + rename).

* :func:`relative_pose_figure` (Fig. 4.13): reference vs actual r_f^B(t) of one
  iteration, the planned sliding phase shaded;
* :func:`finger_tracking_figure` (Fig. 4.14): planned vs actual finger contact frame,
  mean absolute tracking error and standard deviation in the title;
* :func:`iterations_figure` (Fig. 4.15): planned and actual r_f^B per iteration in
  (x, y, theta) space, from two viewpoints (the measured curves are drawn faint: during
  the fast swing the vision delay makes them jump by several mm);
* :func:`trial_errors_figure` (Fig. 4.17) and :func:`planning_time_figure` (Fig. 4.18):
  box plots over trials per iteration (boxes 25th-75th percentile, red line the mean,
  whiskers to the extreme data points, as in the thesis).
"""

from __future__ import annotations

import math

import numpy as np

from drake_slide.app.figures import new_figure, save_figure

__all__ = [
    "feedback_comparison_figure",
    "finger_tracking_figure",
    "iterations_figure",
    "planning_time_figure",
    "relative_pose_figure",
    "save_figure",
    "trial_errors_figure",
]

_SCALE = np.array([1e3, 1e3, 180.0 / math.pi])
_LABELS = ("x [mm]", "y [mm]", r"$\theta$ [deg]")


def _near(angles, reference):
    """Angles moved by 2 pi multiples to be continuous and near ``reference`` [rad]."""
    a = np.unwrap(np.asarray(angles, float))
    return a - 2 * math.pi * np.round((a[0] - reference) / (2 * math.pi)) if a.size else a


def _sample(trajectory, t):
    return np.array([trajectory.value(float(ti))[:, 0] for ti in t]).reshape(-1, 3)


def _shade(ax, plan):
    t0, t1 = plan.sliding_interval
    ax.axvspan(t0, t1, color="tab:green", alpha=0.18, lw=0)


def relative_pose_figure(record, *, title: str = ""):
    """Fig. 4.13: reference (red dashed) vs measured (blue) and true (black) r_f^B(t)."""
    plan, e = record.plan, record.execution
    t_ref = np.linspace(0.0, plan.total_time, 400)
    ref = _sample(plan.r_f_B, t_ref)
    measured = np.array(e.r_f_B_measured, float).reshape(-1, 3)
    t_true = np.zeros(0) if e.trace is None else np.asarray(e.trace.t, float)
    true = np.zeros((0, 3)) if e.trace is None else np.asarray(e.trace.r_f_B, float)
    fig = new_figure(6.4, 6.6)
    axes = fig.subplots(3, 1, sharex=True)
    for i, ax in enumerate(axes):
        _shade(ax, plan)
        ax.plot(t_ref, ref[:, i] * _SCALE[i], "r--", lw=1.5, label="reference (plan)")
        if measured.size:
            ax.plot(e.t, measured[:, i] * _SCALE[i], color="tab:blue", lw=1.1,
                    label="actual (vision + CAF)")
        if true.size:
            ax.plot(t_true, true[:, i] * _SCALE[i], color="k", lw=0.7, alpha=0.7,
                    label="ground truth (simulation)")
        ax.axhline(float(plan.r_goal[i] * _SCALE[i]), color="0.6", lw=0.6, ls=":")
        ax.set_ylabel(_LABELS[i])
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="best")
    axes[-1].set_xlabel("time on the plan's clock [s] (shaded: planned sliding phase)")
    fig.suptitle(title or "Relative position r_f^B(t), one-shot plan (cf. thesis Fig. 4.13)",
                 fontsize=10)
    fig.tight_layout()
    return fig


def finger_tracking_figure(record, *, title: str = ""):
    """Fig. 4.14: planned (red dashed) vs actual (blue, encoders + FK) finger contact frame
    (left) and the tracking error actual - planned (right)."""
    plan, e = record.plan, record.execution
    t_ref = np.linspace(0.0, plan.total_time, 400)
    ref = _sample(plan.q_hand, t_ref)
    t = np.asarray(e.trace.t, float)
    actual = np.array(e.trace.q_hand, float).reshape(-1, 3)
    if actual.size:
        actual[:, 2] = _near(actual[:, 2], ref[0, 2])
    window = (t >= 0.0) & (t <= plan.total_time)
    planned_at = _sample(plan.q_hand, t[window])
    error = actual[window] - planned_at
    fig = new_figure(10.0, 6.6)
    axes = fig.subplots(3, 2, sharex=True)
    for i in range(3):
        ax, ax_e = axes[i]
        for a in (ax, ax_e):
            _shade(a, plan)
            a.grid(alpha=0.3)
        ax.plot(t_ref, ref[:, i] * _SCALE[i], "r--", lw=1.5, label="planned")
        ax.plot(t, actual[:, i] * _SCALE[i], color="tab:blue", lw=1.0, label="actual")
        ax.set_ylabel(_LABELS[i])
        ax_e.plot(t[window], error[:, i] * _SCALE[i], color="tab:blue", lw=0.9)
        ax_e.axhline(0.0, color="k", lw=0.6)
        ax_e.set_ylabel("error " + _LABELS[i])
    axes[0, 0].legend(fontsize=7, loc="best")
    axes[0, 0].set_title("finger contact frame in the world", fontsize=9)
    axes[0, 1].set_title("tracking error, actual - planned", fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("time on the plan's clock [s] (shaded: planned sliding phase)")
    mean = e.hand_tracking_mean_abs * _SCALE
    std = e.hand_tracking_std * _SCALE
    fig.suptitle(
        (title or "Finger contact frame tracking (cf. thesis Fig. 4.14)") +
        f"\nmean abs error [{mean[0]:.2f} mm, {mean[1]:.2f} mm, {mean[2]:.3f} deg], "
        f"std [{std[0]:.2f} mm, {std[1]:.2f} mm, {std[2]:.3f} deg]", fontsize=9)
    fig.tight_layout()
    return fig


def iterations_figure(records, *, title: str = ""):
    """Fig. 4.15: planned (dashed) and actual (solid: ground truth; faint: vision + CAF)
    r_f^B per iteration in (x, y, theta); triangles start, circles end; two viewpoints."""
    fig = new_figure(11.0, 5.2)
    views = ((22, -60), (8, 30))
    axes = [fig.add_subplot(1, 2, k + 1, projection="3d") for k in range(2)]
    colors = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")
    for ax, (elev, azim) in zip(axes, views):
        for k, record in enumerate(records):
            if record.plan is None or record.execution is None:
                continue
            color = colors[k % len(colors)]
            plan, e = record.plan, record.execution
            ref = _sample(plan.r_f_B, np.linspace(0.0, plan.total_time, 300)) * _SCALE
            ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], "--", color=color, lw=1.2)
            measured = np.array(e.r_f_B_measured, float).reshape(-1, 3) * _SCALE
            if measured.size:
                ax.plot(measured[:, 0], measured[:, 1], measured[:, 2], "-", color=color,
                        lw=0.5, alpha=0.3)
            true = (np.zeros((0, 3)) if e.trace is None
                    else np.asarray(e.trace.r_f_B, float) * _SCALE)
            actual = true if true.size else measured
            if actual.size:
                ax.plot(actual[:, 0], actual[:, 1], actual[:, 2], "-", color=color, lw=1.6,
                        label=f"iteration {record.index}")
                ax.scatter(*actual[0], marker="^", color=color, s=30)
                ax.scatter(*actual[-1], marker="o", color=color, s=30)
        goal = records[0].plan.r_goal * _SCALE if records and records[0].plan else None
        if goal is not None:
            ax.scatter(*goal, marker="*", color="k", s=60, label="goal")
        ax.set_xlabel("x [mm]", fontsize=8)
        ax.set_ylabel("y [mm]", fontsize=8)
        ax.set_zlabel(r"$\theta$ [deg]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.view_init(elev=elev, azim=azim)
    axes[0].legend(fontsize=7, loc="upper left")
    fig.suptitle(title or "Iterative planning and execution: planned (dashed) and actual "
                          "r_f^B (solid: ground truth, faint: vision + CAF; cf. thesis "
                          "Fig. 4.15)", fontsize=10)
    fig.tight_layout()
    return fig


def _boxes(ax, groups, labels, colors):
    data = [np.asarray(g, float) for g in groups]
    keep = [i for i, g in enumerate(data) if g.size]
    if not keep:
        return
    parts = ax.boxplot([data[i] for i in keep], positions=[i + 1 for i in keep],
                       whis=(0, 100), showmeans=True, meanline=True, patch_artist=True,
                       medianprops={"linewidth": 0}, meanprops={"color": "red", "ls": "-",
                                                               "lw": 1.5})
    for patch, i in zip(parts["boxes"], keep):
        patch.set_facecolor(colors[i % len(colors)])
        patch.set_alpha(0.5)
    ax.set_xticks(range(1, len(labels) + 1))
    ax.set_xticklabels(labels, fontsize=8)
    ax.grid(alpha=0.3, axis="y")


_ITER_COLORS = ("0.8", "tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")


def trial_errors_figure(errors, *, title: str = ""):
    """Fig. 4.17: box plots per axis of the relative-pose error to the goal, at the start
    and after each iteration. ``errors`` (trials, iterations + 1, 3) [mm, mm, deg] with
    NaN for iterations that did not run."""
    errors = np.asarray(errors, float)
    n_groups = errors.shape[1]
    labels = ["start"] + [f"after {k}" for k in range(n_groups - 1)]
    fig = new_figure(10.0, 3.8)
    axes = fig.subplots(1, 3)
    for i, ax in enumerate(axes):
        groups = [errors[:, g, i][np.isfinite(errors[:, g, i])] for g in range(n_groups)]
        _boxes(ax, groups, labels, _ITER_COLORS)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_title(("x error [mm]", "y error [mm]", r"$\theta$ error [deg]")[i], fontsize=9)
    fig.suptitle(title or f"Relative-pose error to the goal over {errors.shape[0]} trials "
                          "(red: mean; cf. thesis Fig. 4.17)", fontsize=10)
    fig.tight_layout()
    return fig


def planning_time_figure(times, *, title: str = ""):
    """Fig. 4.18: planning time per iteration over trials; ``times`` (trials, iterations)
    [s] with NaN for iterations that did not run."""
    times = np.asarray(times, float)
    labels = [f"iteration {k}" for k in range(times.shape[1])]
    fig = new_figure(5.2, 3.8)
    ax = fig.add_subplot(1, 1, 1)
    groups = [times[:, k][np.isfinite(times[:, k])] for k in range(times.shape[1])]
    _boxes(ax, groups, labels, _ITER_COLORS[1:])
    ax.set_ylabel("planning time [s]")
    fig.suptitle(title or f"Planning time over {times.shape[0]} trials (red: mean; cf. "
                          "thesis Fig. 4.18)", fontsize=10)
    fig.tight_layout()
    return fig


def feedback_comparison_figure(traces: dict, *, title: str = ""):
    """The first regrasp's r_f^B(t) with and without feedback during the slide (cf. thesis
    Fig. 4.13): ``traces`` maps a label (e.g. "open loop", "feedback") to a trace dict of
    :func:`hardware_sim.pinch.loop_comparison.run_case` (``first_trace``); the plan of
    the first trace is drawn red dashed, each run's ground truth solid."""
    fig = new_figure(6.4, 6.6)
    axes = fig.subplots(3, 1, sharex=True)
    colours = ("k", "tab:blue", "tab:orange", "tab:purple")
    first = next(iter(traces.values()))
    t0, t1 = first["sliding_interval"]
    for i, ax in enumerate(axes):
        ax.axvspan(t0, t1, color="tab:green", alpha=0.18, lw=0)
        planned = np.asarray(first["r_planned"], float)
        ax.plot(first["t"], planned[:, i] * _SCALE[i], "r--", lw=1.5, label="reference (plan)")
        for colour, (label, trace) in zip(colours, traces.items()):
            true = np.asarray(trace["r_true"], float)
            values = true[:, i] * _SCALE[i]
            if i == 2:
                values = _near(true[:, 2], planned[0, 2]) * _SCALE[2]
            ax.plot(trace["t"], values, color=colour, lw=1.0, label=f"{label} (ground truth)")
        ax.axhline(float(planned[-1, i] * _SCALE[i]), color="0.6", lw=0.6, ls=":")
        ax.set_ylabel(_LABELS[i])
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="best")
    axes[-1].set_xlabel("time on the plan's clock [s] (shaded: planned sliding phase)")
    fig.suptitle(title or "First regrasp r_f^B(t), with and without slide feedback",
                 fontsize=10)
    fig.tight_layout()
    return fig
