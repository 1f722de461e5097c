"""Figures of a Monte-Carlo sweep (``drake-slide sweep``), from its ``summary.json`` data.

* :func:`cells_figure`: final error and success rate per cell -- error bars (mean +-
  std over the trials) against the field for a one-field grid, heat maps over the two
  fields for a two-field grid, one bar per cell otherwise;
* :func:`iteration_errors_figure`: the median error to the goal at the start and after
  each iteration, one line per cell (the sweep version of thesis Fig. 4.17).

Success: every position axis within 5 mm and the angle within 5 deg after the last
iteration (Sec. 4.7.3's "a few millimetres ... a few degrees").
"""

from __future__ import annotations

import numpy as np

from drake_slide.app.figures import new_figure, save_figure

__all__ = ["cells_figure", "iteration_errors_figure", "save_figure"]


def _value(stats, key="mean"):
    return np.nan if stats is None else stats[key]


def _label(cell: dict) -> str:
    return ", ".join(f"{k.split('.')[-1]}={v:g}" if isinstance(v, float) else
                     f"{k.split('.')[-1]}={v}" for k, v in cell.items()) or "base"


def _grid_axes(summary: dict):
    """The distinct values of each field, in sweep order."""
    axes = []
    for name in summary["fields"]:
        values = []
        for cell in summary["cells"]:
            if cell["fields"][name] not in values:
                values.append(cell["fields"][name])
        axes.append(values)
    return axes


def cells_figure(summary: dict, *, grid: bool = True):
    """Final error and success rate per cell (see the module notes)."""
    cells, fields = summary["cells"], summary["fields"]
    position = np.array([_value(c["final_position_error_mm"]) for c in cells])
    position_std = np.array([_value(c["final_position_error_mm"], "std") for c in cells])
    angle = np.array([_value(c["final_abs_angle_error_deg"]) for c in cells])
    angle_std = np.array([_value(c["final_abs_angle_error_deg"], "std") for c in cells])
    rate = np.array([np.nan if c["success_rate"] is None else c["success_rate"]
                     for c in cells])
    trials = [c["trials"] for c in cells]
    title = (f"{summary['trials']} trials in {len(cells)} cell(s); success: "
             f"{summary['criterion']}")
    if grid and len(fields) == 2:
        values = _grid_axes(summary)
        shape = (len(values[0]), len(values[1]))
        if len(cells) == shape[0] * shape[1]:
            fig = new_figure(11.0, 4.2)
            axes = fig.subplots(1, 2)
            for ax, data, what, cmap in (
                    (axes[0], rate, "success rate [-]", "viridis"),
                    (axes[1], np.array([_value(c["final_position_error_mm"], "median")
                                        for c in cells]),
                     "median final position error [mm]", "magma_r")):
                grid_data = data.reshape(shape)
                image = ax.imshow(grid_data, origin="lower", aspect="auto", cmap=cmap,
                                  vmin=0.0 if "rate" in what else None,
                                  vmax=1.0 if "rate" in what else None)
                for (i, j), v in np.ndenumerate(grid_data):
                    if np.isfinite(v):
                        ax.text(j, i, f"{v:.2f}" if "rate" in what else f"{v:.1f}",
                                ha="center", va="center", fontsize=7, color="w")
                ax.set_yticks(range(shape[0]), [f"{v:g}" for v in values[0]], fontsize=7)
                ax.set_xticks(range(shape[1]), [f"{v:g}" for v in values[1]], fontsize=7)
                ax.set_ylabel(fields[0], fontsize=8)
                ax.set_xlabel(fields[1], fontsize=8)
                ax.set_title(what, fontsize=9)
                fig.colorbar(image, ax=ax)
            fig.suptitle(title, fontsize=9)
            fig.tight_layout()
            return fig
    fig = new_figure(11.0, 3.8)
    axes = fig.subplots(1, 3)
    if grid and len(fields) == 1 and all(isinstance(c["fields"][fields[0]], int | float)
                                         for c in cells):
        x = np.array([c["fields"][fields[0]] for c in cells], float)
        xlabel = fields[0]
    else:
        x = np.arange(len(cells), dtype=float)
        xlabel = "cell"
        for ax in axes:
            ax.set_xticks(x, [_label(c["fields"]) for c in cells], rotation=60,
                          fontsize=6, ha="right")
    axes[0].errorbar(x, position, yerr=position_std, fmt="o-", capsize=3)
    axes[0].axhline(5.0, color="tab:red", ls="--", lw=0.8, label="5 mm")
    axes[0].set_ylabel("final position error |(x, y)| [mm]")
    axes[1].errorbar(x, angle, yerr=angle_std, fmt="o-", capsize=3, color="tab:orange")
    axes[1].axhline(5.0, color="tab:red", ls="--", lw=0.8, label="5 deg")
    axes[1].set_ylabel(r"final $|\theta|$ error [deg]")
    axes[2].plot(x, rate, "s-", color="tab:green")
    for xi, ri, n in zip(x, rate, trials):
        if np.isfinite(ri):
            axes[2].annotate(f"n={n}", (xi, ri), fontsize=6, textcoords="offset points",
                             xytext=(0, 4), ha="center")
    axes[2].set_ylim(-0.05, 1.1)
    axes[2].set_ylabel("success rate [-]")
    for ax in axes:
        ax.set_xlabel(xlabel, fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[1].legend(fontsize=7)
    fig.suptitle(title + " (mean +- std)", fontsize=9)
    fig.tight_layout()
    return fig


def iteration_errors_figure(summary: dict):
    """Median position and |angle| error to the goal per iteration, one line per cell."""
    fig = new_figure(10.0, 3.8)
    axes = fig.subplots(1, 2)
    for cell in summary["cells"]:
        rows = cell["per_iteration"]
        steps = np.arange(len(rows))
        for ax, key in zip(axes, ("position_error_mm", "abs_angle_error_deg")):
            median = np.array([_value(r[key], "median") for r in rows])
            low = np.array([_value(r[key], "min") for r in rows])
            high = np.array([_value(r[key], "max") for r in rows])
            line, = ax.plot(steps, median, "o-", lw=1.2, label=_label(cell["fields"]))
            ax.fill_between(steps, low, high, color=line.get_color(), alpha=0.08, lw=0)
    labels = ["start"] + [f"after regrasp {k + 1}" for k in range(
        len(summary["cells"][0]["per_iteration"]) - 1)]
    for ax, what in zip(axes, ("position error |(x, y)| [mm]", r"$|\theta|$ error [deg]")):
        ax.axhline(5.0, color="tab:red", ls="--", lw=0.8)
        ax.set_xticks(range(len(labels)), labels)
        ax.set_yscale("symlog", linthresh=1.0)  # linear below 1 (errors reach 0)
        ax.set_ylim(bottom=0.0)
        ax.set_ylabel(what)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=6, ncol=2)
    fig.suptitle("Error to the goal per iteration: median over the trials of each cell "
                 "(band: min-max; cf. thesis Fig. 4.17)", fontsize=9)
    fig.tight_layout()
    return fig
