"""The gauges of many wrenches against many grasp limit surfaces, in one Newton solve.

The dynamic regrasp program needs, at every evaluation, the gauge (Eq. 4.12's GLS as a
norm ball: gauge(f) = max{u . f : h(u) <= 1}, h(u) = sum_i sqrt(u^T B_i u)) of the
required wrench at the samples of both sticking phases (two surfaces) and at the
slip-onset nodes (one surface each). Every row carries its own surface, so all rows of
an evaluation (and all the heuristic guesses' rows) go through one call of
:func:`drake_slide.limit_surface.solve_gauge_rows`, the damped Newton solver that
:meth:`GraspLimitSurface.solve_gauge` uses for one surface. The derivative of the gauge
with respect to f is the maximising normal u* (envelope theorem).
"""

from __future__ import annotations

import numpy as np

from drake_slide.limit_surface import solve_gauge_rows

__all__ = ["GaugeRows"]


class GaugeRows:
    """Per-row surfaces: ``surfaces`` is a list of GraspLimitSurface, ``index`` (N,) the
    surface of each row. :meth:`solve` takes wrenches (N, 3) or (G, N, 3)."""

    def __init__(self, surfaces: list, index):
        self.index = np.asarray(index, dtype=int)
        n_contacts = {s.n_contacts for s in surfaces}
        if len(n_contacts) != 1:
            raise ValueError(f"surfaces have {sorted(n_contacts)} contacts; need one count")
        data = [s.gauge_data for s in surfaces]
        self._bs = np.stack([d[0] for d in data])[self.index]  # (N, n, 3, 3)
        self._scale = np.stack([d[1] for d in data])[self.index]  # (N, 3)
        self._bq_inv = np.stack([d[2] for d in data])[self.index]  # (N, 3, 3)

    def solve(self, f, *, tol: float = 1e-12, max_iterations: int = 50):
        """(gauge (..., N), normal (..., N, 3)) of wrenches f (..., N, 3)."""
        f = np.asarray(f, dtype=float)
        lead = f.shape[:-2]
        n_rows = self.index.size
        flat = f.reshape(-1, 3)
        reps = flat.shape[0] // n_rows
        bs = np.broadcast_to(self._bs, (reps,) + self._bs.shape).reshape((-1,) + self._bs.shape[1:])
        scale = np.tile(self._scale, (reps, 1))
        bq_inv = np.broadcast_to(self._bq_inv, (reps, n_rows, 3, 3)).reshape(-1, 3, 3)
        result = solve_gauge_rows(bs, scale, bq_inv, flat, tol=tol,
                                  max_iterations=max_iterations)
        return result.gauge.reshape(lead + (n_rows,)), result.normal.reshape(lead + (n_rows, 3))
