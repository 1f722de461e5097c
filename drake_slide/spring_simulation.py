"""Quasistatic forward simulation of spring fingers on the extruded object (Sec. 5.7).

Given the hand trajectory (translation only, R_h = I, so the anchors are
``p_ai = p_h + p_0i^H``: the programmed rest points fixed in H), integrate the two
fingertip contact heights y_fi^B on the stationary object with the forward mechanics of
Sec. 5.3:

* *sticking* while the spring force is strictly inside the friction cone
  (Eq. 5.9: y is constant);
* the contact starts *sliding* when the force reaches the cone boundary (the crossing is
  located inside the step by regula falsi on |f_t| - mu f_N at fixed y);
* while sliding, ``y_dot = lambda f_t,y`` with lambda from Eqs. (5.18)-(5.22)
  (:func:`drake_slide.spring_contact.planar_sliding_rate`), integrated with RK4;
* the contact sticks again when lambda <= 0 (the anchor motion moves the force back
  into the cone).

Sliding keeps the force on the boundary only up to the integration error; the residual
|f_t| - mu f_N is returned so that callers and tests can check Eq. (5.13) along a slide.

If the initial force is outside the cone (an optimiser's trial parameters can do this)
the contact first slips, at t_0, to the height where the force is on the boundary
(bisection); ``projected_initial`` reports it.

Everything is batched over a leading parameter axis P (identification runs the nominal
and the finite-difference parameter sets in one pass); the hand trajectory is shared.
The hand path between samples is a cubic Hermite curve when velocities are given, else
piecewise linear.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_slide.checks import as_float_array, check_positive, check_spd
from drake_slide.extruded_object import ExtrudedObject
from drake_slide.spring_contact import planar_sliding_rate

__all__ = ["PlanarContactSimulation", "simulate_planar_contacts"]


@dataclasses.dataclass
class PlanarContactSimulation:
    """Result of :func:`simulate_planar_contacts` (leading axis P: parameter sets)."""

    # Sample times [s] (N,).
    times: np.ndarray
    # Contact heights y_f1^B, y_f2^B at the sample times [m] (P, N, 2).
    heights: np.ndarray
    # True where the finger was sliding at the sample time (P, N, 2).
    sliding: np.ndarray
    # Cone residual |f_t| - mu f_N at the samples [N] (P, N, 2): < 0 sticking, ~0 sliding.
    cone_residual: np.ndarray
    # Contact normal force f_c . n [N] (P, N, 2).
    normal_force: np.ndarray
    # Contact forces on the object f_ci [N] (P, N, 2 fingers, 2 coordinates).
    forces: np.ndarray
    # Per parameter set and finger: the contact reached the end of its side (clamped).
    left_side: np.ndarray
    # ... the normal force became non-positive (contact would break; motion frozen).
    separated: np.ndarray
    # ... lambda_den >= 0 was met while sliding (unstable sliding, Sec. 5.3.4).
    unstable: np.ndarray
    # ... the initial force was outside the cone and the contact was moved onto it.
    projected_initial: np.ndarray

    def fingertips(self, obj: ExtrudedObject) -> np.ndarray:
        """Contact points p_fi^B at the samples (P, N, 2 fingers, 2 coordinates)."""
        points, _, _ = obj.contact_geometry(self.heights)
        return points

    @property
    def healthy(self) -> np.ndarray:
        """(P,) True where no finger separated, left its side or slid unstably."""
        bad = self.left_side | self.separated | self.unstable
        return ~np.any(bad, axis=-1)


class _Hand:
    """Hand position and velocity inside one sample interval, at per-element fractions."""

    def __init__(self, times, positions, velocities):
        self.t = times
        self.p = positions
        self.v = velocities

    def at(self, k: int, s: np.ndarray):
        """Hand position and velocity at t_k + s (t_k+1 - t_k); s has any shape."""
        dt = self.t[k + 1] - self.t[k]
        p0, p1 = self.p[k], self.p[k + 1]
        s = s[..., None]
        if self.v is None:
            pos = p0 + s * (p1 - p0)
            vel = np.broadcast_to((p1 - p0) / dt, pos.shape)
            return pos, vel
        v0, v1 = self.v[k] * dt, self.v[k + 1] * dt
        s2, s3 = s * s, s * s * s
        pos = ((2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * v0
               + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * v1)
        vel = ((6 * s2 - 6 * s) * p0 + (3 * s2 - 4 * s + 1) * v0
               + (-6 * s2 + 6 * s) * p1 + (3 * s2 - 2 * s) * v1) / dt
        return pos, vel


def _batch(name, value, tail: tuple, batch: int | None):
    arr = np.asarray(value, dtype=float)
    if arr.shape == tail:
        arr = arr[None]
    if arr.ndim != len(tail) + 1 or arr.shape[1:] != tail:
        raise ValueError(f"{name} has shape {arr.shape}, expected {tail} or (P,) + {tail}")
    if batch is not None and arr.shape[0] not in (1, batch):
        raise ValueError(f"{name} has batch size {arr.shape[0]}, expected 1 or {batch}")
    return arr


def simulate_planar_contacts(
    *,
    obj: ExtrudedObject,
    mu,
    stiffnesses,
    rest_points,
    times,
    hand_positions,
    initial_heights,
    hand_velocities=None,
    substeps: int = 1,
    validate: bool = True,
) -> PlanarContactSimulation:
    """Integrate the two contact heights for a hand trajectory, Eqs. (5.9)-(5.23).

    Arguments:
      obj: the object (its sides carry the contacts; B = W).
      mu: finger friction coefficient, scalar or (P,).
      stiffnesses: K_1^H, K_2^H stacked (2, 2, 2) or (P, 2, 2, 2) [N/m].
      rest_points: p_01^H, p_02^H stacked (2, 2) or (P, 2, 2) [m].
      times: (N,) strictly increasing [s]; hand_positions (N, 2) p_h [m];
        hand_velocities (N, 2) [m/s] or None (piecewise-linear hand path).
      initial_heights: y_f1, y_f2 at times[0], (2,) or (P, 2) [m].
      substeps: RK4 steps per sample interval.
      validate: check SPD stiffness, mu > 0 and initial contact (skip in inner loops).
    """
    t = as_float_array("times", times)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"times has shape {t.shape}, expected (N,) with N >= 2")
    steps = np.diff(t)
    if np.any(steps <= 0):
        row = int(np.argmax(steps <= 0)) + 1
        raise ValueError(f"times[{row}] = {t[row]!r} breaks 'strictly increasing times'")
    ph = as_float_array("hand_positions", hand_positions, (t.size, 2))
    vh = None if hand_velocities is None else as_float_array(
        "hand_velocities", hand_velocities, (t.size, 2))
    mu_arr = np.atleast_1d(np.asarray(mu, dtype=float))
    k_arr = _batch("stiffnesses", stiffnesses, (2, 2, 2), None)
    p0_arr = _batch("rest_points", rest_points, (2, 2), None)
    y0_arr = _batch("initial_heights", initial_heights, (2,), None)
    batch = max(mu_arr.shape[0], k_arr.shape[0], p0_arr.shape[0], y0_arr.shape[0])
    for name, arr in (("mu", mu_arr), ("stiffnesses", k_arr), ("rest_points", p0_arr),
                      ("initial_heights", y0_arr)):
        if arr.shape[0] not in (1, batch):
            raise ValueError(f"{name} has batch size {arr.shape[0]}, expected 1 or {batch}")
    mu_b = np.broadcast_to(mu_arr, (batch,)).copy()
    k_b = np.broadcast_to(k_arr, (batch, 2, 2, 2)).copy()
    p0_b = np.broadcast_to(p0_arr, (batch, 2, 2)).copy()
    y = np.broadcast_to(y0_arr, (batch, 2)).copy()
    if int(substeps) < 1:
        raise ValueError(f"substeps = {substeps!r} breaks 'substeps >= 1'")
    if validate:
        for m in mu_b:
            check_positive("mu", m)
        for p in range(batch):
            for i in range(2):
                check_spd(f"stiffnesses[{p}][{i}]", k_b[p, i])
        for i in (1, 2):
            obj.check_contact_height(i, y[:, i - 1])

    hand = _Hand(t, ph, vh)
    mu_e = mu_b[:, None]
    y_low, y_high = obj.min_contact_height, obj.side_height

    def evaluate(heights, k, s):
        pts, nrm, dn = obj.contact_geometry(heights)
        pos, vel = hand.at(k, s)
        return planar_sliding_rate(
            mu=mu_e, stiffness=k_b, fingertip=pts, anchor=pos + p0_b, anchor_velocity=vel,
            normal=nrm, normal_y_derivative=dn,
        )

    n_samples = t.size
    heights = np.empty((batch, n_samples, 2))
    sliding_out = np.zeros((batch, n_samples, 2), dtype=bool)
    residual_out = np.empty((batch, n_samples, 2))
    normal_out = np.empty((batch, n_samples, 2))
    forces_out = np.empty((batch, n_samples, 2, 2))
    left_side = np.zeros((batch, 2), dtype=bool)
    separated = np.zeros((batch, 2), dtype=bool)
    unstable = np.zeros((batch, 2), dtype=bool)

    # Initial state: force inside the cone -> sticking; on or outside -> project, slide.
    zero = np.zeros((batch, 2))
    lam, force, ns, f_t, lam_den, rho = evaluate(y, 0, zero)
    if validate and np.any(ns <= 0):
        p, i = np.argwhere(ns <= 0)[0]
        raise ValueError(
            f"initial_heights[{p}] = {y[p]} with the hand at {ph[0]} gives normal force "
            f"{ns[p, i]:.4g} N on finger {i + 1}, breaks 'f_N > 0': the anchor is beyond the "
            "rest point and the finger would break contact"
        )
    scale0 = np.maximum(np.linalg.norm(force, axis=-1), 1e-12)
    projected = rho > 1e-9 * scale0
    if np.any(projected):
        y = _project_onto_cone(evaluate, y, projected, f_t, y_low, y_high)
        lam, force, ns, f_t, lam_den, rho = evaluate(y, 0, zero)
    sliding = rho >= -1e-9 * scale0
    separated |= ns <= 0

    def record(index, force, ns, rho):
        heights[:, index] = y
        sliding_out[:, index] = sliding
        residual_out[:, index] = rho
        normal_out[:, index] = ns
        forces_out[:, index] = force

    record(0, force, ns, rho)
    fractions = np.linspace(0.0, 1.0, int(substeps) + 1)
    for k in range(n_samples - 1):
        dt = t[k + 1] - t[k]
        for j in range(int(substeps)):
            s_a, s_b = fractions[j], fractions[j + 1]
            start = np.full((batch, 2), s_a)
            end = np.full((batch, 2), s_b)
            sticking = ~sliding & ~separated
            if np.any(sticking):
                rho_a = evaluate(y, k, start)[5]
                rho_b = evaluate(y, k, end)[5]
                newly = sticking & (rho_b > 0)
                if np.any(newly):
                    start = np.where(newly, _crossing(evaluate, y, k, s_a, s_b, rho_a, rho_b),
                                     start)
                    sliding = sliding | newly
            active = sliding & ~separated
            if np.any(active):
                hs = np.where(active, (end - start) * dt, 0.0)
                y = _rk4(evaluate, y, k, start, end, hs, active)
                below, above = y < y_low, y > y_high
                left_side |= below | above
                y = np.clip(y, y_low, y_high)
        lam, force, ns, f_t, lam_den, rho = evaluate(y, k, np.ones((batch, 2)))
        separated |= ns <= 0
        unstable |= sliding & (lam_den >= 0)
        sliding = sliding & (lam > 0) & ~separated
        record(k + 1, force, ns, rho)

    return PlanarContactSimulation(
        times=t, heights=heights, sliding=sliding_out, cone_residual=residual_out,
        normal_force=normal_out, forces=forces_out, left_side=left_side,
        separated=separated, unstable=unstable, projected_initial=projected,
    )


def _rate(out, active):
    lam, _, ns, f_t, _, _ = out
    return np.where(active & (ns > 0), np.maximum(lam, 0.0) * f_t[..., 1], 0.0)


def _rk4(evaluate, y, k, start, end, hs, active):
    """One RK4 step of y_dot = lambda f_t,y from fraction ``start`` to ``end`` (per element)."""
    mid = 0.5 * (start + end)
    k1 = _rate(evaluate(y, k, start), active)
    k2 = _rate(evaluate(y + 0.5 * hs * k1, k, mid), active)
    k3 = _rate(evaluate(y + 0.5 * hs * k2, k, mid), active)
    k4 = _rate(evaluate(y + hs * k3, k, end), active)
    return y + hs * (k1 + 2 * k2 + 2 * k3 + k4) / 6.0


def _crossing(evaluate, y, k, s_a, s_b, rho_a, rho_b, iterations: int = 4):
    """Fraction in [s_a, s_b] where the sticking force reaches the cone (regula falsi)."""
    lo = np.full_like(rho_a, s_a)
    hi = np.full_like(rho_a, s_b)
    f_lo = np.minimum(rho_a, 0.0)
    f_hi = np.maximum(rho_b, 1e-300)
    s = lo
    for _ in range(iterations):
        s = lo - f_lo * (hi - lo) / (f_hi - f_lo)
        s = np.clip(s, lo, hi)
        f_s = evaluate(y, k, s)[5]
        right = f_s > 0
        hi = np.where(right, s, hi)
        f_hi = np.where(right, f_s, f_hi)
        lo = np.where(right, lo, s)
        f_lo = np.where(right, f_lo, f_s)
    return s


def _project_onto_cone(evaluate, y, mask, f_t, y_low, y_high, iterations: int = 50):
    """Move masked contacts along f_t until the force is on the cone boundary (bisection)."""
    direction = np.sign(f_t[..., 1])
    far = np.clip(y + direction * 0.2, y_low, y_high)
    lo, hi = y.copy(), far
    zero = np.zeros_like(y)
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        rho = evaluate(mid, 0, zero)[5]
        outside = rho > 0
        lo = np.where(outside, mid, lo)
        hi = np.where(outside, hi, mid)
    return np.where(mask, 0.5 * (lo + hi), y)
