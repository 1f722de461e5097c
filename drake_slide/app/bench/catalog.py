"""Every benchmark module of ``drake-slide bench``, listed explicitly (no import magic).

A new benchmark module is added to :data:`MODULES`; a test checks that every module of
this package is listed.
"""

from __future__ import annotations

from drake_slide.app.bench import (
    caf,
    engine,
    feedback,
    mechanics,
    planner,
    spring,
    spring_station,
    station,
)
from drake_slide.app.bench.harness import collect

__all__ = ["MODULES", "registry"]

MODULES = (
    mechanics,  # limit surfaces, pinch model, analytic pinch simulator
    caf,  # constant acceleration filter
    feedback,  # slide feedback control tick (issue 14)
    planner,  # 15-variable dynamic regrasp program
    spring,  # FCmap and parameter identification (ch. 5)
    station,  # station real-time factor, main job wall time
    engine,  # trials on the local pool and on Dask: scaling, per-task overhead
    spring_station,  # Allegro spring station RTF, ch. 5 main job wall time
)


def registry() -> dict:
    """``{name: (description, func)}`` of every benchmark."""
    return collect(MODULES)
