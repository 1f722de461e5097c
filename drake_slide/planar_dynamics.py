"""Planar sticking and sliding dynamics of a laminar object in an n-finger grasp (Sec. 4.4).

Poses are [x, y, theta] in the world plane W: q_o of the object CM frame B, q_fi of the
finger contact frames F_i. Relative poses are r_fi = q_fi - q_o (world axes) and r_fi^B
(body axes), related by r_fi = T(theta) r_fi^B (Eq. 4.18). Frictional wrenches are in
F_i+ / B+ (world-aligned axes at the finger centre / the CM).

All functions accept float arrays or AutoDiffXd object arrays.
"""

from __future__ import annotations

import numpy as np

from drake_slide.checks import is_autodiff_array
from drake_slide.dual import Dual, stack
from drake_slide.limit_surface import limit_surface_wrench, wrench_map
from drake_slide.params import PinchGraspParams

__all__ = [
    "relative_pose_body",
    "relative_to_world",
    "relative_velocity",
    "rotation_se2",
    "sliding_forward_dynamics",
    "sliding_inverse_dynamics",
    "sliding_object_acceleration",
    "sticking_object_motion",
    "sticking_wrench",
]


def _stack(items, axis=-1):
    """``numpy.stack`` after broadcasting the items to a common shape (Dual-aware)."""
    if any(isinstance(x, Dual) for x in items):
        n = next(x.n for x in items if isinstance(x, Dual))
        lifted = [x if isinstance(x, Dual) else Dual.constant(x, n) for x in items]
        shape = np.broadcast_shapes(*[x.shape for x in lifted])
        lifted = [x + Dual.constant(np.zeros(shape), n) for x in lifted]
        return stack(lifted, axis=axis)
    return np.stack(np.broadcast_arrays(*[np.asarray(x) for x in items]), axis=axis)


def rotation_se2(theta):
    """The matrix T(theta) of Eq. (4.18): rotates [x, y] by theta, leaves the angle."""
    c, s = np.cos(theta), np.sin(theta)
    dtype = object if is_autodiff_array(np.asarray(theta)) or hasattr(theta, "value") else float
    t = np.zeros(np.shape(theta) + (3, 3), dtype=dtype)
    if dtype is object:
        t[...] = 0.0
    t[..., 0, 0] = c
    t[..., 0, 1] = -s
    t[..., 1, 0] = s
    t[..., 1, 1] = c
    t[..., 2, 2] = 1.0
    return t


def relative_to_world(r_B, r_B_dot, r_B_ddot, theta, theta_dot, theta_ddot):
    """r_f, r_f_dot, r_f_ddot from body-frame relative motion, Eqs. (4.18-4.20).

    Shapes: r_B* (..., 3); theta* (...) are the object angle and its rates.
    """
    c, s = np.cos(theta), np.sin(theta)
    x, y = r_B[..., 0], r_B[..., 1]
    xd, yd = r_B_dot[..., 0], r_B_dot[..., 1]
    xdd, ydd = r_B_ddot[..., 0], r_B_ddot[..., 1]
    # T r, T' r, T'' r for the position part (T' = dT/dtheta).
    px, py = c * x - s * y, s * x + c * y
    dpx, dpy = -s * x - c * y, c * x - s * y  # dT/dtheta r
    vx, vy = c * xd - s * yd, s * xd + c * yd  # T r_dot
    dvx, dvy = -s * xd - c * yd, c * xd - s * yd  # dT/dtheta r_dot
    ax, ay = c * xdd - s * ydd, s * xdd + c * ydd  # T r_ddot
    r_f = _stack([px, py, r_B[..., 2]])
    r_f_dot = _stack([theta_dot * dpx + vx, theta_dot * dpy + vy, r_B_dot[..., 2]])
    # T_ddot r = (T'' thd^2 + T' thdd) r, with T'' r = -T r.
    r_f_ddot = _stack(
        [
            -theta_dot * theta_dot * px + theta_ddot * dpx + 2 * theta_dot * dvx + ax,
            -theta_dot * theta_dot * py + theta_ddot * dpy + 2 * theta_dot * dvy + ay,
            r_B_ddot[..., 2],
        ]
    )
    return r_f, r_f_dot, r_f_ddot


def relative_pose_body(q_o, q_f):
    """r_f^B = [R(-theta_o)(p_f - p_o), theta_f - theta_o], the inverse of Eq. (4.18)."""
    c, s = np.cos(q_o[..., 2]), np.sin(q_o[..., 2])
    dx, dy = q_f[..., 0] - q_o[..., 0], q_f[..., 1] - q_o[..., 1]
    return _stack([c * dx + s * dy, -s * dx + c * dy, q_f[..., 2] - q_o[..., 2]])


def relative_velocity(q_o_dot, q_f_dot, r_f):
    """Finger velocity relative to the object's material point under it, Eq. (4.14)."""
    gt_qo = _stack(
        [
            q_o_dot[..., 0] - r_f[..., 1] * q_o_dot[..., 2],
            q_o_dot[..., 1] + r_f[..., 0] * q_o_dot[..., 2],
            q_o_dot[..., 2],
        ]
    )
    return q_f_dot - gt_qo


def sticking_wrench(params: PinchGraspParams, q_o_ddot):
    """Total frictional wrench in B+ the fingers must supply, M q_o_ddot - g, Eq. (4.13)."""
    m, inertia = params.object_mass, params.object_inertia
    g = params.gravity_wrench
    return _stack(
        [
            m * q_o_ddot[..., 0] - g[0],
            m * q_o_ddot[..., 1] - g[1],
            inertia * q_o_ddot[..., 2] - g[2],
        ]
    )


def sticking_object_motion(q_f, q_f_dot, q_f_ddot, r_B):
    """Object pose, velocity and acceleration rigidly attached to a finger frame (Sec. 4.5.2).

    With a fixed relative pose r^B: theta_o = theta_f - theta_r, p_o = p_f - R(theta_o) p^B.
    """
    theta = q_f[..., 2] - r_B[..., 2]
    thd, thdd = q_f_dot[..., 2], q_f_ddot[..., 2]
    zero = 0.0 * r_B
    r_f, r_f_dot, r_f_ddot = relative_to_world(r_B, zero, zero, theta, thd, thdd)
    return q_f - r_f, q_f_dot - r_f_dot, q_f_ddot - r_f_ddot


def sliding_object_acceleration(params: PinchGraspParams, A, r_f, v):
    """Object acceleration M^-1 [sum_i G_i Gamma_i(v_i) + g], Eqs. (4.10, 4.16).

    ``A`` (n, 3, 3) in F_i+, ``r_f`` (n, 3) or (n, 2) relative positions, ``v`` (n, 3).
    """
    total = 0.0
    for i in range(len(A)):
        f_i = limit_surface_wrench(A[i], v[i])
        g_i = wrench_map(r_f[i])
        total = total + g_i @ f_i
    total = total + params.gravity_wrench
    return total / np.array([params.object_mass, params.object_mass, params.object_inertia])


def sliding_forward_dynamics(params: PinchGraspParams, A, q_o, q_o_dot, q_f, q_f_dot, q_f_ddot):
    """Relative finger accelerations r_f_ddot for given finger accelerations, Eq. (4.17).

    Finger arrays are (n, 3). Returns (r_f_ddot (n, 3), q_o_ddot (3,)).
    """
    r_f = q_f - q_o
    v = np.stack([relative_velocity(q_o_dot, q_f_dot[i], r_f[i]) for i in range(len(A))])
    q_o_ddot = sliding_object_acceleration(params, A, r_f, v)
    return q_f_ddot - q_o_ddot, q_o_ddot


def sliding_inverse_dynamics(params: PinchGraspParams, A, q_o, q_o_dot, r_B, r_B_dot, r_B_ddot,
                             *, slip_direction=None):
    """Finger accelerations that realise desired body-frame relative accelerations (Sec. 4.4.2).

    The friction depends only on the state (Eq. 4.17), so q_o_ddot follows from the
    current relative velocities, and Eq. (4.20) with theta_ddot = q_o_ddot[2] gives
    q_f_ddot = q_o_ddot + r_f_ddot. At the onset of slip (zero relative velocity) the
    friction acts along ``slip_direction`` (n, 3) in F+ (the 1-DOF rule of Sec. 4.1.2:
    slip starts along the desired relative acceleration); by default that is
    T(theta) r_B_ddot. Returns (q_f_ddot (n, 3), q_o_ddot (3,)).
    """
    theta, thd = q_o[2], q_o_dot[2]
    zero_acc = 0.0 * r_B_ddot
    r_f, r_f_dot, _ = relative_to_world(r_B, r_B_dot, zero_acc, theta, thd, 0.0 * thd)
    v = np.stack([relative_velocity(q_o_dot, q_o_dot + r_f_dot[i], r_f[i]) for i in range(len(A))])
    v_values = np.asarray(np.vectorize(lambda e: e.value() if hasattr(e, "value") else e,
                                       otypes=[float])(v)) if is_autodiff_array(v) else v
    for i in range(len(A)):
        if np.linalg.norm(v_values[i]) == 0.0:
            if slip_direction is not None:
                v[i] = slip_direction[i]
            else:
                c, s = np.cos(theta), np.sin(theta)
                v[i] = np.array(
                    [
                        c * r_B_ddot[i, 0] - s * r_B_ddot[i, 1],
                        s * r_B_ddot[i, 0] + c * r_B_ddot[i, 1],
                        r_B_ddot[i, 2],
                    ],
                    dtype=v.dtype,
                )
    q_o_ddot = sliding_object_acceleration(params, A, r_f, v)
    _, _, r_f_ddot = relative_to_world(r_B, r_B_dot, r_B_ddot, theta, thd, q_o_ddot[2])
    return q_o_ddot + r_f_ddot, q_o_ddot
