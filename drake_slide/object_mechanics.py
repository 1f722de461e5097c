"""Object mechanics and robustness, Sec. 5.4-5.5: external contacts and force balance.

The object touches a rigid, stationary environment at m point contacts fixed in B
(assumption 7). Their velocities must not break or penetrate the contacts (Eqs.
5.27-5.28). Each external friction cone is approximated by an n_c-sided pyramid
(n_c = 2 in the plane, n_c >= 3 in space; the pyramid's edges lie on the cone, so it is
inscribed and conservative). The edges' wrenches are the basis W-hat of the external
wrench cone WC_e, ``w_e = W-hat beta, beta >= 0`` (Eqs. 5.29-5.30), and force balance
reads ``w_c + w_e + w_g = 0`` (Eq. 5.32).

Wrenches are ``[p x f; f]`` (Eq. 5.31): 6-vectors in space and ``[tau_z, f_x, f_y]`` in
the plane (the thesis' ordering, torque first).

Robustness (Sec. 5.5): :func:`wrench_cone_faces` gives the inward unit normals of the
faces of WC_e (the rows of the thesis' perp-W-hat) and :func:`wrench_cone_distance` the
distance ``d = min_k (perp-W-hat w-hat_e)_k`` of the normalised required wrench to the
nearest face (the max-d program of Sec. 5.7.3.2 has this closed form for fixed
contacts). :func:`theorem3_bound` is Theorem 3's ``beta >= eps |W-hat^+ 1|`` and
:func:`worst_case_beta_bound` the exact worst case of Eq. (5.35) over the box
``|dw_c| <= eps``: ``beta_k >= eps sum_j |(W-hat^+)_kj|``. The thesis' scalar bound is
*not* sufficient in general: when a row of W-hat^+ has entries of both signs a box
corner can break it (a test shows one for W-hat = [e1, e2, e3, -(e1 + e2 + e3)]); the
row-wise bound is, for the particular correction ``d beta = -W-hat^+ dw_c`` of Eq.
(5.33). For the extruded object's table contacts the scalar bound happens to be the
larger (the torque rows dominate |W-hat^+ 1|), so there Theorem 3 is conservative.

:func:`in_wrench_cone_by_enumeration` is an independent brute-force membership test
(enumerating the basic solutions of ``W-hat beta = w``) used to check the LPs.
"""

from __future__ import annotations

import itertools

import numpy as np

from drake_slide.checks import as_float_array, check_positive
from drake_slide.spring_contact import skew

__all__ = [
    "contact_wrench",
    "external_contact_velocities",
    "external_velocity_constraint_matrix",
    "force_balance_residual",
    "friction_pyramid",
    "gravity_wrench",
    "in_wrench_cone_by_enumeration",
    "theorem3_bound",
    "worst_case_beta_bound",
    "wrench_basis",
    "wrench_cone_distance",
    "wrench_cone_faces",
]


def _perpendicular_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors completing a unit 3-D normal to a right-handed frame."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(normal, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(normal, u)


def friction_pyramid(*, normal, mu, n_c: int) -> np.ndarray:
    """Unit edge directions (n_c, d) of an n_c-sided friction pyramid, Eq. (5.29).

    Planar (d = 2): n_c must be 2, edges along n +- mu t. Spatial (d = 3): n_c >= 3 edges
    n + mu (cos phi_k u + sin phi_k v), phi_k = 2 pi k / n_c, on the cone (inscribed).
    """
    check_positive("mu", mu)
    n = as_float_array("normal", normal)
    if n.shape not in ((2,), (3,)):
        raise ValueError(f"normal has shape {n.shape}, expected (2,) or (3,)")
    norm = np.linalg.norm(n)
    if norm <= 0:
        raise ValueError(f"normal = {n} breaks '|n| > 0'")
    n = n / norm
    if n.shape == (2,):
        if n_c != 2:
            raise ValueError(f"n_c = {n_c!r} breaks 'n_c = 2' for a planar friction cone")
        t = np.array([-n[1], n[0]])
        edges = np.stack([n + mu * t, n - mu * t])
    else:
        if int(n_c) != n_c or n_c < 3:
            raise ValueError(f"n_c = {n_c!r} breaks 'integer n_c >= 3' for a spatial cone")
        u, v = _perpendicular_basis(n)
        phi = 2 * np.pi * np.arange(int(n_c)) / int(n_c)
        edges = n + mu * (np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * v)
    return edges / np.linalg.norm(edges, axis=1, keepdims=True)


def contact_wrench(*, point, force) -> np.ndarray:
    """Wrench [p x f; f] of a force applied at a point, Eq. (5.31) (planar: [tau_z, fx, fy]).

    Vectorised over leading dimensions: (..., 2) -> (..., 3), (..., 3) -> (..., 6).
    """
    p = np.asarray(point)
    f = np.asarray(force)
    if p.shape[-1] == 2:
        tau = p[..., 0] * f[..., 1] - p[..., 1] * f[..., 0]
        return np.concatenate([tau[..., None], f], axis=-1)
    if p.shape[-1] == 3:
        return np.concatenate([np.cross(p, f), f], axis=-1)
    raise ValueError(f"point has shape {p.shape}, expected (..., 2) or (..., 3)")


def wrench_basis(*, points, normals, mu, n_c: int) -> np.ndarray:
    """Basis W-hat = [w-hat_11, ..., w-hat_m n_c] of the external wrench cone, Eq. (5.30).

    ``points`` and ``normals`` (m, d) are the external contacts and their unit normals
    into the object, in the frame the wrenches are expressed in.
    """
    pts = as_float_array("points", points)
    nrm = as_float_array("normals", normals, pts.shape)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3) or pts.shape[0] < 1:
        raise ValueError(f"points has shape {pts.shape}, expected (m, 2) or (m, 3), m >= 1")
    columns = []
    for p, n in zip(pts, nrm):
        for edge in friction_pyramid(normal=n, mu=mu, n_c=n_c):
            columns.append(contact_wrench(point=p, force=edge))
    return np.array(columns).T


def gravity_wrench(*, weight, center_of_mass) -> np.ndarray:
    """Gravity wrench w_g of Eq. (5.32): force -weight along the vertical y (planar) or z."""
    check_positive("weight", weight)
    c = as_float_array("center_of_mass", center_of_mass)
    if c.shape == (2,):
        return contact_wrench(point=c, force=np.array([0.0, -weight]))
    if c.shape == (3,):
        return contact_wrench(point=c, force=np.array([0.0, 0.0, -weight]))
    raise ValueError(f"center_of_mass has shape {c.shape}, expected (2,) or (3,)")


def force_balance_residual(*, finger_wrench, external_wrench, gravity) -> np.ndarray:
    """Force-balance residual w_c + w_e + w_g of Eq. (5.32) (zero when balanced)."""
    return np.asarray(finger_wrench) + np.asarray(external_wrench) + np.asarray(gravity)


def external_contact_velocities(*, object_velocity, object_angular_velocity, object_rotation,
                                points_B, point_velocities_B=None) -> np.ndarray:
    """External contact velocities p_ej_dot = p_o_dot + [omega] R_o p_ej^B + R_o p_ej^B_dot,
    Eq. (5.27), for (m, d) contact points."""
    rot = as_float_array("object_rotation", object_rotation)
    d = rot.shape[0]
    pts = as_float_array("points_B", points_B)
    if pts.ndim != 2 or pts.shape[1] != d:
        raise ValueError(f"points_B has shape {pts.shape}, expected (m, {d})")
    v_o = as_float_array("object_velocity", object_velocity, (d,))
    rel = np.zeros_like(pts) if point_velocities_B is None else as_float_array(
        "point_velocities_B", point_velocities_B, pts.shape)
    w_hat = skew(object_angular_velocity)
    return v_o + pts @ (w_hat @ rot).T + rel @ rot.T


def external_velocity_constraint_matrix(*, object_rotation, points_B, normals) -> np.ndarray:
    """Matrix A with A [p_o_dot; omega] = [p_ej_dot . n_j]_j for contacts fixed in B,
    Eqs. (5.27)-(5.28); admissible object velocities satisfy A v = 0."""
    rot = as_float_array("object_rotation", object_rotation)
    d = rot.shape[0]
    pts = as_float_array("points_B", points_B)
    nrm = as_float_array("normals", normals, pts.shape)
    rows = []
    for p, n in zip(pts, nrm):
        r = rot @ p
        if d == 2:  # omega x r = omega * [-r_y, r_x]
            rows.append(np.concatenate([n, [n @ np.array([-r[1], r[0]])]]))
        else:  # n . (omega x r) = omega . (r x n)
            rows.append(np.concatenate([n, np.cross(r, n)]))
    return np.array(rows)


def wrench_cone_faces(basis, *, tol: float = 1e-10) -> np.ndarray:
    """Inward unit normals of the faces of cone(W-hat) (rows of perp-W-hat, Sec. 5.7.3.2).

    Each face is spanned by (dim - 1) independent generators with every generator on its
    inner side. Raises ``ValueError`` when W-hat is not full row rank (then the cone has
    no interior and no wrench uncertainty can be resisted, Theorem 3).
    """
    w = as_float_array("basis", basis)
    dim, count = w.shape
    if np.linalg.matrix_rank(w) < dim:
        raise ValueError(
            f"basis has rank {np.linalg.matrix_rank(w)} breaks 'full row rank {dim}' "
            "(Theorem 3 needs a full-rank W-hat)"
        )
    cols = w / np.linalg.norm(w, axis=0, keepdims=True)
    faces: list[np.ndarray] = []
    for subset in itertools.combinations(range(count), dim - 1):
        sub = cols[:, subset].T
        _, s, vt = np.linalg.svd(sub)
        if dim > 1 and s[-1] < 1e-9:
            continue
        normal = vt[-1]
        side = normal @ cols
        if np.all(side >= -tol):
            pass
        elif np.all(side <= tol):
            normal = -normal
        else:
            continue
        if not any(np.allclose(normal, f, atol=1e-9) for f in faces):
            faces.append(normal)
    return np.array(faces)


def wrench_cone_distance(*, wrench, face_normals) -> np.ndarray:
    """Distance d = min_k (perp-W-hat w-hat)_k of a normalised wrench to the faces of WC_e.

    The max-d program of Sec. 5.7.3.2 (max d s.t. perp-W-hat w-hat_e >= d) has this value;
    d < 0 means the wrench is outside the cone. Vectorised over leading dimensions.
    """
    w = np.asarray(wrench, dtype=float)
    norm = np.linalg.norm(w, axis=-1, keepdims=True)
    w_hat = w / np.where(norm > 0, norm, 1.0)
    return np.min(w_hat @ np.asarray(face_normals, dtype=float).T, axis=-1)


def in_wrench_cone_by_enumeration(basis, wrench, *, tol: float = 1e-9):
    """Brute-force test of W-hat beta = w, beta >= 0 by enumerating basic solutions.

    By Caratheodory's theorem a wrench in the cone is a non-negative combination of at
    most rank(W-hat) independent columns; every such column subset is tried. Returns
    ``(feasible, beta)`` (beta is a basic solution, or None). Independent of any LP
    solver; exponential in the column count (fine for the few columns of a planar grasp).
    """
    w = as_float_array("basis", basis)
    target = as_float_array("wrench", wrench, (w.shape[0],))
    scale = max(float(np.linalg.norm(target)), 1.0)
    rank = np.linalg.matrix_rank(w)
    if np.linalg.norm(target) <= tol * scale:
        return True, np.zeros(w.shape[1])
    for size in range(1, rank + 1):
        for subset in itertools.combinations(range(w.shape[1]), size):
            sub = w[:, subset]
            if np.linalg.matrix_rank(sub) < size:
                continue
            coef, *_ = np.linalg.lstsq(sub, target, rcond=None)
            if np.all(coef >= -tol) and np.linalg.norm(sub @ coef - target) <= tol * scale:
                beta = np.zeros(w.shape[1])
                beta[list(subset)] = np.maximum(coef, 0.0)
                return True, beta
    return False, None


def theorem3_bound(basis, *, eps) -> float:
    """Theorem 3's robustness threshold eps |W-hat^+ 1| (Eq. 5.36), W-hat^+ = W^T (W W^T)^-1."""
    check_positive("eps", eps)
    w = as_float_array("basis", basis)
    w_pinv = w.T @ np.linalg.inv(w @ w.T)
    return float(eps * np.linalg.norm(w_pinv @ np.ones(w.shape[0])))


def worst_case_beta_bound(basis, *, eps) -> np.ndarray:
    """Exact per-column bound of Eq. (5.35) over |dw_c| <= eps: eps sum_j |(W-hat^+)_kj|."""
    check_positive("eps", eps)
    w = as_float_array("basis", basis)
    w_pinv = w.T @ np.linalg.inv(w @ w.T)
    return eps * np.sum(np.abs(w_pinv), axis=1)
