"""One Newton solve for the gauges of many wrenches against many grasp limit surfaces.

The dynamic regrasp program needs, at every evaluation, the gauge (Eq. 4.12's GLS as a
norm ball: gauge(f) = max{u . f : h(u) <= 1}, h(u) = sum_i sqrt(u^T B_i u)) of the
required wrench at the samples of both sticking phases (two surfaces) and at the
slip-onset nodes (one surface each). :meth:`GraspLimitSurface.solve_gauge` solves one
surface's rows at a time; here every row carries its own surface, so all rows of an
evaluation (and all the heuristic guesses' rows) go through one vectorised damped
Newton iteration on min{h(u) : u . f = 1} (1/gauge is its minimum), the same method
from the same quadratic-surrogate start. The derivative of the gauge with respect to f
is the maximising normal u* (envelope theorem).
"""

from __future__ import annotations

import numpy as np

from drake_slide.limit_surface import GraspLimitSurface

__all__ = ["GaugeRows"]


class GaugeRows:
    """Per-row surfaces: ``surfaces`` is a list of GraspLimitSurface, ``index`` (N,) the
    surface of each row. :meth:`solve` takes wrenches (N, 3) or (G, N, 3)."""

    def __init__(self, surfaces: list, index):
        self.index = np.asarray(index, dtype=int)
        n_contacts = {s.n_contacts for s in surfaces}
        if len(n_contacts) != 1:
            raise ValueError(f"surfaces have {sorted(n_contacts)} contacts; need one count")
        data = [_surface_data(s) for s in surfaces]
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
        gauge, normal = _solve(bs, scale, bq_inv, flat, tol, max_iterations)
        return gauge.reshape(lead + (n_rows,)), normal.reshape(lead + (n_rows, 3))


def _surface_data(gls: GraspLimitSurface):
    """Scaled support matrices, scale and surrogate inverse (as GraspLimitSurface builds)."""
    scale = np.sqrt(np.einsum("nii->i", gls.B))
    bs = gls.B / np.outer(scale, scale)[None]
    w, q = np.linalg.eigh(bs)
    root = np.einsum("nij,nj,nkj->ik", q, np.sqrt(np.maximum(w, 0.0)), q)
    return bs, scale, np.linalg.inv(root @ root)


def _solve(bs, scale, bq_inv, f, tol, max_iterations):
    n = f.shape[0]
    gauge = np.zeros(n)
    normal = np.zeros((n, 3))
    nonzero = np.any(f != 0.0, axis=1)
    if not np.any(nonzero):
        return gauge, normal
    if not np.all(nonzero):
        g, u = _solve(bs[nonzero], scale[nonzero], bq_inv[nonzero], f[nonzero], tol,
                      max_iterations)
        gauge[nonzero], normal[nonzero] = g, u
        return gauge, normal
    fs = f / scale
    size = np.sqrt(np.sum(fs * fs, axis=1))
    fhat = fs / size[:, None]
    w0 = np.einsum("kij,kj->ki", bq_inv, fhat)
    u = w0 / np.sum(w0 * fhat, axis=1)[:, None]
    helper = np.where(np.abs(fhat[:, [0]]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    e1 = helper - np.sum(helper * fhat, axis=1)[:, None] * fhat
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    e2 = np.cross(fhat, e1)
    basis = np.stack([e1, e2], axis=2)  # (N, 3, 2)

    def h_only(b, uu):
        bu = np.einsum("knij,kj->kni", b, uu)
        return np.sum(np.sqrt(np.maximum(np.sum(bu * uu[:, None, :], axis=2), 1e-300)), 1)

    def h_grad_hess(b, uu):
        bu = np.einsum("knij,kj->kni", b, uu)
        s = np.sqrt(np.maximum(np.sum(bu * uu[:, None, :], axis=2), 1e-300))
        grad = np.sum(bu / s[:, :, None], axis=1)
        hess = np.einsum("kn,knij->kij", 1.0 / s, b) - np.einsum(
            "kni,knj->kij", bu, bu / (s**3)[:, :, None])
        return np.sum(s, axis=1), grad, hess

    h, grad, hess = h_grad_hess(bs, u)
    active = np.arange(n)
    for _ in range(max_iterations):
        pa = basis[active]
        g2 = np.einsum("nij,ni->nj", pa, grad)
        h2 = np.einsum("nia,nij,njb->nab", pa, hess, pa)
        # 2x2 solve in closed form.
        det = h2[:, 0, 0] * h2[:, 1, 1] - h2[:, 0, 1] * h2[:, 1, 0] + 1e-30
        step = -np.stack([h2[:, 1, 1] * g2[:, 0] - h2[:, 0, 1] * g2[:, 1],
                          -h2[:, 1, 0] * g2[:, 0] + h2[:, 0, 0] * g2[:, 1]], axis=1) / det[:, None]
        decrement = -np.sum(g2 * step, axis=1)
        done = decrement <= tol * np.maximum(h[active], 1e-300)
        if np.any(done):
            finished = active[done]
            u[finished] += np.einsum("nij,nj->ni", pa[done], step[done])
            h[finished] = h_only(bs[finished], u[finished])
        if np.all(done):
            break
        keep = ~done
        active, pa, step, decrement = active[keep], pa[keep], step[keep], decrement[keep]
        t = np.ones(active.size)
        trial = np.arange(active.size)
        for _ in range(30):
            rows = active[trial]
            u_try = u[rows] + np.einsum("nij,nj->ni", pa[trial], t[trial, None] * step[trial])
            bad = h_only(bs[rows], u_try) > h[rows] - 0.25 * t[trial] * decrement[trial]
            if not np.any(bad):
                break
            trial = trial[bad]
            t[trial] *= 0.5
        u[active] = u[active] + np.einsum("nij,nj->ni", pa, t[:, None] * step)
        h_a, grad, hess = h_grad_hess(bs[active], u[active])
        h[active] = h_a
    gauge = size / h
    normal = (u / h[:, None]) / scale
    return gauge, normal
