"""The dynamic regrasp program's rows and their Jacobian compiled with JAX (issue 11).

:meth:`planning.pinch.regrasp_program.RegraspProblem.program_rows` evaluates the rows
(Sec. 4.5: the gauges of Eqs. 4.12-4.13 in both sticking phases and at the slip onset,
the reach, the joint positions and the Table 4.1 rates) with the forward-mode duals of
:mod:`drake_slide.dual`: ~600 numpy calls per evaluation, ~4.5 ms of Python overhead for
a few hundred microseconds of arithmetic. This module writes the same rows once in
``jax.numpy`` and lets XLA compile the values and the Jacobian (``jax.jacfwd``) into one
call. It is the same formulation (same rows, same order, same bounds; the tests compare
values and Jacobians with the dual evaluation), so SNOPT sees the same program.

Problem data (the slide's wrench, the paths, the limit surfaces, the arm) are arguments,
not compile-time constants: one compilation serves every problem with the same sample
counts (first solve: 16 variables, robust solve: 17; the refine doubles the samples).

Why JAX and not our own code: the alternative was a hand-fused evaluator with
closed-form derivatives (the earlier ``Dual`` micro-optimisations gained nothing). JAX
is a well-kept library that differentiates and compiles the numpy-style code we already
have; the gauge's derivative keeps the envelope theorem (a custom JVP: d gauge = u* . d f)
rather than differentiating through the Newton iterations.
"""

from __future__ import annotations

import math

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)
# XLA's compilation of the rows and their Jacobian takes 5-10 s on 2 cores; the
# persistent cache keeps it across processes ($DRAKE_SLIDE_CACHE or ~/.cache/drake_slide,
# like the feasible problems), so later processes only trace (~1 s).
if not jax.config.jax_compilation_cache_dir:
    import os
    from pathlib import Path

    _CACHE = Path(os.environ.get("DRAKE_SLIDE_CACHE", Path.home() / ".cache" / "drake_slide"))
    jax.config.update("jax_compilation_cache_dir", str(_CACHE / "jax"))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)

import jax.numpy as jnp  # noqa: E402  (after the x64 switch)

__all__ = ["JaxRows", "gauge_rows"]


# -- the gauge (Eq. 4.12) ---------------------------------------------------------------
def _h_grad_hess(bs, u):
    bu = jnp.einsum("knij,kj->kni", bs, u)
    s = jnp.sqrt(jnp.maximum(jnp.sum(bu * u[:, None, :], axis=2), 1e-300))
    grad = jnp.sum(bu / s[:, :, None], axis=1)
    hess = jnp.einsum("kn,knij->kij", 1.0 / s, bs) - jnp.einsum(
        "kni,knj->kij", bu, bu / (s ** 3)[:, :, None])
    return jnp.sum(s, axis=1), grad, hess


def _h_only(bs, u):
    bu = jnp.einsum("knij,kj->kni", bs, u)
    return jnp.sum(jnp.sqrt(jnp.maximum(jnp.sum(bu * u[:, None, :], axis=2), 1e-300)), axis=1)


def _solve_gauges(f, bs, scale, bq_inv, tol=1e-12, max_iterations=50):
    """(gauge (N,), normal (N, 3)) of wrenches f (N, 3), each against its own surface:
    the damped Newton of :func:`drake_slide.limit_surface.solve_gauge_rows` (same start,
    step, Armijo rule and convergence test, converged rows frozen) as XLA loops."""
    fs = f / scale
    size = jnp.sqrt(jnp.sum(fs * fs, axis=1))
    zero = size == 0.0
    fhat = jnp.where(zero[:, None], jnp.array([1.0, 0.0, 0.0]), fs / jnp.where(
        zero, 1.0, size)[:, None])
    w0 = jnp.einsum("kij,kj->ki", bq_inv, fhat)
    u = w0 / jnp.sum(w0 * fhat, axis=1)[:, None]
    helper = jnp.where(jnp.abs(fhat[:, [0]]) < 0.9, jnp.array([[1.0, 0.0, 0.0]]),
                       jnp.array([[0.0, 1.0, 0.0]]))
    e1 = helper - jnp.sum(helper * fhat, axis=1)[:, None] * fhat
    e1 = e1 / jnp.linalg.norm(e1, axis=1)[:, None]
    e2 = jnp.cross(fhat, e1)
    basis = jnp.stack([e1, e2], axis=2)
    h, grad, hess = _h_grad_hess(bs, u)

    def newton(state):
        it, u, h, grad, hess, done = state
        g2 = jnp.einsum("nij,ni->nj", basis, grad)
        h2 = jnp.einsum("nia,nij,njb->nab", basis, hess, basis)
        det = h2[:, 0, 0] * h2[:, 1, 1] - h2[:, 0, 1] * h2[:, 1, 0] + 1e-30
        step = -jnp.stack([h2[:, 1, 1] * g2[:, 0] - h2[:, 0, 1] * g2[:, 1],
                           -h2[:, 1, 0] * g2[:, 0] + h2[:, 0, 0] * g2[:, 1]],
                          axis=1) / det[:, None]
        decrement = -jnp.sum(g2 * step, axis=1)
        converged = ~done & (decrement <= tol * jnp.maximum(h, 1e-300))
        move = jnp.einsum("nij,nj->ni", basis, step)
        # Converged rows take their last full Newton step and freeze.
        u = jnp.where(converged[:, None], u + move, u)
        active = ~done & ~converged

        def backtrack(ls):
            k, t, bad = ls
            t = jnp.where(bad, 0.5 * t, t)
            trial = u + t[:, None] * move
            bad = bad & (_h_only(bs, trial) > h - 0.25 * t * decrement)
            return k + 1, t, bad

        t0 = jnp.ones_like(h)
        bad0 = active & (_h_only(bs, u + move) > h - 0.25 * decrement)
        _, t, _ = jax.lax.while_loop(lambda ls: (ls[0] < 29) & jnp.any(ls[2]), backtrack,
                                     (0, t0, bad0))
        u = jnp.where(active[:, None], u + t[:, None] * move, u)
        h_new, grad_new, hess_new = _h_grad_hess(bs, u)
        h = jnp.where(active | converged, h_new, h)
        grad = jnp.where(active[:, None], grad_new, grad)
        hess = jnp.where(active[:, None, None], hess_new, hess)
        return it + 1, u, h, grad, hess, done | converged

    _, u, h, _, _, _ = jax.lax.while_loop(
        lambda s: (s[0] < max_iterations) & ~jnp.all(s[5]), newton,
        (0, u, h, grad, hess, zero))
    gauge = jnp.where(zero, 0.0, size / h)
    normal = jnp.where(zero[:, None], 0.0, (u / h[:, None]) / scale)
    return gauge, normal


@jax.custom_jvp
def gauge_rows(f, bs, scale, bq_inv):
    """Gauges of wrench rows f (N, 3) against per-row surfaces (Eq. 4.12 as a norm);
    derivative u* . d f (envelope theorem), as the dual evaluation has it."""
    return _solve_gauges(f, bs, scale, bq_inv)[0]


@gauge_rows.defjvp
def _gauge_rows_jvp(primals, tangents):
    f, bs, scale, bq_inv = primals
    gauge, normal = _solve_gauges(f, bs, scale, bq_inv)
    return gauge, jnp.sum(normal * tangents[0], axis=-1)


# -- the motion (Sec. 4.5) and the rows --------------------------------------------------
def _outer(w, v):
    return w[:, None] * v[None, :]


def _cubic(q0, v0, q1, v1, T, s):
    """Cubic Hermite segment at normalised times s (as ``_cubic_segment``)."""
    h00, h01 = 2 * s ** 3 - 3 * s ** 2 + 1, -2 * s ** 3 + 3 * s ** 2
    h10, h11 = s ** 3 - 2 * s ** 2 + s, s ** 3 - s ** 2
    d00, d01 = 6 * s ** 2 - 6 * s, -6 * s ** 2 + 6 * s
    d10, d11 = 3 * s ** 2 - 4 * s + 1, 3 * s ** 2 - 2 * s
    e00, e01, e10, e11 = 12 * s - 6, -12 * s + 6, 6 * s - 4, 6 * s - 2

    def combine(b00, b01, b10, b11):
        return _outer(b00, q0) + _outer(b01, q1), _outer(b10, v0) + _outer(b11, v1)

    p, v = combine(h00, h01, h10, h11)
    pd, vd = combine(d00, d01, d10, d11)
    pdd, vdd = combine(e00, e01, e10, e11)
    return p + v * T, pd / T + vd, pdd / (T * T) + vdd / T


def _attached(q_o, q_od, q_odd, r_B):
    c, sn = jnp.cos(q_o[:, 2]), jnp.sin(q_o[:, 2])
    px, py = c * r_B[0] - sn * r_B[1], sn * r_B[0] + c * r_B[1]
    dpx, dpy = -py, px
    w, a = q_od[:, 2], q_odd[:, 2]
    zero = 0.0 * w
    r_f = jnp.stack([px, py, zero + r_B[2]], axis=-1)
    r_fd = jnp.stack([w * dpx, w * dpy, zero], axis=-1)
    r_fdd = jnp.stack([a * dpx - w * w * px, a * dpy - w * w * py, zero], axis=-1)
    return q_o + r_f, q_od + r_fd, q_odd + r_fdd


def _wrench_body(q_o, q_odd, k):
    """M q_o_ddot - g in body axes (Eq. 4.13)."""
    fx = k["mass"] * q_odd[:, 0] - k["gravity"][0]
    fy = k["mass"] * q_odd[:, 1] - k["gravity"][1]
    fz = k["inertia"] * q_odd[:, 2] - k["gravity"][2]
    c, s = jnp.cos(q_o[:, 2]), jnp.sin(q_o[:, 2])
    return jnp.stack([c * fx + s * fy, -s * fx + c * fy, fz], axis=-1)


def _joint_motion(pose, pose_d, pose_dd, a):
    """Arm3R.joint_motion with clip=True (closed-form 3R inverse kinematics; the 2 pi
    branch shifts are constants, as in the dual evaluation)."""
    l1, l2, l3 = a["links"][0], a["links"][1], a["links"][2]
    phi = pose[:, 2] - a["finger"]
    wx = pose[:, 0] - l3 * jnp.cos(phi) - a["base"][0]
    wy = pose[:, 1] - l3 * jnp.sin(phi) - a["base"][1]
    c2 = (wx * wx + wy * wy - (l1 * l1 + l2 * l2)) / (2.0 * l1 * l2)
    c_lim = a["c_lim"]
    inside = (c2 > -c_lim) & (c2 < c_lim)
    c2c = jnp.where(inside, c2, jax.lax.stop_gradient(jnp.clip(c2, -c_lim, c_lim)))
    theta2 = a["elbow"] * jnp.arccos(c2c)
    theta1 = (jnp.arctan2(wy, wx) - jnp.arctan2(l2 * jnp.sin(theta2), l1 + l2 * jnp.cos(theta2))
              - a["base_angle"])
    off = a["offsets"]
    q1 = theta1 - off[0]
    q4 = theta2 - off[1]
    q6 = phi - a["base_angle"] - theta1 - theta2 - off[2]
    q1v, q6v = jax.lax.stop_gradient(q1), jax.lax.stop_gradient(q6)
    two_pi = 2 * np.pi
    shift1 = jnp.unwrap(q1v, axis=0) - q1v
    shift1 = shift1 - two_pi * jnp.round((q1v[0] + shift1[0]) / two_pi)
    shift6 = jnp.unwrap(q6v, axis=0) - q6v
    shift6 = shift6 - two_pi * jnp.round((q6v[0] + shift6[0]) / two_pi)
    q = jnp.stack([q1 + shift1, q4, q6 + shift6], axis=-1)
    phi1 = q[:, 0] + (a["base_angle"] + off[0])
    phi12 = phi1 + q[:, 1] + off[1]
    phi123 = phi12 + q[:, 2] + off[2]
    c1, s1 = jnp.cos(phi1), jnp.sin(phi1)
    c12, s12 = jnp.cos(phi12), jnp.sin(phi12)
    cf, sf = jnp.cos(phi123), jnp.sin(phi123)
    thd, thdd = pose_d[:, 2], pose_dd[:, 2]
    vwx = pose_d[:, 0] + l3 * sf * thd
    vwy = pose_d[:, 1] - l3 * cf * thd
    awx = pose_dd[:, 0] + l3 * (sf * thdd + cf * thd * thd)
    awy = pose_dd[:, 1] + l3 * (-cf * thdd + sf * thd * thd)
    j11, j12 = -l1 * s1 - l2 * s12, -l2 * s12
    j21, j22 = l1 * c1 + l2 * c12, l2 * c12
    det = j11 * j22 - j12 * j21
    qd1 = (j22 * vwx - j12 * vwy) / det
    qd4 = (-j21 * vwx + j11 * vwy) / det
    qd6 = thd - qd1 - qd4
    w12 = qd1 + qd4
    bx = -l1 * c1 * qd1 * qd1 - l2 * c12 * w12 * w12
    by = -l1 * s1 * qd1 * qd1 - l2 * s12 * w12 * w12
    rx, ry = awx - bx, awy - by
    qdd1 = (j22 * rx - j12 * ry) / det
    qdd4 = (-j21 * rx + j11 * ry) / det
    qdd6 = thdd - qdd1 - qdd4
    return c2, q, jnp.stack([qd1, qd4, qd6], axis=-1), jnp.stack([qdd1, qdd4, qdd6], axis=-1)


def _raw(z, k):
    """Gauges (both sticking phases' samples, then the onset nodes), the elbow cosine
    and the joint motion at all samples (RegraspProblem._raw) for z (15,)."""
    t1, t2, t3 = z[0], z[1], z[2]
    q0, q1, v1, q_end = z[3:6], z[6:9], z[9:12], z[12:15]
    s, tau = k["s_stick"], k["tau"]
    zero3 = 0.0 * q0
    # Phase 1 (sticking).
    qo1, qod1, qodd1 = _cubic(q0, zero3, q1, v1, t1, s)
    qf1, qfd1, qfdd1 = _attached(qo1, qod1, qodd1, k["r_init"])
    # Phase 2 (sliding): the object by quadrature of the known body-axes wrench.
    w = k["w_body"]
    theta = q1[2] + v1[2] * t2 * tau + t2 * t2 * k["wz2"]
    theta_d = v1[2] + t2 * k["wz1"]
    theta_dd = w[:, 2] / k["inertia"] + 0.0 * t2
    c, sn = jnp.cos(theta), jnp.sin(theta)
    ax = (c * w[:, 0] - sn * w[:, 1]) / k["mass"] + k["g_over_m"][0]
    ay = (sn * w[:, 0] + c * w[:, 1]) / k["mass"] + k["g_over_m"][1]
    acc = jnp.stack([ax, ay], axis=-1)
    int1 = k["S"] @ acc
    int2 = k["S"] @ int1
    ones = jnp.ones_like(tau)
    pos = _outer(ones, q1[0:2]) + _outer(tau, v1[0:2]) * t2 + int2 * (t2 * t2)
    vel = _outer(ones, v1[0:2]) + int1 * t2
    qo2 = jnp.concatenate([pos, theta[:, None]], axis=1)
    qod2 = jnp.concatenate([vel, theta_d[:, None]], axis=1)
    qodd2 = jnp.concatenate([acc, theta_dd[:, None]], axis=1)
    rel_d = k["r_B_d"] / t2
    rel_dd = k["r_B_dd"] / (t2 * t2)
    r_B = k["r_B"]
    cth, sth = jnp.cos(qo2[:, 2]), jnp.sin(qo2[:, 2])
    xB, yB = r_B[:, 0], r_B[:, 1]
    xd, yd = rel_d[:, 0], rel_d[:, 1]
    xdd, ydd = rel_dd[:, 0], rel_dd[:, 1]
    px, py = cth * xB - sth * yB, sth * xB + cth * yB
    dpx, dpy = -sth * xB - cth * yB, cth * xB - sth * yB
    vx, vy = cth * xd - sth * yd, sth * xd + cth * yd
    dvx, dvy = -sth * xd - cth * yd, cth * xd - sth * yd
    axr, ayr = cth * xdd - sth * ydd, sth * xdd + cth * ydd
    om, al = qod2[:, 2], qodd2[:, 2]
    r_f = jnp.stack([px, py, r_B[:, 2]], axis=-1)
    r_fd = jnp.stack([om * dpx + vx, om * dpy + vy, rel_d[:, 2]], axis=-1)
    r_fdd = jnp.stack([-om * om * px + al * dpx + 2 * om * dvx + axr,
                       -om * om * py + al * dpy + 2 * om * dvy + ayr, rel_dd[:, 2]], axis=-1)
    qf2, qfd2, qfdd2 = qo2 + r_f, qod2 + r_fd, qodd2 + r_fdd
    # Phase 3 (sticking) to rest at q_end.
    qo3, qod3, qodd3 = _cubic(qo2[-1], qod2[-1], q_end, zero3, t3, s)
    qf3, qfd3, qfdd3 = _attached(qo3, qod3, qodd3, k["r_goal"])
    # The onset nodes: the wrench sticking would need for the planned hand motion.
    idx = k["onset"]
    rB_on = r_B[idx]
    qf_on, qfdd_on = qf2[idx], qfdd2[idx]
    w_on = qfd2[idx][:, 2]
    th_on = qf_on[:, 2] - rB_on[:, 2]
    co, so = jnp.cos(th_on), jnp.sin(th_on)
    pxo, pyo = co * rB_on[:, 0] - so * rB_on[:, 1], so * rB_on[:, 0] + co * rB_on[:, 1]
    dpxo, dpyo = -pyo, pxo
    a_on = qfdd_on[:, 2]
    qdd_on = jnp.stack([qfdd_on[:, 0] - (a_on * dpxo - w_on * w_on * pxo),
                        qfdd_on[:, 1] - (a_on * dpyo - w_on * w_on * pyo), a_on], axis=-1)
    q_on = jnp.stack([qf_on[:, 0], qf_on[:, 1], th_on], axis=-1)
    wrenches = jnp.concatenate([_wrench_body(qo1, qodd1, k), _wrench_body(qo3, qodd3, k),
                                _wrench_body(q_on, qdd_on, k)])
    gauge = gauge_rows(wrenches, k["bs"], k["scale"], k["bq_inv"])
    pose = jnp.concatenate([qf1, qf2, qf3])
    pose_d = jnp.concatenate([qfd1, qfd2, qfd3])
    pose_dd = jnp.concatenate([qfdd1, qfdd2, qfdd3])
    return (gauge,) + _joint_motion(pose, pose_d, pose_dd, k["arm"])


def _rows(x, k):
    """The program rows (RegraspProblem.program_rows, CONSTRAINT_NAMES order, default
    linear rate rows) at x = [z (15), s, m] for the problem data k."""
    util, margin = x[15], x[16]
    gauge, c2, q, qd, qdd = _raw(x[:15], k)
    n_s = k["s_stick"].shape[0]
    keep = 1.0 - k["stick_margin"]
    lim = k["limits"]
    parts = [keep - gauge[:n_s], keep - gauge[n_s:2 * n_s], gauge[2 * n_s:] - (1.0 + margin),
             c2, q.reshape(-1)]
    for value, low, high in ((qd, lim["v_min"], lim["v_max"]),
                             (qdd, lim["a_min"], lim["a_max"])):
        upper = (high * util - value) / high
        lower = (value - low * util) / (-low)
        parts += [upper.reshape(-1), lower.reshape(-1)]
    return jnp.concatenate(parts)


@jax.jit
def _rows_and_jacobian(x, k):
    return _rows(x, k), jax.jacfwd(_rows)(x, k)


def _score(z, k):
    """RegraspProblem.violation: the utilisation of Table 4.1 plus 10 x the summed
    violations of the sticking, slip-onset, reach and joint-position constraints."""
    gauge, c2, q, qd, qdd = _raw(z, k)
    lim = k["limits"]
    util = jnp.max(jnp.concatenate([
        (qd / lim["v_max"]).ravel(), (qd / lim["v_min"]).ravel(),
        (qdd / lim["a_max"]).ravel(), (qdd / lim["a_min"]).ravel()]))
    n_s = k["s_stick"].shape[0]
    keep = 1.0 - k["stick_margin"]
    cmax = k["arm"]["c_lim"]
    pm = k["position_margin"]

    def over(v):
        return jnp.sum(jnp.maximum(0.0, -v))

    violation = (over(keep - gauge[:n_s]) + over(keep - gauge[n_s:2 * n_s])
                 + over(gauge[2 * n_s:] - (1.0 + k["slip_margin"]))
                 + over(cmax - c2) + over(c2 + cmax)
                 + over(q - (lim["q_min"] + pm)) + over((lim["q_max"] - pm) - q))
    return jnp.where(jnp.isfinite(util), util + 10.0 * violation, jnp.inf)


_scores = jax.jit(jax.vmap(_score, in_axes=(0, None)))


class JaxRows:
    """The compiled rows of one :class:`RegraspProblem` (default rate rows only)."""

    def __init__(self, problem):
        cfg, arm, p = problem.config, problem.arm, problem.params
        g = problem.gauge_rows
        lim = arm.limits
        def arr(v):
            return jnp.asarray(np.asarray(v, dtype=float))

        self.data = {
            "s_stick": arr(problem.s_stick), "tau": arr(problem.tau), "S": arr(problem.S),
            "w_body": arr(problem.w_body), "wz1": arr(problem.wz1), "wz2": arr(problem.wz2),
            "g_over_m": arr(problem.g_over_m), "mass": float(p.object_mass),
            "inertia": float(p.object_inertia), "gravity": arr(p.gravity_wrench),
            "r_init": arr(problem.r_init), "r_goal": arr(problem.r_goal),
            "r_B": arr(problem.r_B), "r_B_d": arr(problem.r_B_d),
            "r_B_dd": arr(problem.r_B_dd),
            "onset": jnp.asarray(np.asarray(problem.onset_nodes, dtype=int)),
            "bs": arr(g._bs), "scale": arr(g._scale), "bq_inv": arr(g._bq_inv),
            "stick_margin": float(cfg.stick_margin), "slip_margin": float(cfg.slip_margin),
            "position_margin": float(cfg.position_margin),
            "arm": {"links": arr(arm.link_lengths), "finger": float(arm.finger_frame_angle),
                    "base": arr(arm.base_xy), "base_angle": float(arm.base_angle),
                    "offsets": arr(arm.joint_offsets), "elbow": float(arm.elbow),
                    "c_lim": float(math.cos(arm.min_elbow_angle))},
            "limits": {"q_min": arr(lim.position_min), "q_max": arr(lim.position_max),
                       "v_min": arr(lim.velocity_min), "v_max": arr(lim.velocity_max),
                       "a_min": arr(lim.acceleration_min), "a_max": arr(lim.acceleration_max)},
        }

    def scores(self, candidates) -> np.ndarray:
        """:meth:`RegraspProblem.violation` of each candidate z (C, 15) in one call."""
        return np.asarray(_scores(jnp.asarray(np.asarray(candidates, float)), self.data))

    def rows_and_jacobian(self, x):
        """Rows (M,) and Jacobian (M, len(x)) at x = [z, s] or [z, s, m]. Both are
        evaluated as [z, s, m] (m = slip_margin for the first solve, which is what its
        rows use), so one compilation serves both solves."""
        x = np.asarray(x, float)
        n = x.shape[0]
        if n == 16:
            x = np.append(x, self.data["slip_margin"])
        elif n != 17:
            raise ValueError(f"x has {n} entries, expected 16 ([z, s]) or 17 ([z, s, m])")
        val, jac = _rows_and_jacobian(jnp.asarray(x), self.data)
        return np.asarray(val), np.asarray(jac)[:, :n]
