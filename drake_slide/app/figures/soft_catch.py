"""Figure of ``drake-slide soft-catch``: the Fig. 3.6 analogue."""

from __future__ import annotations

import math

import numpy as np

from drake_slide.app.figures import new_figure
from hardware_sim.soft_catch.station import SoftCatchResult
from hardware_sim.soft_catch.systems import PLANNER_STATUS

__all__ = ["catch_figure"]


def catch_figure(result: SoftCatchResult):
    """Fig. 3.6 analogue: ball and end-point x, y, z vs time with the contact marked, and
    the palm tilt of the palming PD (a ``matplotlib.figure.Figure`` on the Agg canvas)."""
    s = result.series
    fig = new_figure(8.0, 9.0)
    axes = fig.subplots(4, 1, sharex=True)
    estimate = s["estimate"][1:4]
    marks = ((result.detect_time, ":", "free flight detected"),
             (result.commit_time, "--", "catch committed"),
             (result.contact_time, "-", "first contact"))
    for i, (ax, name) in enumerate(zip(axes[:3], "xyz")):
        ax.plot(s["t"], s["ball_p"][:, i], color="tab:red", lw=1.5, label="ball (truth)")
        ax.plot(s["estimate_t"], estimate[i], color="tab:orange", lw=0.8, ls=":",
                label="ball (CAF estimate)")
        ax.plot(s["t"], s["end_p"][:, i], color="tab:blue", lw=1.5, label="end-point (actual)")
        ax.plot(s["reference_t"], s["reference_end_p"][:, i], color="tab:cyan", lw=0.8,
                ls="--", label="end-point (reference)")
        for t_mark, style, label in marks:
            if math.isfinite(t_mark):
                ax.axvline(t_mark, color="k", ls=style, lw=0.8, label=label if i == 0 else None)
        ax.set_ylabel(f"{name} [m]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=7, ncol=2)
    tilt = s["status"][PLANNER_STATUS["tilt"]]
    axes[3].plot(s["status_t"], np.degrees(tilt[0]), label="tilt about x (command)")
    axes[3].plot(s["status_t"], np.degrees(tilt[1]), label="tilt about y (command)")
    axes[3].plot(s["t"], s["tilt"][:, 2], color="k", lw=0.8, label="palm tilt from level")
    axes[3].set_ylabel("palm tilt [deg]")
    axes[3].set_xlabel("time [s]")
    axes[3].legend(loc="best", fontsize=7)
    axes[3].grid(True, alpha=0.3)
    verdict = "caught" if result.success else "failed"
    fig.suptitle(f"Soft catch ({verdict}): ball {result.ball_speed_at_contact:.2f} m/s, "
                 f"relative to the palm {result.relative_speed_at_contact:.3f} m/s at the "
                 "first contact", fontsize=10)
    fig.tight_layout()
    return fig
