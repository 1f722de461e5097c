"""The finger spring compliance model of Sec. 5.1-5.2 (thesis ch. 5).

Each finger is a frictional point contact joined to an *anchor* by a linear spring of
stiffness K (Fig. 5.2). The force the finger applies to the object is
``f_c = -K (p_f - p_a - d_0)`` (Eq. 5.1), split into a normal part along the inward
contact normal and a tangential part (Eqs. 5.3-5.4).

Sec. 5.2 shows how a joint-torque-controlled finger realises such a spring: its
fingertip stiffness is ``K = -d(J^-T)/dtheta tau J^-1 - J^-T dtau/dtheta J^-1``
(Eq. 5.7). For the unit-length 2R finger with constant unit torques this is Eq. (5.8),
whose eigenvalues depend on theta_2 only and are both positive exactly for
0 < theta_2 < pi/2 (Fig. 5.4). The Allegro fingers of Sec. 5.7 are programmed springs:
joint torques ``tau_i = J_i^T K_i^H (p_0i^H - p_fi^H)`` (Eq. 5.37).

All functions are pure numpy and vectorise over leading batch dimensions where noted.
Vectors are 2-D (planar) or 3-D (spatial); units are SI.
"""

from __future__ import annotations

import numpy as np

from drake_slide.checks import as_float_array, check_positive, check_spd

__all__ = [
    "contact_force",
    "normal_tangential_split",
    "programmed_spring_force",
    "programmed_spring_torques",
    "torque_control_stiffness",
    "two_link_jacobian",
    "two_link_jacobian_derivatives",
    "two_link_stiffness",
    "two_link_stiffness_closed_form",
    "two_link_stiffness_eigenvalues",
]


def contact_force(*, stiffness, fingertip, anchor, rest_offset=None) -> np.ndarray:
    """Spring contact force on the object f_c = -K (p_f - p_a - d_0), Eq. (5.1).

    ``stiffness`` is (..., d, d) and must be symmetric positive definite (assumption 3
    of Sec. 5.1.1); ``fingertip``, ``anchor`` and ``rest_offset`` (d_0, default 0) are
    (..., d). Batched inputs are checked entry by entry only for shape.
    """
    k = np.asarray(stiffness, dtype=float)
    p_f = np.asarray(fingertip, dtype=float)
    p_a = np.asarray(anchor, dtype=float)
    d0 = np.zeros_like(p_f) if rest_offset is None else np.asarray(rest_offset, dtype=float)
    if k.ndim == 2:
        check_spd("stiffness", k)
    compression = p_f - p_a - d0
    return -np.einsum("...ij,...j->...i", k, compression)


def normal_tangential_split(*, force, normal) -> tuple[np.ndarray, np.ndarray]:
    """Normal and tangential parts f_N = (f . n) n and f_t = f - f_N, Eqs. (5.3)-(5.4).

    ``normal`` is the unit inward contact normal n-hat of Eq. (5.2), (..., d).
    """
    f = np.asarray(force, dtype=float)
    n = np.asarray(normal, dtype=float)
    norm = np.linalg.norm(n, axis=-1)
    if np.any(np.abs(norm - 1.0) > 1e-9):
        raise ValueError(f"normal has norm {norm} breaks '|n| = 1' (Eq. 5.2 uses unit normals)")
    f_n = np.sum(f * n, axis=-1, keepdims=True) * n
    return f_n, f - f_n


def torque_control_stiffness(
    *, jacobian, jacobian_inv_t_derivatives, torque, torque_derivative=None
) -> np.ndarray:
    """Fingertip stiffness of a torque-controlled finger, Eq. (5.7).

    ``K = -d(J^-T)/dtheta tau J^-1 - J^-T dtau/dtheta J^-1`` with
    ``jacobian_inv_t_derivatives[k] = d(J^-T)/dtheta_k`` (shape (n, n, n)) and
    ``torque_derivative = dtau/dtheta`` (n, n; default 0, open-loop torque control).
    """
    jac = as_float_array("jacobian", jacobian)
    n = jac.shape[0]
    if jac.shape != (n, n):
        raise ValueError(f"jacobian has shape {jac.shape}, expected a square (n, n) matrix")
    d_jinv_t = as_float_array("jacobian_inv_t_derivatives", jacobian_inv_t_derivatives, (n, n, n))
    tau = as_float_array("torque", torque, (n,))
    cond = np.linalg.cond(jac)
    if not np.isfinite(cond) or cond > 1e12:
        raise ValueError(f"jacobian has condition number {cond:.3g} breaks 'J invertible' (5.5)")
    jinv = np.linalg.inv(jac)
    # Column k of d(J^-T)/dtheta tau is d(J^-T)/dtheta_k tau.
    a = np.stack([d_jinv_t[k] @ tau for k in range(n)], axis=1)
    k_mat = -a @ jinv
    if torque_derivative is not None:
        dtau = as_float_array("torque_derivative", torque_derivative, (n, n))
        k_mat = k_mat - jinv.T @ dtau @ jinv
    return k_mat


def two_link_jacobian(theta1: float, theta2: float, *, link_lengths=(1.0, 1.0)) -> np.ndarray:
    """Jacobian J = dp_f/dtheta of the planar 2R finger of Fig. 5.3(b), Eq. (5.6)."""
    l1, l2 = (float(v) for v in link_lengths)
    s1, c1 = np.sin(theta1), np.cos(theta1)
    s12, c12 = np.sin(theta1 + theta2), np.cos(theta1 + theta2)
    return np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])


def two_link_jacobian_derivatives(
    theta1: float, theta2: float, *, link_lengths=(1.0, 1.0)
) -> np.ndarray:
    """dJ/dtheta_k of the 2R finger, stacked as (2, 2, 2) with index k first."""
    l1, l2 = (float(v) for v in link_lengths)
    s1, c1 = np.sin(theta1), np.cos(theta1)
    s12, c12 = np.sin(theta1 + theta2), np.cos(theta1 + theta2)
    d_theta2 = np.array([[-l2 * c12, -l2 * c12], [-l2 * s12, -l2 * s12]])
    d_theta1 = np.array([[-l1 * c1, 0.0], [-l1 * s1, 0.0]]) + d_theta2
    return np.stack([d_theta1, d_theta2])


def two_link_stiffness(
    theta1: float, theta2: float, *, link_lengths=(1.0, 1.0), torques=(1.0, 1.0)
) -> np.ndarray:
    """Stiffness of the 2R finger under constant joint torques by the general Eq. (5.7).

    Uses d(J^-T)/dtheta_k = -J^-T (dJ/dtheta_k)^T J^-T. With unit links and unit torques
    this equals the closed form of Eq. (5.8).
    """
    for name, value in (("link_lengths[0]", link_lengths[0]), ("link_lengths[1]",
                                                                 link_lengths[1])):
        check_positive(name, value)
    jac = two_link_jacobian(theta1, theta2, link_lengths=link_lengths)
    det = jac[0, 0] * jac[1, 1] - jac[0, 1] * jac[1, 0]
    if abs(det) < 1e-12:
        raise ValueError(
            f"theta2 = {theta2!r} breaks 'sin(theta2) != 0' (the 2R Jacobian is singular)"
        )
    jinv_t = np.linalg.inv(jac).T
    d_jac = two_link_jacobian_derivatives(theta1, theta2, link_lengths=link_lengths)
    d_jinv_t = np.stack([-jinv_t @ d_jac[k].T @ jinv_t for k in range(2)])
    return torque_control_stiffness(
        jacobian=jac, jacobian_inv_t_derivatives=d_jinv_t, torque=np.asarray(torques, float)
    )


def two_link_stiffness_closed_form(theta1, theta2) -> np.ndarray:
    """Closed-form K(theta) = [[k11, k12], [k21, k22]] of Eq. (5.8) (unit links and torques).

    Vectorised: returns (..., 2, 2) for broadcastable ``theta1``, ``theta2``.
    """
    t1 = np.asarray(theta1, dtype=float)
    t2 = np.asarray(theta2, dtype=float)
    csc3 = 1.0 / np.sin(t2) ** 3
    k11 = 0.25 * csc3 * (
        np.cos(2 * t1 - t2) + 2 * (np.cos(t2) + np.cos(2 * t1 + 2 * t2) + 1) + np.cos(2 * t1 + t2)
    )
    k12 = 0.25 * (
        np.sin(2 * t1 - t2) + 2 * np.sin(2 * t1 + 2 * t2) + np.sin(2 * t1 + t2)
    ) * csc3
    k22 = -0.25 * csc3 * (
        np.cos(2 * t1 - t2) - 2 * (np.cos(t2) - np.cos(2 * t1 + 2 * t2) + 1) + np.cos(2 * t1 + t2)
    )
    row1 = np.stack(np.broadcast_arrays(k11, k12), axis=-1)
    row2 = np.stack(np.broadcast_arrays(k12, k22), axis=-1)
    return np.stack([row1, row2], axis=-2)


def two_link_stiffness_eigenvalues(theta2) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (lambda_1, lambda_2) of the 2R stiffness, Eq. (5.8) (Fig. 5.4).

    Both depend on theta_2 only; both are positive exactly when 0 < theta_2 < pi/2.
    """
    t2 = np.asarray(theta2, dtype=float)
    csc3 = 1.0 / np.sin(t2) ** 3
    root = np.sqrt(np.maximum(1 + np.cos(3 * t2) + np.cos(t2) + np.cos(t2) ** 2, 0.0))
    lam1 = 0.5 * csc3 * (1 + np.cos(t2) - root)
    lam2 = 0.5 * csc3 * (1 + np.cos(t2) + root)
    return lam1, lam2


def programmed_spring_force(*, stiffness_H, rest_point_H, fingertip_H) -> np.ndarray:
    """Desired fingertip force K_i^H (p_0i^H - p_fi^H) of a programmed spring, Eq. (5.37)."""
    k = as_float_array("stiffness_H", stiffness_H)
    check_spd("stiffness_H", k)
    d = k.shape[0]
    p0 = as_float_array("rest_point_H", rest_point_H, (d,))
    pf = as_float_array("fingertip_H", fingertip_H, (d,))
    return k @ (p0 - pf)


def programmed_spring_torques(*, jacobian, stiffness_H, rest_point_H, fingertip_H) -> np.ndarray:
    """Reference joint torques tau_i = J_i^T K_i^H (p_0i^H - p_fi^H), Eq. (5.37).

    ``jacobian`` is the (d, n_joints) fingertip Jacobian in H (from joint encoders).
    """
    force = programmed_spring_force(
        stiffness_H=stiffness_H, rest_point_H=rest_point_H, fingertip_H=fingertip_H
    )
    jac = as_float_array("jacobian", jacobian)
    if jac.ndim != 2 or jac.shape[0] != force.shape[0]:
        raise ValueError(f"jacobian has shape {jac.shape}, expected ({force.shape[0]}, n_joints)")
    return jac.T @ force
