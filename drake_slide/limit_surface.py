"""Frictional limit surfaces of patch contacts and of grasps (Sec. 4.3).

A soft-finger limit surface (LS) is the ellipsoid f^T A f = 1 (Eq. 4.6) in the
wrench space f = [f_x, f_y, m_z] of a frame F+ at the contact centre with world-aligned
axes. A sliding velocity v (finger relative to object) produces the frictional wrench on
the LS whose normal is v (maximum work, Eq. 4.7), Gamma(v) = A^-1 v / sqrt(v^T A^-1 v)
(Eq. 4.10). Wrenches move between frames with G(r) (Eq. 4.11), and the grasp limit
surface (GLS) of n contacts is the boundary of the Minkowski sum of the mapped LSs
(Eq. 4.12).

The GLS has support function h(u) = sum_i sqrt(u^T B_i u), B_i = G_i A_i^-1 G_i^T;
its boundary point with outward normal u is grad h(u) = sum_i G_i Gamma_i(G_i^T u),
which is the total frictional wrench when the object slides with body twist u relative
to the hand. Membership uses the gauge (Minkowski functional)
gauge(f) = max{u . f : h(u) <= 1}: f is inside the GLS iff gauge(f) < 1.

Every function is vectorised over leading axes and accepts AutoDiffXd object arrays
(derivatives of the gauge come from the envelope theorem, so they are exact at the
Newton solution).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_slide.checks import check_finite, check_spd, is_autodiff_array

__all__ = [
    "GraspLimitSurface",
    "inverse_wrench_map",
    "is_sticking",
    "limit_surface_value",
    "limit_surface_wrench",
    "sliding_direction",
    "solve_gauge_rows",
    "wrench_map",
]


def _values(x):
    if not isinstance(x, np.ndarray) and hasattr(x, "value"):
        x = np.asarray(x, dtype=object)  # a scalar AutoDiffXd (e.g. a reduced (3,) input)
    if is_autodiff_array(x):
        return np.vectorize(lambda e: e.value() if hasattr(e, "value") else float(e),
                            otypes=[float])(x)
    return np.asarray(x, dtype=float)


def _inv3(a):
    """Inverse of (..., 3, 3) matrices by the adjugate (works on AutoDiffXd entries)."""
    if not is_autodiff_array(a):
        return np.linalg.inv(np.asarray(a, dtype=float))
    c = np.empty_like(a)
    for i in range(3):
        for j in range(3):
            r = [k for k in range(3) if k != i]
            s = [k for k in range(3) if k != j]
            minor = (a[..., r[0], s[0]] * a[..., r[1], s[1]]
                     - a[..., r[0], s[1]] * a[..., r[1], s[0]])
            c[..., j, i] = minor if (i + j) % 2 == 0 else -minor
    det = a[..., 0, 0] * c[..., 0, 0] + a[..., 0, 1] * c[..., 1, 0] + a[..., 0, 2] * c[..., 2, 0]
    return c / np.asarray(det)[..., None, None]


def _check_matrix(name, a):
    values = _values(a)
    if values.shape[-2:] != (3, 3):
        raise ValueError(f"{name} has shape {values.shape}, expected (3, 3) or (..., 3, 3)")
    for idx in np.ndindex(values.shape[:-2]):
        check_spd(name if not idx else f"{name}[{idx}]", values[idx])


def _check_vectors(name, x):
    values = _values(x)
    if values.shape[-1:] != (3,):
        raise ValueError(f"{name} has shape {values.shape}, expected (3,) or (N, 3)")
    check_finite(name, values)
    return values


def _matvec(m, v):
    """(..., 3, 3) @ (..., 3) -> (..., 3), broadcasting, object-dtype safe."""
    return np.einsum("...ij,...j->...i", m, v) if not (
        is_autodiff_array(m) or is_autodiff_array(v)
    ) else np.sum(m * v[..., None, :], axis=-1)


def limit_surface_value(A, f):
    """The quadratic form f^T A f of Eq. (4.6) (1 on the surface, < 1 inside)."""
    _check_matrix("A", A)
    _check_vectors("f", f)
    return np.sum(f * _matvec(A, f), axis=-1)


def limit_surface_wrench(A, v):
    """Frictional wrench on the limit surface for a sliding velocity v, Eq. (4.10).

    ``A`` is (3, 3) or (..., 3, 3) SPD, ``v`` is (3,) or (N, 3) = [v_x, v_y, omega] of the
    finger relative to the object in F+. A zero velocity has no unique wrench (any wrench
    inside the LS can act) and raises ``ValueError``.
    """
    _check_matrix("A", A)
    values = _check_vectors("v", v)
    binv = _inv3(A)
    if not (is_autodiff_array(binv) or is_autodiff_array(v)):
        # Float fast path; B = A^-1 is SPD, so v^T B v > 0 unless v = 0 (or underflows),
        # which the check below reports. For one A, w = B v is three broadcast
        # multiply-adds: a (N, 3) @ (3, 3) matmul goes through multithreaded BLAS, which
        # costs 10-50 ms on a busy 2-core machine instead of ~1 ms.
        if binv.ndim == 2:
            w = (values[..., 0:1] * binv[:, 0] + values[..., 1:2] * binv[:, 1]
                 + values[..., 2:3] * binv[:, 2])
        else:
            w = _matvec(binv, values)
        quad = np.einsum("...i,...i->...", values, w)
        if np.all(quad > 0.0) and np.all(np.isfinite(quad)):
            return w / np.sqrt(quad)[..., None]
        # Scale safety: v^T B v over- or underflows for huge or tiny velocities; the
        # wrench depends only on v's direction (Eq. 4.10 is homogeneous of degree 0),
        # so retry with each v divided by its largest entry.
        mag = np.max(np.abs(values), axis=-1, keepdims=True)
        if np.all(mag > 0.0):
            unit = values / mag
            w = _matvec(binv, unit) if binv.ndim != 2 else unit @ binv.T
            quad = np.einsum("...i,...i->...", unit, w)
            if np.all(quad > 0.0) and np.all(np.isfinite(quad)):
                return w / np.sqrt(quad)[..., None]
    norms = np.linalg.norm(np.atleast_2d(values), axis=-1)
    if np.any(norms == 0.0):
        row = int(np.argmin(norms))
        raise ValueError(
            f"v[{row}] = {np.atleast_2d(values)[row]} breaks 'v != 0': a sticking contact has "
            "no unique frictional wrench (use the sticking dynamics, Eq. 4.13)"
        )
    w = _matvec(binv, v)
    return w / np.asarray(np.sqrt(np.sum(v * w, axis=-1)))[..., None]


def sliding_direction(A, f):
    """Unit sliding velocity for a wrench on the limit surface (inverse of Eq. 4.10).

    By maximum work the velocity is along the surface normal 2 A f (Eq. 4.7). A wrench
    off the surface is first projected radially onto it, which leaves the normal
    direction unchanged.
    """
    _check_matrix("A", A)
    values = _check_vectors("f", f)
    if np.any(np.linalg.norm(np.atleast_2d(values), axis=-1) == 0.0):
        raise ValueError("f breaks 'f != 0': the zero wrench has no sliding direction")
    g = _matvec(A, f)
    return g / np.asarray(np.sqrt(np.sum(g * g, axis=-1)))[..., None]


def is_sticking(A, f) -> np.ndarray:
    """True where f^T A f < 1: the contact can resist f without sliding (Sec. 4.3.1)."""
    return _values(limit_surface_value(A, f)) < 1.0


def wrench_map(r):
    """The map G(r) from a wrench in F+ to B+ for a contact at r = [x, y(, theta)], Eq. (4.11)."""
    r = np.asarray(r) if not isinstance(r, np.ndarray) else r
    rv = _values(r)
    if rv.shape[-1] not in (2, 3):
        raise ValueError(f"r has shape {rv.shape}, expected (2,), (3,), (N, 2) or (N, 3)")
    check_finite("r", rv)
    x, y = r[..., 0], r[..., 1]
    dtype = object if is_autodiff_array(r) else float
    g = np.zeros(rv.shape[:-1] + (3, 3), dtype=dtype)
    if dtype is object:
        g[...] = 0.0
    g[..., 0, 0] = 1.0
    g[..., 1, 1] = 1.0
    g[..., 2, 2] = 1.0
    g[..., 2, 0] = -y
    g[..., 2, 1] = x
    return g


def inverse_wrench_map(r):
    """G(r)^-1 (maps a wrench in B+ to F+); G is unit lower triangular."""
    g = wrench_map(r)
    ginv = g.copy()
    ginv[..., 2, 0] = -g[..., 2, 0]
    ginv[..., 2, 1] = -g[..., 2, 1]
    return ginv


@dataclasses.dataclass
class GaugeResult:
    """Gauge of wrenches with respect to a GLS and the maximising normals."""

    # gauge(f) (N,); < 1 inside the GLS.
    gauge: np.ndarray
    # Unit-support normals u* with h(u*) = 1 (N, 3); the sliding twist direction.
    normal: np.ndarray
    # Newton iterations used.
    iterations: int


class GraspLimitSurface:
    """The grasp limit surface of n patch contacts, Eq. (4.12).

    Args:
        A: (n, 3, 3) limit-surface matrices of the contacts, each in its frame F_i+.
        r: (n, 2) contact positions relative to the object CM, world-aligned axes [m].
            Frames are world-aligned, so G_i = G(r_i) maps F_i+ wrenches to B+.
    """

    def __init__(self, A, r):
        a = np.asarray(A, dtype=float)
        r = np.asarray(r, dtype=float)
        if a.ndim == 2:
            a = a[None]
        if r.ndim == 1:
            r = r[None]
        if a.shape[1:] != (3, 3) or r.shape != (a.shape[0], 2):
            raise ValueError(
                f"A has shape {a.shape} and r has shape {r.shape}; expected (n, 3, 3) and (n, 2)"
            )
        _check_matrix("A", a)
        check_finite("r", r)
        self.A = a
        self.r = r
        self.G = wrench_map(r)
        ainv = np.linalg.inv(a)
        # Support matrices B_i = G_i A_i^-1 G_i^T.
        self.B = np.einsum("nij,njk,nlk->nil", self.G, ainv, self.G)
        # Scaling that makes the support function O(1) on every axis (conditioning).
        self.scale = np.sqrt(np.einsum("nii->i", self.B))
        self._Bs = self.B / np.outer(self.scale, self.scale)[None]
        # Quadratic surrogate sqrt(u^T Bq u) ~ h(u) with Bq = (sum_i Bs_i^1/2)^2 (exact for
        # one contact or proportional B_i): its minimiser on u . f = 1 starts Newton.
        w, q = np.linalg.eigh(self._Bs)
        root = np.einsum("nij,nj,nkj->ik", q, np.sqrt(np.maximum(w, 0.0)), q)
        self._Bq_inv = np.linalg.inv(root @ root)
        self._bsum_inv = np.linalg.inv(self._Bs.sum(axis=0))  # see gauge_upper_bound

    @property
    def n_contacts(self) -> int:
        return self.A.shape[0]

    # -- support function and boundary ------------------------------------------------
    def support(self, u):
        """Support function h(u) = sum_i sqrt(u^T B_i u) of the GLS (u in twist space)."""
        quad = np.einsum("...j,njk,...k->...n", u, self.B, u) if not is_autodiff_array(u) else (
            np.stack([np.sum(u * _matvec(b, u), axis=-1) for b in self.B], axis=-1)
        )
        return np.sum(np.sqrt(quad), axis=-1)

    def sliding_wrench(self, twist):
        """Total frictional wrench in B+ for a body twist of the hand relative to the object.

        Each contact slides with v_i = G_i^T twist (Eq. 4.14 for a rigid hand) and
        applies G_i Gamma_i(v_i) (Eqs. 4.10, 4.13); the sum is grad h(twist), the GLS
        boundary point with outward normal ``twist``.
        """
        values = _check_vectors("twist", twist)
        if np.any(np.linalg.norm(np.atleast_2d(values), axis=-1) == 0.0):
            raise ValueError("twist breaks 'twist != 0': a sticking grasp has no unique wrench")
        total = 0.0
        for b in self.B:
            w = _matvec(b, twist)
            total = total + w / np.asarray(np.sqrt(np.sum(twist * w, axis=-1)))[..., None]
        return total

    def boundary_points(self, n_points: int = 800) -> np.ndarray:
        """Points of the GLS boundary for plotting: grad h(u) over a Fibonacci sphere of u."""
        k = np.arange(n_points) + 0.5
        polar = np.arccos(1 - 2 * k / n_points)
        azimuth = np.pi * (1 + 5**0.5) * k
        unit = np.stack(
            [np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar), np.cos(polar)],
            axis=1,
        )
        return self.sliding_wrench(unit / self.scale)

    # -- membership --------------------------------------------------------------------
    def solve_gauge(self, f, *, tol: float = 1e-12, max_iterations: int = 50) -> GaugeResult:
        """Gauge of float wrenches f (N, 3) by Newton's method on min{h(u) : u . f = 1}
        (:func:`solve_gauge_rows` with this surface on every row)."""
        f = np.atleast_2d(np.asarray(f, dtype=float))
        n = f.shape[0]
        return solve_gauge_rows(np.broadcast_to(self._Bs, (n,) + self._Bs.shape),
                                np.broadcast_to(self.scale, (n, 3)),
                                np.broadcast_to(self._Bq_inv, (n, 3, 3)), f,
                                tol=tol, max_iterations=max_iterations)

    @property
    def gauge_data(self) -> tuple:
        """(scaled support matrices Bs (n, 3, 3), scale (3,), surrogate inverse (3, 3)):
        what :func:`solve_gauge_rows` takes for this surface."""
        return self._Bs, self.scale, self._Bq_inv

    def gauge(self, f):
        """gauge(f) = max{u . f : h(u) <= 1} for wrenches f (3,) or (N, 3) in B+.

        Less than 1 strictly inside the GLS (the grasp sticks), 1 on it. Works on
        AutoDiffXd object arrays: the derivative d gauge / d f is the maximising normal
        u* (envelope theorem), exact at the Newton solution.
        """
        values = _check_vectors("f", f)
        single = values.ndim == 1
        result = self.solve_gauge(values.reshape(-1, 3))
        if is_autodiff_array(f):
            fa = np.atleast_2d(f)
            out = np.sum(fa * result.normal, axis=1)
        else:
            out = result.gauge
        return out[0] if single else out

    def contains(self, f) -> np.ndarray:
        """True where the grasp can resist the wrench f without sliding (gauge < 1)."""
        return _values(self.gauge(f)) < 1.0

    def gauge_upper_bound(self, f) -> np.ndarray:
        """sqrt(f^T (sum_i B_i)^-1 f) >= gauge(f), cheap (no Newton), for float f (N, 3).

        By the triangle inequality h(u) = sum_i |B_i^1/2 u| >= |[B_i^1/2 u]_i| =
        sqrt(u^T (sum_i B_i) u), so the GLS contains the ellipsoid with that support
        function; the gauge of a set is at most that of a subset. Equal for one contact.
        A bound < 1 proves sticking without solving for the gauge.
        """
        f = np.atleast_2d(np.asarray(f, dtype=float)) / self.scale
        w = np.einsum("ij,nj->ni", self._bsum_inv, f)
        return np.sqrt(np.maximum(np.sum(f * w, axis=1), 0.0))


def solve_gauge_rows(bs, scale, bq_inv, f, *, tol: float = 1e-12,
                     max_iterations: int = 50) -> GaugeResult:
    """Gauges of float wrenches f (N, 3), each row against its own grasp limit surface,
    by damped Newton on min{h(u) : u . f = 1} (the minimum is 1/gauge(f)).

    Row k's surface is given in scaled coordinates (:attr:`GraspLimitSurface.gauge_data`):
    support matrices ``bs[k]`` (n, 3, 3), ``scale[k]`` (3,) and the inverse of the quadratic
    surrogate ``bq_inv[k]`` (3, 3) (broadcast views are fine). h is a norm, so its
    restriction to the plane u . f = 1 is smooth and strictly convex; Newton converges in
    a handful of iterations from the minimiser of the surrogate sqrt(u^T Bq u). Each row
    is solved for its unit direction (gauge(f) = |f| gauge(f/|f|)), so tiny wrenches
    converge like large ones; converged rows leave the active set. Zero rows get gauge 0
    and a zero normal. One solver for one surface (:meth:`GraspLimitSurface.solve_gauge`)
    and for the planner's rows of several surfaces
    (:class:`planning.pinch.gauge_batch.GaugeRows`).
    """
    f = np.atleast_2d(np.asarray(f, dtype=float))
    n = f.shape[0]
    gauge, normal = np.zeros(n), np.zeros((n, 3))
    nonzero = np.any(f != 0.0, axis=1)
    if not np.any(nonzero):
        # gauge(0) = 0 with no maximiser; solving such rows would stall the convergence
        # test below for max_iterations x 30 line-search steps.
        return GaugeResult(gauge=gauge, normal=normal, iterations=0)
    if not np.all(nonzero):
        sub = solve_gauge_rows(bs[nonzero], scale[nonzero], bq_inv[nonzero], f[nonzero],
                               tol=tol, max_iterations=max_iterations)
        gauge[nonzero], normal[nonzero] = sub.gauge, sub.normal
        return GaugeResult(gauge=gauge, normal=normal, iterations=sub.iterations)
    fs = f / scale  # scaled coordinates: u = u~/s, so u . f = u~ . (f/s)
    size = np.sqrt(np.sum(fs * fs, axis=1))
    fhat = fs / size[:, None]
    # Start at the minimiser of the quadratic surrogate on the plane u . fhat = 1.
    w0 = np.einsum("kij,kj->ki", bq_inv, fhat)  # not matmul (BLAS threads: see Gamma)
    u = w0 / np.sum(w0 * fhat, axis=1)[:, None]
    # Orthonormal basis P (N, 3, 2) of the plane orthogonal to fs.
    helper = np.where(np.abs(fhat[:, [0]]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    e1 = helper - np.sum(helper * fhat, axis=1)[:, None] * fhat
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    e2 = np.cross(fhat, e1)
    basis = np.stack([e1, e2], axis=2)

    def h_only(b, uu):
        bu = np.einsum("knij,kj->kni", b, uu)  # (N, n, 3)
        return np.sum(np.sqrt(np.maximum(np.sum(bu * uu[:, None, :], axis=2), 1e-300)), 1)

    def h_grad_hess(b, uu):
        bu = np.einsum("knij,kj->kni", b, uu)
        s = np.sqrt(np.maximum(np.sum(bu * uu[:, None, :], axis=2), 1e-300))  # (N, n)
        grad = np.sum(bu / s[:, :, None], axis=1)
        hess = np.einsum("kn,knij->kij", 1.0 / s, b) - np.einsum(
            "kni,knj->kij", bu, bu / (s**3)[:, :, None])
        return np.sum(s, axis=1), grad, hess

    h, grad, hess = h_grad_hess(bs, u)
    # Newton on the rows not yet converged (active set), Armijo backtracking on h only.
    active = np.arange(n)
    iterations = 0
    for iterations in range(1, max_iterations + 1):  # noqa: B007 (reported)
        pa = basis[active]
        g2 = np.einsum("nij,ni->nj", pa, grad)
        h2 = np.einsum("nia,nij,njb->nab", pa, hess, pa)
        # The 2 x 2 Newton system in closed form.
        det = h2[:, 0, 0] * h2[:, 1, 1] - h2[:, 0, 1] * h2[:, 1, 0] + 1e-30
        step = -np.stack([h2[:, 1, 1] * g2[:, 0] - h2[:, 0, 1] * g2[:, 1],
                          -h2[:, 1, 0] * g2[:, 0] + h2[:, 0, 0] * g2[:, 1]], axis=1) / det[:, None]
        decrement = -np.sum(g2 * step, axis=1)
        done = decrement <= tol * np.maximum(h[active], 1e-300)
        if np.any(done):
            # Converged rows take their last (full) Newton step: the decrement test
            # bounds the error of u* by ~sqrt(tol); one more step squares it.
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
    normal = (u / h[:, None]) / scale  # back to unscaled twist coordinates
    return GaugeResult(gauge=gauge, normal=normal, iterations=iterations)
