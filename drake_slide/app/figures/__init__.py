"""Every figure the commands write (matplotlib, Agg canvas, no global pyplot state).

One module per command family: :mod:`.pinch` (Figs. 4.10-4.12, 4.15, 4.17, 4.18),
:mod:`.regrasp` (the station's Figs. 4.13-4.15), :mod:`.spring` (Figs. 5.10-5.11),
:mod:`.limit_surface` (Figs. B.3, B.4, 4.7), :mod:`.one_dof` (Fig. 4.4 and the template's
profiles), :mod:`.soft_catch` (Fig. 3.6).
"""

from __future__ import annotations

from pathlib import Path

from drake_slide.atomic import atomic_path

__all__ = ["new_figure", "save_figure"]


def new_figure(width: float, height: float, **kwargs):
    """A matplotlib Figure of ``width`` x ``height`` inches on its own Agg canvas."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=110, **kwargs)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig, path) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically (temporary file, then rename)."""
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png")
    return Path(path)
