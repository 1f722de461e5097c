"""Contact model of the two-fingered pinch grasp (Sec. 4.6, App. B).

Finger 1 (top) is on a hinged arm pressed by the spring, so its pressure p1 is uniform
(Eqs. B.1-B.2); finger 2 (bottom) carries a pressure p2 = C2 + k y' that varies linearly
along the y'-axis pointing from the object CM to the finger centre (Eqs. B.3-B.11), which
balances the out-of-plane gravity moment. From these the module gives

* the normal forces and pressure parameters, gamma_max (B.12) and the minimum spring
  force (4.21);
* the numerically integrated limit surface of a finger for a set of centres of rotation
  (B.13-B.17), on a polar Gauss-Legendre quadrature whose convergence is testable;
* the ellipsoid approximation A(gamma) (B.18-B.26, c = 0.63) and the two finger
  matrices A1 = A(0), A2 = A(gamma) expressed in F+ for a finger position p_rel.

Sign conventions are the thesis': the spring load S and the out-of-plane gravity
f_g = -m g cos(alpha) are negative, f_N1 = L_S S / L < 0 (pushing down on the object)
and f_N2 = -(f_g + L_S S / L) > 0. With both negative, Eq. (4.21) reads
S <= f_g L / L_S (4 gamma / a - 1): the spring must press at least that hard.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_slide.checks import as_float_array, check_in_range, is_autodiff_array
from drake_slide.params import PinchGraspParams

__all__ = [
    "MAX_PAD_AREA_OFF_PLATE",
    "PressureModel",
    "check_pad_on_plate",
    "ellipsoid_matrix_local",
    "gamma_max",
    "local_to_plus_rotation",
    "min_spring_force",
    "numeric_limit_surface",
    "pinch_limit_surfaces",
    "polar_quadrature",
    "pressure_model",
    "translation_cors",
]


# Largest share of a pad's area allowed off the plate. The pressure model (Eq. 4.7-4.9,
# App. B) assumes the whole disk of radius a in contact; the pad may hang a little over
# the edge (the thesis' own one-shot start r_init = [-0.011, -0.022] m puts 1.7 % of the
# 25.4 mm pad off the 0.09 m side, the +-3 mm trial starts up to ~6 %); more is refused,
# not modelled.
MAX_PAD_AREA_OFF_PLATE = 0.10


def _segment_fraction(depth: float) -> float:
    """Share of a unit disk beyond a chord at ``depth`` (in radii) from its edge."""
    depth = min(max(depth, 0.0), 2.0)
    d = 1.0 - depth  # chord distance from the centre
    return (math.acos(d) - d * math.sqrt(max(0.0, 1.0 - d * d))) / math.pi


def pad_area_off_plate(x: float, y: float, radius: float, size) -> float:
    """Share of the pad disk (centre [x, y] in the object frame, radius a) outside the
    plate of side lengths ``size`` centred on the object frame (an upper bound: the
    corner region is counted once per edge)."""
    half = 0.5 * np.asarray(size, float)
    over = 0.0
    for centre, h in ((x, half[0]), (y, half[1])):
        over += _segment_fraction((abs(centre) + radius - h) / radius)
    return min(over, 1.0)


def check_pad_on_plate(name: str, x: float, y: float, radius: float, size) -> None:
    """Raise ``ValueError`` when more than MAX_PAD_AREA_OFF_PLATE of the pad is off the plate."""
    off = pad_area_off_plate(float(x), float(y), float(radius), size)
    if off > MAX_PAD_AREA_OFF_PLATE:
        half = 0.5 * np.asarray(size, float)
        low, high = 0.0, 1.0  # the overhang depth (in radii) at the limit, by bisection
        for _ in range(40):
            mid = 0.5 * (low + high)
            low, high = (mid, high) if _segment_fraction(mid) < MAX_PAD_AREA_OFF_PLATE \
                else (low, mid)
        inset = (1.0 - low) * radius
        raise ValueError(
            f"{name} puts {100 * off:.0f} % of the {1e3 * radius:.1f} mm pad off the "
            f"{size[0]:g} m x {size[1]:g} m plate, breaks 'at most "
            f"{100 * MAX_PAD_AREA_OFF_PLATE:.0f} % of the pad off the plate' (pad centre "
            f"|x| <= {half[0] - inset:.4f} m on the x axis, |y| <= {half[1] - inset:.4f} m on "
            "the y axis)")


def _fg(params: PinchGraspParams, f_g: float | None) -> float:
    value = params.out_of_plane_gravity if f_g is None else float(f_g)
    if not value < 0:
        raise ValueError(f"f_g = {value} breaks 'f_g < 0' (gravity pushes the object down)")
    return value


def gamma_max(params: PinchGraspParams, *, f_g: float | None = None) -> float:
    """Largest CM-to-finger distance that keeps p2 >= 0 on finger 2, Eq. (B.12).

    ``f_g`` overrides the out-of-plane gravity (App. B uses f_g = -0.5 N).
    """
    fg = _fg(params, f_g)
    a = params.patch_radius
    ratio = params.spring_location * params.spring_load / (fg * params.gripper_arm_length)
    return a / 4.0 * (1.0 + ratio)


def min_spring_force(params: PinchGraspParams, gamma: float, *, f_g: float | None = None) -> float:
    """The spring load bound S_min(gamma) = f_g L / L_S (4 gamma / a - 1) of Eq. (4.21).

    The grasp holds at distance gamma iff S <= S_min(gamma) (both negative: the spring
    must press at least |S_min|). For gamma < a/4 the bound is positive: no spring
    force is needed.
    """
    fg = _fg(params, f_g)
    check_in_range("gamma", gamma, 0.0)
    lever = params.gripper_arm_length / params.spring_location
    return fg * lever * (4.0 * gamma / params.patch_radius - 1.0)


def check_grasp_holds(params: PinchGraspParams, gamma: float, *, f_g: float | None = None) -> None:
    """Raise ``ValueError`` when finger 2 would lose contact at distance gamma (B.12, 4.21)."""
    g_max = gamma_max(params, f_g=f_g)
    if gamma > g_max * (1 + 1e-12):
        s_min = min_spring_force(params, gamma, f_g=f_g)
        raise ValueError(
            f"gamma = {gamma:.6g} m breaks 'gamma <= gamma_max = {g_max:.6g} m' (Eq. B.12): the "
            f"finger would lose contact; the spring load S = {params.spring_load:g} N would have "
            f"to satisfy S <= {s_min:.4g} N (Eq. 4.21)"
        )


@dataclasses.dataclass(frozen=True)
class PressureModel:
    """Normal forces and pressure distributions of the two pads at distance gamma."""

    gamma: float
    # Normal forces on the object [N] (B.1, B.11); f_N1 < 0, f_N2 > 0.
    f_n1: float
    f_n2: float
    # Uniform pressure magnitude of finger 1 |p1| [Pa] (B.2).
    p1: float
    # p2(y') = c2 + k y' on finger 2 [Pa], [Pa/m] (B.3, B.9, B.10).
    c2: float
    k: float
    patch_radius: float

    def pressure_finger1(self, points: np.ndarray) -> np.ndarray:
        """|p1| at points (N, 2) = [x', y'] of F' (zero outside the disc), Eq. (B.2)."""
        r2 = np.sum(np.asarray(points) ** 2, axis=-1)
        return np.where(r2 <= self.patch_radius**2, self.p1, 0.0)

    def pressure_finger2(self, points: np.ndarray) -> np.ndarray:
        """p2 at points (N, 2) of F' (zero outside the disc), Eq. (B.3)."""
        points = np.asarray(points)
        r2 = np.sum(points**2, axis=-1)
        return np.where(r2 <= self.patch_radius**2, self.c2 + self.k * points[..., 1], 0.0)

    @property
    def min_pressure_finger2(self) -> float:
        """p2 at the far rim point B = [0, a] (the minimum), Eq. (B.12)."""
        return self.c2 + self.k * self.patch_radius


def pressure_model(params: PinchGraspParams, gamma: float, *, f_g: float | None = None,
                   check: bool = True) -> PressureModel:
    """Pad pressures for a finger centre at distance gamma from the CM, Eqs. (B.1-B.11)."""
    check_in_range("gamma", gamma, 0.0)
    if check:
        check_grasp_holds(params, gamma, f_g=f_g)
    fg = _fg(params, f_g)
    a = params.patch_radius
    f_n1 = params.spring_location * params.spring_load / params.gripper_arm_length
    c2 = -(fg + f_n1) / (math.pi * a**2)
    k = 4.0 * fg * gamma / (math.pi * a**4)
    return PressureModel(
        gamma=float(gamma), f_n1=f_n1, f_n2=-(fg + f_n1), p1=abs(f_n1) / (math.pi * a**2),
        c2=c2, k=k, patch_radius=a,
    )


# -- numeric limit surface (App. B.2.1) --------------------------------------------------


def polar_quadrature(radius: float, n_radial: int, n_angular: int):
    """Nodes (M, 2) and weights (M,) integrating over a disc: Gauss-Legendre in r, uniform in angle.

    The polar form integrates the r dr dtheta measure exactly for polynomials up to
    degree 2 n_radial - 2 in r and is spectrally accurate in the periodic angle.
    """
    if n_radial < 1 or n_angular < 3:
        raise ValueError(
            f"n_radial = {n_radial}, n_angular = {n_angular} break 'n_radial >= 1, n_angular >= 3'"
        )
    x, w = np.polynomial.legendre.leggauss(n_radial)
    r = 0.5 * radius * (x + 1.0)
    wr = 0.5 * radius * w * r
    theta = (np.arange(n_angular) + 0.5) * (2 * math.pi / n_angular)
    rr, tt = np.meshgrid(r, theta, indexing="ij")
    nodes = np.stack([rr * np.cos(tt), rr * np.sin(tt)], axis=-1).reshape(-1, 2)
    weights = np.repeat(wr, n_angular) * (2 * math.pi / n_angular)
    return nodes, weights


def translation_cors(psi: np.ndarray) -> np.ndarray:
    """Centres of rotation at infinity (pure translations) as (l_c, psi) = (+inf, psi)."""
    psi = np.asarray(psi, dtype=float)
    return np.stack([np.full_like(psi, np.inf), psi], axis=-1)


def numeric_limit_surface(params: PinchGraspParams, gamma: float, cors, *, finger: int = 2,
                          mu: float | None = None, f_g: float | None = None,
                          n_radial: int = 24, n_angular: int = 96) -> np.ndarray:
    """Frictional wrenches [f_x, f_y, m_z] in F' for centres of rotation, Eqs. (B.13-B.17).

    ``cors`` is (N, 2) of (l_c, psi): the COR lies at distance l_c from the finger
    centre in the direction at angle psi from the y'-axis, c = l_c (-sin psi, cos psi),
    and the object turns counterclockwise about it (l_c = +-inf gives the translation
    limit, direction fixed by the sign). The velocity direction at a patch point r is
    v-hat = [l_c cos psi - y', l_c sin psi + x'] / Lambda (B.15) and the friction
    opposes it. Finger 1 is the special case of uniform pressure (B.2).
    """
    check_in_range("gamma", gamma, 0.0)
    if finger not in (1, 2):
        raise ValueError(f"finger = {finger!r} breaks 'finger in (1, 2)'")
    cors = np.atleast_2d(np.asarray(cors, dtype=float))
    if cors.shape[-1] != 2 or np.any(np.isnan(cors)):
        raise ValueError(f"cors has shape {cors.shape} or NaN; expected (N, 2) of (l_c, psi)")
    mu = params.mu if mu is None else mu
    model = pressure_model(params, gamma, f_g=f_g)
    nodes, weights = polar_quadrature(params.patch_radius, n_radial, n_angular)
    pressure = model.pressure_finger1(nodes) if finger == 1 else model.pressure_finger2(nodes)
    xr, yr = nodes[:, 0], nodes[:, 1]
    lc = cors[:, [0]]
    psi = cors[:, [1]]
    finite = np.isfinite(lc)
    lc_f = np.where(finite, lc, 0.0)
    # Finite CORs: numerator of B.15; infinite: the limiting unit direction.
    num_x = np.where(finite, lc_f * np.cos(psi) - yr[None], np.sign(lc) * np.cos(psi))
    num_y = np.where(finite, lc_f * np.sin(psi) + xr[None], np.sign(lc) * np.sin(psi))
    lam = np.sqrt(num_x**2 + num_y**2)
    lam = np.where(lam == 0.0, np.inf, lam)  # the COR node itself carries no direction
    vx, vy = num_x / lam, num_y / lam
    weighted = mu * pressure * weights
    fx = -np.sum(weighted[None] * vx, axis=1)
    fy = -np.sum(weighted[None] * vy, axis=1)
    mz = -np.sum(weighted[None] * (xr[None] * vy - yr[None] * vx), axis=1)
    return np.stack([fx, fy, mz], axis=1)


# -- ellipsoid approximation (App. B.2.2) -------------------------------------------------


def ellipsoid_matrix_local(params: PinchGraspParams, gamma: float, *, finger: int = 2,
                           mu: float | None = None, f_g: float | None = None):
    """The deformed-ellipsoid matrix A_m in the finger frame F', Eqs. (B.18-B.24).

    s1 = s2 = mu |f_N|, s3 = c a mu |f_N| and kappa(gamma) = -f_g gamma / f_N2 (B.22);
    finger 1 is the gamma = 0 case with its own normal force (A1 = A(0)).
    Works on an AutoDiffXd ``gamma``.
    """
    mu = params.mu if mu is None else mu
    if not mu > 0:
        raise ValueError(f"mu = {mu} breaks 'mu > 0'")
    fg = _fg(params, f_g)
    f_n1 = params.spring_location * params.spring_load / params.gripper_arm_length
    f_n2 = -(fg + f_n1)
    f_n = abs(f_n1) if finger == 1 else f_n2
    s1 = mu * f_n
    s3 = params.moment_constant * params.patch_radius * mu * f_n
    kappa = 0.0 * gamma if finger == 1 else -fg * gamma / f_n2
    is_ad = is_autodiff_array(np.asarray(gamma)) or hasattr(gamma, "derivatives")
    dtype = object if is_ad else float
    a_m = np.zeros((3, 3), dtype=dtype)
    if dtype is object:
        a_m[...] = 0.0
    a_m[0, 0] = kappa * kappa / s3**2 + 1.0 / s1**2
    a_m[0, 2] = -kappa / s3**2
    a_m[2, 0] = -kappa / s3**2
    a_m[1, 1] = 1.0 / s1**2
    a_m[2, 2] = 1.0 / s3**2
    return a_m


def local_to_plus_rotation(p_rel):
    """R^{F'F+} of Eq. (B.25): f^T = (f^F')^T R, phi = atan2(y_rf, x_rf) (..., 3, 3).

    R maps world-aligned (F+) wrench components to F' components, f' = R f; the y'-axis
    points from the object CM to the finger centre.
    """
    x, y = p_rel[..., 0], p_rel[..., 1]
    phi = np.arctan2(y, x)
    s, c = np.sin(phi), np.cos(phi)
    dtype = object if is_autodiff_array(np.asarray(p_rel)) else float
    shape = np.shape(x)
    rot = np.zeros(shape + (3, 3), dtype=dtype)
    if dtype is object:
        rot[...] = 0.0
    rot[..., 0, 0] = s
    rot[..., 0, 1] = -c
    rot[..., 1, 0] = c
    rot[..., 1, 1] = s
    rot[..., 2, 2] = 1.0
    return rot


def pinch_limit_surfaces(params: PinchGraspParams, p_rel, *, mu: float | None = None,
                         f_g: float | None = None, check: bool = True):
    """Finger limit-surface matrices (A1, A2) in F+ for the finger centre p_rel, Eq. (B.26).

    ``p_rel`` = [x, y] (or (N, 2)) of the finger centre relative to the object CM in
    world-aligned axes [m]. A1 = A(0) for the uniform top pad; A2 = R^T A_m(gamma) R for
    the bottom pad, gamma = |p_rel|. Raises ``ValueError`` when gamma > gamma_max (the
    finger would lose contact) unless ``check`` is False. AutoDiffXd-safe in p_rel.
    """
    p = p_rel if is_autodiff_array(p_rel) else as_float_array("p_rel", p_rel)
    pv = np.asarray(np.vectorize(lambda e: e.value() if hasattr(e, "value") else e,
                                 otypes=[float])(p)) if is_autodiff_array(p) else p
    if pv.shape[-1] != 2:
        raise ValueError(f"p_rel has shape {pv.shape}, expected (2,) or (N, 2)")
    gammas_v = np.sqrt(np.sum(pv**2, axis=-1))
    if check:
        for g in np.atleast_1d(gammas_v):
            check_grasp_holds(params, float(g), f_g=f_g)
    gammas = np.sqrt(np.sum(p * p, axis=-1))
    a1 = ellipsoid_matrix_local(params, 0.0, finger=1, mu=mu, f_g=f_g)
    if np.ndim(pv) == 1:
        a_m = ellipsoid_matrix_local(params, gammas, finger=2, mu=mu, f_g=f_g)
        rot = local_to_plus_rotation(p)
        a2 = rot.T @ a_m @ rot
        return a1, a2
    a2 = []
    rots = local_to_plus_rotation(p)
    for i in range(pv.shape[0]):
        a_m = ellipsoid_matrix_local(params, gammas[i], finger=2, mu=mu, f_g=f_g)
        a2.append(rots[i].T @ a_m @ rots[i])
    return np.broadcast_to(a1, (pv.shape[0], 3, 3)).copy(), np.stack(a2)


class PinchGrasp:
    """The pinch grasp as one contact: both pads at the finger centre (Sec. 4.6).

    Evaluates the total frictional wrench Gamma_1(v) + Gamma_2(v) in F+ of the two pads
    for a relative position p_rel and a relative velocity v (finger relative to object)
    in closed form, vectorised over samples; equal to Eq. (4.10) with the matrices of
    :func:`pinch_limit_surfaces` but without building them.
    A_m^-1 = D^T diag(s1^2, s1^2, s3^2) D (B.24) is used directly.
    """

    def __init__(self, params: PinchGraspParams, *, mu: float | None = None,
                 f_g: float | None = None):
        self.params = params
        self.mu = params.mu if mu is None else float(mu)
        if not self.mu > 0:
            raise ValueError(f"mu = {self.mu} breaks 'mu > 0'")
        fg = _fg(params, f_g)
        self.f_g = fg
        self.f_n1 = params.spring_location * params.spring_load / params.gripper_arm_length
        self.f_n2 = -(fg + self.f_n1)
        c_a = params.moment_constant * params.patch_radius
        self._s1_sq = np.array([(self.mu * abs(self.f_n1)) ** 2, (self.mu * self.f_n2) ** 2])
        self._s3_sq = self._s1_sq * c_a**2
        self._kappa_per_gamma = -fg / self.f_n2  # B.22: kappa = -f_g gamma / f_N2
        self.gamma_max = gamma_max(params, f_g=f_g)

    @property
    def max_friction_force(self) -> float:
        """mu (|f_N1| + f_N2): the largest tangential force the pinch can resist [N]."""
        return self.mu * (abs(self.f_n1) + self.f_n2)

    def limit_surfaces(self, p_rel):
        """(A1, A2) in F+ at p_rel, Eq. (B.26)."""
        return pinch_limit_surfaces(self.params, p_rel, mu=self.mu, f_g=self.f_g)

    def grasp_limit_surface(self, p_rel):
        """The GLS in B+ of both pads at p_rel (Eq. 4.12 with G_1 = G_2 = G(p_rel))."""
        from drake_slide.limit_surface import GraspLimitSurface

        a1, a2 = self.limit_surfaces(np.asarray(p_rel, dtype=float))
        p = np.asarray(p_rel, dtype=float)
        return GraspLimitSurface(np.stack([a1, a2]), np.stack([p, p]))

    def friction_wrench(self, p_rel, v):
        """Gamma_1(v) + Gamma_2(v) in F+ for p_rel (..., 2) and v (..., 3), Eq. (4.10)."""
        if (isinstance(p_rel, np.ndarray) and isinstance(v, np.ndarray) and p_rel.shape == (2,)
                and v.shape == (3,) and p_rel.dtype == float and v.dtype == float):
            return self._friction_wrench_single(p_rel, v)
        px, py = p_rel[..., 0], p_rel[..., 1]
        gamma = np.sqrt(px * px + py * py)
        safe = np.where(gamma > 0, gamma, 1.0)
        # Unit vector of the y'-axis (CM -> finger); x' = y' rotated by -90 deg (B.25).
        cy, sy = np.where(gamma > 0, px / safe, 0.0), np.where(gamma > 0, py / safe, 1.0)
        vx, vy, w = v[..., 0], v[..., 1], v[..., 2]
        # Components in F': x' = (sy, -cy), y' = (cy, sy).
        vxp = sy * vx - cy * vy
        vyp = cy * vx + sy * vy
        total_xp = 0.0
        total_yp = 0.0
        total_m = 0.0
        for i in range(2):
            a, b = self._s1_sq[i], self._s3_sq[i]
            kappa = 0.0 if i == 0 else self._kappa_per_gamma * gamma
            wxp = a * (vxp + kappa * w)
            wyp = a * vyp
            wm = a * kappa * vxp + (a * kappa * kappa + b) * w
            norm = np.sqrt(vxp * wxp + vyp * wyp + w * wm)
            total_xp = total_xp + wxp / norm
            total_yp = total_yp + wyp / norm
            total_m = total_m + wm / norm
        fx = sy * total_xp + cy * total_yp
        fy = -cy * total_xp + sy * total_yp
        return np.stack([fx, fy, total_m], axis=-1)

    def _friction_wrench_single(self, p_rel, v):
        """The same closed form on Python floats: one sample costs ~3 us instead of ~30 us
        of numpy scalar overhead (the simulator's right-hand side calls it thousands of
        times)."""
        px, py = float(p_rel[0]), float(p_rel[1])
        vx, vy, w = float(v[0]), float(v[1]), float(v[2])
        size = max(abs(vx), abs(vy), abs(w))
        if size == 0.0:
            # (The batch path gives nan there.) Coulomb friction of a zero twist is
            # set-valued: the caller must supply the slip direction, as the simulator does.
            raise ValueError("v = [0, 0, 0] has no direction: the friction wrench of a "
                             "zero relative twist is set-valued (pass the slip direction)")
        # Only v's direction matters; scaled so that a tiny twist does not underflow.
        vx, vy, w = vx / size, vy / size, w / size
        gamma = math.hypot(px, py)
        cy, sy = (px / gamma, py / gamma) if gamma > 0 else (0.0, 1.0)
        unit = math.hypot(cy, sy)  # != 1 when p_rel is denormal (few significant bits)
        cy, sy = cy / unit, sy / unit
        vxp = sy * vx - cy * vy
        vyp = cy * vx + sy * vy
        total_xp = total_yp = total_m = 0.0
        for i, kappa in ((0, 0.0), (1, self._kappa_per_gamma * gamma)):
            a, b = float(self._s1_sq[i]), float(self._s3_sq[i])
            wxp = a * (vxp + kappa * w)
            wyp = a * vyp
            wm = a * kappa * vxp + (a * kappa * kappa + b) * w
            norm = math.sqrt(vxp * wxp + vyp * wyp + w * wm)
            total_xp += wxp / norm
            total_yp += wyp / norm
            total_m += wm / norm
        return np.array([sy * total_xp + cy * total_yp, -cy * total_xp + sy * total_yp, total_m])
