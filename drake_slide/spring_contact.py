"""Contact mechanics of one spring finger, Sec. 5.3: sticking, forward and inverse sliding.

A finger is a point contact joined by a spring to an anchor (``drake_slide.spring_finger``).
While its contact force is strictly inside the friction cone the fingertip *sticks* and
follows the object (Eqs. 5.9-5.12). On the cone boundary it may *slide*: the sliding
velocity in the object frame B is ``lambda f_t^B`` (Eq. 5.15) and lambda follows from
keeping the force on the boundary, ``d/dt (|f_t|^2 - mu^2 |f_N|^2) = 0`` (Eq. 5.17).

:func:`sliding_mechanics` implements the general forward mechanics (5.16)-(5.23): a
stiffness that depends on the fingertip position (dK/dp) and on other variables
(dK/dvarsigma varsigma-dot), a curved object (dn/dp^B), and a moving object. It returns
``lambda = g_lambda . p_a_dot - c_lambda`` in the thesis' form and the inverse mechanics
(5.24) is :func:`anchor_velocity_for_sliding`.

One addition to the thesis: for a rotating object the world-frame normal also turns with
the object, ``n_dot = [omega] n + R_o (dn^B/dp^B) p_f^B_dot``. Eq. (5.18) keeps only the
second term, which is exact for the stationary object of Sec. 5.7; we keep both, and the
tests check by finite differences that the computed motion keeps the force on the cone.

Ill conditions (Sec. 5.3.4) are detected and reported in ``SlidingMechanics.condition``:

* Proposition 1, ``a^T K = 0``: the finger sticks whatever the anchor does. Cannot happen
  for SPD K with a positive normal force, but is still checked.
* Theorem 2, ``lambda_den = 0``: unbounded sliding rate. The thesis claims SPD K rules it
  out when K and n are constant; that is not so. In the plane ``lambda_den =
  mu |f_N| |f_t| (mu K_tn - K_tt)`` (t, n the contact axes, t along f_t), which vanishes
  for the SPD ``K = [[1, 2], [2, 5]]`` with ``mu = 0.5`` in contact axes. The physically
  needed condition is stronger: quasistatic sliding is stable only for ``lambda_den < 0``
  (then an anchor motion that pushes the force out of the cone gives lambda > 0 and
  brings it back); ``lambda_den > 0`` is the unstable sliding of Fig. 5.6. A sufficient
  planar condition is ``mu |K_tn| < K_tt``. Both ``lambda_den ~ 0`` and ``lambda_den > 0``
  are reported.

:func:`planar_sliding_rate` is a fast, batched specialisation for the planar system of
Sec. 5.7 (stationary object, constant stiffness, contact on a curve parametrised by its
y coordinate); the tests check it against :func:`sliding_mechanics`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_slide.checks import as_float_array, check_positive, check_spd

__all__ = [
    "SlidingMechanics",
    "anchor_velocity_for_sliding",
    "cone_residual",
    "contact_mode",
    "contact_velocity",
    "fingertip_velocity",
    "planar_sliding_rate",
    "skew",
    "sliding_mechanics",
    "sticking_velocity",
]

# Relative tolerance for "the force is on the cone boundary" (|f_t| - mu f_N, over |f|).
CONE_BOUNDARY_RTOL = 1e-6
# Relative size of lambda_den (over |K| |f_t| |a|) below which Theorem 2's ill condition
# (unbounded sliding rate) is reported.
LAMBDA_DEN_RTOL = 1e-9


def skew(omega) -> np.ndarray:
    """The matrix [omega] with [omega] v = omega x v (3-D), or the planar 2x2 rotation rate."""
    w = np.asarray(omega, dtype=float)
    if w.ndim == 0 or w.shape == (1,):
        s = float(w.reshape(-1)[0])
        return np.array([[0.0, -s], [s, 0.0]])
    if w.shape != (3,):
        raise ValueError(f"omega has shape {w.shape}, expected () for planar or (3,) for spatial")
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def cone_residual(*, force, normal, mu) -> np.ndarray:
    """Friction cone residual |f_t| - mu |f_N| of Eq. (5.13) (< 0 inside, 0 on the boundary).

    Vectorised over leading dimensions of ``force`` and ``normal`` (..., d).
    """
    f = np.asarray(force, dtype=float)
    n = np.asarray(normal, dtype=float)
    f_n = np.sum(f * n, axis=-1)
    f_t = f - f_n[..., None] * n
    return np.linalg.norm(f_t, axis=-1) - mu * f_n


def contact_mode(*, force, normal, mu, rtol: float = CONE_BOUNDARY_RTOL) -> str:
    """Classify one contact: 'separating' (f_N <= 0), 'sticking', 'boundary' or 'outside'."""
    check_positive("mu", mu)
    f = as_float_array("force", force)
    n = as_float_array("normal", normal, f.shape)
    if float(f @ n) <= 0.0:
        return "separating"
    r = float(cone_residual(force=f, normal=n, mu=mu))
    scale = max(float(np.linalg.norm(f)), 1e-300)
    if r < -rtol * scale:
        return "sticking"
    if r <= rtol * scale:
        return "boundary"
    return "outside"


def fingertip_velocity(*, object_velocity, object_angular_velocity, object_rotation,
                       fingertip_B, fingertip_velocity_B) -> np.ndarray:
    """World fingertip velocity p_o_dot + [omega] R_o p_f^B + R_o p_f^B_dot, Eq. (5.11)."""
    rot = as_float_array("object_rotation", object_rotation)
    d = rot.shape[0]
    p_b = as_float_array("fingertip_B", fingertip_B, (d,))
    v_b = as_float_array("fingertip_velocity_B", fingertip_velocity_B, (d,))
    v_o = as_float_array("object_velocity", object_velocity, (d,))
    return v_o + skew(object_angular_velocity) @ rot @ p_b + rot @ v_b


def sticking_velocity(*, object_velocity, object_angular_velocity, object_rotation,
                      fingertip_B) -> np.ndarray:
    """Fingertip velocity of a sticking contact p_o_dot + [omega] R_o p_f^B, Eq. (5.12)."""
    d = np.shape(object_rotation)[0]
    return fingertip_velocity(
        object_velocity=object_velocity, object_angular_velocity=object_angular_velocity,
        object_rotation=object_rotation, fingertip_B=fingertip_B,
        fingertip_velocity_B=np.zeros(d),
    )


@dataclasses.dataclass
class SlidingMechanics:
    """Forward sliding mechanics of one finger at one instant, Eqs. (5.13)-(5.23)."""

    # Sliding rate lambda for the given anchor velocity, Eq. (5.22) (> 0 slides).
    sliding_rate: float
    # lambda = g_lambda . p_a_dot - c_lambda, Eq. (5.23).
    g_lambda: np.ndarray
    c_lambda: float
    # Denominator lambda_den = f_t^T g_t - mu^2 f_N^T g_N (Eq. 5.23); < 0 for stable sliding.
    lambda_den: float
    # a = mu^2 f_N - f_t (Eq. 5.23).
    a: np.ndarray
    # Contact force, its normal and tangential parts (Eqs. 5.1, 5.3, 5.4) [N].
    force: np.ndarray
    normal_force: np.ndarray
    tangential_force: np.ndarray
    # Fingertip velocity in W, c_f + lambda f_t (Eq. 5.16), and in B (Eq. 5.15) [m/s].
    fingertip_velocity: np.ndarray
    fingertip_velocity_B: np.ndarray
    # c_f: fingertip velocity due to the object motion alone (Eq. 5.16) [m/s].
    c_f: np.ndarray
    # Contact force rate f_c_dot = lambda g_c + c_c (Eq. 5.19) [N/s].
    force_rate: np.ndarray
    # g_c, c_c, h of Eq. (5.19), g_n of (5.18).
    g_c: np.ndarray
    c_c: np.ndarray
    h: np.ndarray
    g_n: np.ndarray
    # |f_t| - mu |f_N| at this instant [N] (0 on the cone boundary, Eq. 5.13).
    cone_residual: float
    # "ok", or the ill condition found (Proposition 1, Theorem 2, unstable sliding).
    condition: str = "ok"

    @property
    def ill_conditioned(self) -> bool:
        return self.condition != "ok"


def _matrix_of_derivative(dk: np.ndarray | None, v: np.ndarray, d: int) -> np.ndarray:
    """(dK/dp) v = sum_k dK/dp_k v_k for dK stacked as (d, d, d) with k last."""
    if dk is None:
        return np.zeros((d, d))
    return np.tensordot(dk, v, axes=([2], [0]))


def sliding_mechanics(
    *,
    mu,
    stiffness,
    fingertip,
    anchor,
    anchor_velocity,
    normal,
    normal_jacobian_B=None,
    object_rotation=None,
    object_velocity=None,
    object_angular_velocity=None,
    fingertip_B=None,
    rest_offset=None,
    stiffness_position_derivative=None,
    stiffness_sigma_rate=None,
    require_boundary: bool = True,
) -> SlidingMechanics:
    """Forward sliding mechanics lambda = g_lambda p_a_dot - c_lambda, Eqs. (5.13)-(5.23).

    Arguments (world frame W unless suffixed _B; d = 2 or 3):
      mu: finger friction coefficient (> 0).
      stiffness: K_i (d, d), symmetric positive definite.
      fingertip, anchor, anchor_velocity: p_f, p_a, p_a_dot (d,).
      normal: unit inward normal n-hat in W (d,), Eq. (5.2).
      normal_jacobian_B: dn^B/dp^B (d, d), the surface's normal derivative in B
        (0 for a flat face).
      object_rotation, object_velocity, object_angular_velocity: R_o (d, d), p_o_dot (d,),
        omega (scalar planar, (3,) spatial); default: stationary object, R_o = I.
      fingertip_B: p_f^B (needed only for a moving object).
      rest_offset: d_0 (d,), default 0.
      stiffness_position_derivative: dK/dp stacked (d, d, d), [:, :, k] = dK/dp_k.
      stiffness_sigma_rate: (dK/dvarsigma) varsigma_dot (d, d).
      require_boundary: raise unless the force is on the cone boundary (Eq. 5.13).

    Raises ``ValueError`` for mu <= 0, a non-SPD stiffness, a non-unit normal, a
    non-positive normal force (the anchor would break contact, assumption 4) or a force
    off the cone boundary.
    """
    check_positive("mu", mu)
    mu = float(mu)
    k = as_float_array("stiffness", stiffness)
    check_spd("stiffness", k)
    d = k.shape[0]
    if d not in (2, 3):
        raise ValueError(f"stiffness has shape {k.shape}, expected (2, 2) or (3, 3)")
    p_f = as_float_array("fingertip", fingertip, (d,))
    p_a = as_float_array("anchor", anchor, (d,))
    v_a = as_float_array("anchor_velocity", anchor_velocity, (d,))
    n = as_float_array("normal", normal, (d,))
    if abs(np.linalg.norm(n) - 1.0) > 1e-9:
        raise ValueError(f"normal = {n} has norm {np.linalg.norm(n):.6g}, breaks '|n| = 1'")
    jn_b = (np.zeros((d, d)) if normal_jacobian_B is None
            else as_float_array("normal_jacobian_B", normal_jacobian_B, (d, d)))
    rot = np.eye(d) if object_rotation is None else as_float_array(
        "object_rotation", object_rotation, (d, d))
    v_o = np.zeros(d) if object_velocity is None else as_float_array(
        "object_velocity", object_velocity, (d,))
    omega = (np.zeros(()) if d == 2 else np.zeros(3)) if object_angular_velocity is None \
        else np.asarray(object_angular_velocity, dtype=float)
    w_hat = skew(omega)
    p_b = rot.T @ p_f if fingertip_B is None else as_float_array("fingertip_B", fingertip_B, (d,))
    d0 = np.zeros(d) if rest_offset is None else as_float_array("rest_offset", rest_offset, (d,))
    dk_dp = None if stiffness_position_derivative is None else as_float_array(
        "stiffness_position_derivative", stiffness_position_derivative, (d, d, d))
    k_sigma = np.zeros((d, d)) if stiffness_sigma_rate is None else as_float_array(
        "stiffness_sigma_rate", stiffness_sigma_rate, (d, d))

    compression = p_f - p_a - d0
    f_c = -k @ compression  # Eq. (5.1)
    n_s = float(f_c @ n)
    if n_s <= 0.0:
        raise ValueError(
            f"anchor = {p_a} gives normal force f_N = {n_s:.6g} N breaks 'f_N > 0' "
            "(assumption 4): the anchor is on the far side of the rest point and the finger "
            "would break contact"
        )
    f_n = n_s * n  # Eq. (5.3)
    f_t = f_c - f_n  # Eq. (5.4)
    residual = float(np.linalg.norm(f_t) - mu * n_s)
    if require_boundary and abs(residual) > CONE_BOUNDARY_RTOL * np.linalg.norm(f_c):
        raise ValueError(
            f"force = {f_c} has |f_t| - mu f_N = {residual:.3g} N, breaks 'on the friction "
            "cone boundary' (Eq. 5.13): sliding mechanics apply only on the boundary"
        )

    c_f = v_o + w_hat @ rot @ p_b  # Eq. (5.16)
    g_n = rot @ jn_b @ rot.T @ f_t  # Eq. (5.18)
    c_n = w_hat @ n  # the object's rotation turns the normal (not in Eq. 5.18)
    g_c = -k @ f_t - _matrix_of_derivative(dk_dp, f_t, d) @ compression  # Eq. (5.19)
    h = (k_sigma + _matrix_of_derivative(dk_dp, c_f, d)) @ compression + k @ c_f
    c_c = k @ v_a - h
    g_nn = (g_c @ n) * n + (f_c @ g_n) * n + n_s * g_n  # Eq. (5.20)
    c_nn = (c_c @ n) * n + (f_c @ c_n) * n + n_s * c_n
    g_t = g_c - g_nn  # Eq. (5.21)
    c_t = c_c - c_nn
    lam_den = float(f_t @ g_t - mu**2 * (f_n @ g_nn))  # Eq. (5.22)
    numerator = float(mu**2 * (f_n @ c_nn) - f_t @ c_t)
    a = mu**2 * f_n - f_t  # Eq. (5.23)

    a_k = a @ k
    scale = float(np.linalg.norm(k, 2) * np.linalg.norm(f_t) * np.linalg.norm(a))
    condition = "ok"
    if np.linalg.norm(a_k) <= 1e-12 * np.linalg.norm(a) * np.linalg.norm(k, 2):
        condition = "Proposition 1: a^T K = 0, the finger sticks whatever the anchor does"
    if abs(lam_den) <= LAMBDA_DEN_RTOL * max(scale, 1e-300):
        condition = ("Theorem 2: lambda_den = 0, unbounded sliding rate (quasistatic "
                     "assumption violated)")
        lam = float("inf") if numerator != 0 else 0.0
        g_lambda = np.full(d, np.inf)
        c_lambda = float("inf")
    else:
        if lam_den > 0.0:
            condition = (f"unstable sliding: lambda_den = {lam_den:.3g} > 0 (Fig. 5.6); "
                         "stable quasistatic sliding needs lambda_den < 0")
        lam = numerator / lam_den
        g_lambda = a_k / lam_den
        c_lambda = float(g_lambda @ v_a - lam)

    lam_used = lam if np.isfinite(lam) else 0.0
    v_f = c_f + lam_used * f_t  # Eq. (5.16)
    return SlidingMechanics(
        sliding_rate=float(lam),
        g_lambda=g_lambda,
        c_lambda=c_lambda,
        lambda_den=lam_den,
        a=a,
        force=f_c,
        normal_force=f_n,
        tangential_force=f_t,
        fingertip_velocity=v_f,
        fingertip_velocity_B=lam_used * rot.T @ f_t,  # Eq. (5.15)
        c_f=c_f,
        force_rate=lam_used * g_c + c_c,
        g_c=g_c,
        c_c=c_c,
        h=h,
        g_n=g_n,
        cone_residual=residual,
        condition=condition,
    )


def anchor_velocity_for_sliding(
    mechanics: SlidingMechanics, *, sliding_rate=None, fingertip_velocity=None,
    nullspace_velocity=None,
) -> np.ndarray:
    """All anchor velocities giving a sliding rate, Eq. (5.24).

    ``p_a_dot = g_lambda^+ (lambda + c_lambda) + (I - g_lambda^+ g_lambda) p_a_dot^*``.
    Give the desired ``sliding_rate`` lambda or the desired world ``fingertip_velocity``
    (which must be c_f + lambda f_t, Eq. 5.16); ``nullspace_velocity`` is p_a_dot^*
    (default 0: the minimum-norm anchor velocity).
    """
    if mechanics.ill_conditioned and not mechanics.condition.startswith("unstable"):
        raise ValueError(f"mechanics.condition = {mechanics.condition!r}: no inverse exists")
    if (sliding_rate is None) == (fingertip_velocity is None):
        raise ValueError("give exactly one of sliding_rate= or fingertip_velocity=")
    f_t = mechanics.tangential_force
    if sliding_rate is None:
        v = as_float_array("fingertip_velocity", fingertip_velocity, f_t.shape)
        rel = v - mechanics.c_f
        lam = float(rel @ f_t / (f_t @ f_t))
        off = np.linalg.norm(rel - lam * f_t)
        if off > 1e-9 * max(np.linalg.norm(rel), 1e-12):
            raise ValueError(
                f"fingertip_velocity = {v} breaks 'p_f_dot - c_f parallel to f_t' (Eq. 5.14): "
                f"{off:.3g} m/s off the sliding direction"
            )
    else:
        lam = float(sliding_rate)
    if lam < 0.0:
        raise ValueError(f"sliding_rate = {lam!r} breaks 'lambda >= 0' (Eq. 5.15)")
    g = mechanics.g_lambda
    g_pinv = g / float(g @ g)
    d = g.shape[0]
    star = np.zeros(d) if nullspace_velocity is None else as_float_array(
        "nullspace_velocity", nullspace_velocity, (d,))
    return g_pinv * (lam + mechanics.c_lambda) + (np.eye(d) - np.outer(g_pinv, g)) @ star


def contact_velocity(*, mu, stiffness, fingertip, anchor, anchor_velocity, normal,
                     normal_jacobian_B=None, rtol: float = CONE_BOUNDARY_RTOL
                     ) -> tuple[str, np.ndarray, float]:
    """Mode and fingertip velocity of a finger on a stationary object, Eqs. (5.9)-(5.23).

    Returns ``(mode, p_f_dot, lambda)`` with mode 'sticking' (force inside the cone, or on
    the boundary with lambda <= 0: the anchor moves the force back inside) or 'sliding'.
    """
    k = as_float_array("stiffness", stiffness)
    p_f = as_float_array("fingertip", fingertip)
    p_a = as_float_array("anchor", anchor, p_f.shape)
    f_c = -k @ (p_f - p_a)
    n = as_float_array("normal", normal, p_f.shape)
    mode = contact_mode(force=f_c, normal=n, mu=mu, rtol=rtol)
    if mode == "separating":
        raise ValueError(
            f"anchor = {p_a} gives normal force {float(f_c @ n):.6g} N breaks 'f_N > 0': "
            "the finger would break contact"
        )
    if mode == "outside":
        raise ValueError(
            f"force = {f_c} is outside the friction cone (mu = {mu}): not a quasistatic state"
        )
    zero = np.zeros_like(p_f)
    if mode == "sticking":
        return "sticking", zero, 0.0
    mech = sliding_mechanics(
        mu=mu, stiffness=k, fingertip=p_f, anchor=p_a, anchor_velocity=anchor_velocity,
        normal=n, normal_jacobian_B=normal_jacobian_B, require_boundary=False,
    )
    if mech.sliding_rate > 0.0 and np.isfinite(mech.sliding_rate):
        return "sliding", mech.fingertip_velocity, mech.sliding_rate
    return "sticking", zero, 0.0


def planar_sliding_rate(*, mu, stiffness, fingertip, anchor, anchor_velocity, normal,
                        normal_y_derivative):
    """Batched planar forward mechanics, Eqs. (5.18)-(5.22), for the system of Sec. 5.7.

    Stationary object (B = W), constant stiffness, zero rest offset (the anchor is the
    finger's rest point), contact on a curve of the object parametrised by its y
    coordinate, so ``dn/dp^B f_t = (dn/dy) f_t,y``. All inputs broadcast: ``mu`` (...),
    ``stiffness`` (..., 2, 2), vectors (..., 2). No validation (callers validate once).

    Returns ``(lambda, force, f_N scalar, f_t, lambda_den, cone residual |f_t| - mu f_N)``.
    """
    k = stiffness
    p_f = fingertip
    n = normal
    dn = normal_y_derivative
    ex = anchor[..., 0] - p_f[..., 0]
    ey = anchor[..., 1] - p_f[..., 1]
    fx = k[..., 0, 0] * ex + k[..., 0, 1] * ey  # Eq. (5.1)
    fy = k[..., 1, 0] * ex + k[..., 1, 1] * ey
    nx, ny = n[..., 0], n[..., 1]
    ns = fx * nx + fy * ny
    tx, ty = fx - ns * nx, fy - ns * ny  # Eqs. (5.3)-(5.4)
    # g_n = (dn/dy) f_t,y, Eq. (5.18)
    gnx, gny = dn[..., 0] * ty, dn[..., 1] * ty
    # g_c = -K f_t, Eq. (5.19) with constant K
    gcx = -(k[..., 0, 0] * tx + k[..., 0, 1] * ty)
    gcy = -(k[..., 1, 0] * tx + k[..., 1, 1] * ty)
    # g_N, Eq. (5.20)
    s1 = gcx * nx + gcy * ny + fx * gnx + fy * gny
    gnnx, gnny = s1 * nx + ns * gnx, s1 * ny + ns * gny
    mu2 = mu * mu
    lam_den = tx * (gcx - gnnx) + ty * (gcy - gnny) - mu2 * ns * (nx * gnnx + ny * gnny)
    # c_c = K p_a_dot (stationary object, constant K: h = 0), numerator a^T c_c
    vx, vy = anchor_velocity[..., 0], anchor_velocity[..., 1]
    ccx = k[..., 0, 0] * vx + k[..., 0, 1] * vy
    ccy = k[..., 1, 0] * vx + k[..., 1, 1] * vy
    ax, ay = mu2 * ns * nx - tx, mu2 * ns * ny - ty
    lam = (ax * ccx + ay * ccy) / lam_den  # Eqs. (5.22)-(5.23)
    force = np.stack([fx, fy], axis=-1)
    f_t = np.stack([tx, ty], axis=-1)
    residual = np.sqrt(tx * tx + ty * ty) - mu * ns
    return lam, force, ns, f_t, lam_den, residual
