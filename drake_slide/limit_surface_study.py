"""Numeric vs ellipsoidal pinch limit surfaces (App. B) and the Fig. 4.7 example.

The science behind ``drake-slide limit-surface``: the numeric limit surface of each pad
(Eqs. B.13-B.17) over a grid of centres of rotation (l_c, psi) against the deformed
ellipsoid A(gamma) of Eqs. (B.18-B.24) for gamma in [0, gamma_max] (B.12), the
convergence of the polar quadrature, and the four-finger grasp limit surface of Fig. 4.7.

Agreement metrics, per gamma and pad, over the COR grid:

* radial error |sqrt(f^T A_m f) - 1| of each numeric wrench f (how far the numeric
  point is from the ellipsoid along its ray);
* matched-velocity error |S^-1 (f - Gamma(v))|, where v is the finger's sliding twist
  at the pad centre that produces f (the object turns at unit rate about the COR) and
  S = diag(mu f_N, mu f_N, c a mu f_N) normalises by the ellipsoid's semi-axes.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_slide.limit_surface import GraspLimitSurface, limit_surface_wrench, wrench_map
from drake_slide.params import PinchGraspParams
from drake_slide.pinch import (
    ellipsoid_matrix_local,
    numeric_limit_surface,
    pressure_model,
)

# App. B evaluates gamma_max and Figs. B.3-B.4 with f_g = -0.5 N (Table 4.2 gives
# -m g = -0.480 N).
APPENDIX_B_F_G = -0.5

# Quadrature used for the agreement table (App. B's integrals; error ~5e-4 of mu f_N for
# CORs inside the patch, ~1e-15 outside, see quadrature_convergence).
N_RADIAL = 24
N_ANGULAR = 96


def cor_grid(radius: float, n_distance: int = 24, n_angle: int = 12) -> np.ndarray:
    """A (n_distance * n_angle, 2) grid of centres of rotation (l_c, psi).

    l_c = radius * geomspace(0.02, 50, n_distance) (from near-pure rotation about the pad
    centre to near-pure translation) and psi uniform in [0, 2 pi). With counterclockwise
    rotation this covers one half of the limit surface; the other half is its mirror
    image -f (clockwise rotation about the same COR).
    """
    if n_distance < 2 or n_angle < 1:
        raise ValueError(
            f"n_distance = {n_distance}, n_angle = {n_angle} break 'n_distance >= 2, "
            "n_angle >= 1'"
        )
    lc = radius * np.geomspace(0.02, 50.0, n_distance)
    psi = np.arange(n_angle) * (2 * math.pi / n_angle)
    grid_lc, grid_psi = np.meshgrid(lc, psi, indexing="ij")
    return np.stack([grid_lc.ravel(), grid_psi.ravel()], axis=1)


def matched_velocity(cors) -> np.ndarray:
    """Finger twists [v_x', v_y', omega] at the pad centre in F' for CORs (l_c, psi).

    The object turns counterclockwise at unit rate about c = l_c (-sin psi, cos psi), so
    its velocity at the pad centre is (l_c cos psi, l_c sin psi) (Eq. B.15 at r = 0); the
    finger slides relative to the object with the opposite twist. l_c = +-inf (pure
    translation) gives the unit translation -+(cos psi, sin psi, 0).
    """
    cors = np.atleast_2d(np.asarray(cors, dtype=float))
    lc, psi = cors[:, 0], cors[:, 1]
    finite = np.isfinite(lc)
    lc_f = np.where(finite, lc, 0.0)
    rotating = np.stack([lc_f * np.cos(psi), lc_f * np.sin(psi), np.ones_like(lc)], axis=1)
    sign = np.where(finite, 1.0, np.sign(lc))
    translating = np.stack([sign * np.cos(psi), sign * np.sin(psi), np.zeros_like(lc)], axis=1)
    return -np.where(finite[:, None], rotating, translating)


def pad_scales(params: PinchGraspParams, gamma: float, *, finger: int, f_g: float,
               mu: float | None = None) -> np.ndarray:
    """S = [mu f_N, mu f_N, c a mu f_N]: the ellipsoid semi-axes of a pad (App. B.2.2)."""
    mu = params.mu if mu is None else mu
    model = pressure_model(params, gamma, f_g=f_g)
    f_n = abs(model.f_n1) if finger == 1 else model.f_n2
    return mu * f_n * np.array([1.0, 1.0, params.moment_constant * params.patch_radius])


@dataclasses.dataclass
class Agreement:
    """Numeric vs ellipsoid limit surface of one pad at one gamma."""

    gamma: float
    finger: int
    # Numeric wrenches (N, 3) in F' and their ellipsoid counterparts Gamma(v) (N, 3).
    numeric: np.ndarray
    ellipsoid: np.ndarray
    # |sqrt(f^T A_m f) - 1| (N,) and |S^-1 (f - Gamma(v))| (N,).
    radial_error: np.ndarray
    matched_error: np.ndarray
    scales: np.ndarray

    def row(self, patch_radius: float) -> dict:
        return {
            "gamma": self.gamma,
            "gamma_over_a": self.gamma / patch_radius,
            "finger": self.finger,
            "radial_error_max": float(np.max(self.radial_error)),
            "radial_error_mean": float(np.mean(self.radial_error)),
            "matched_velocity_error_max": float(np.max(self.matched_error)),
            "matched_velocity_error_mean": float(np.mean(self.matched_error)),
        }


def agreement(params: PinchGraspParams, gamma: float, *, finger: int = 2,
              f_g: float = APPENDIX_B_F_G, cors=None, n_radial: int = N_RADIAL,
              n_angular: int = N_ANGULAR) -> Agreement:
    """Compare the numeric limit surface (B.13-B.17) with the ellipsoid A_m (B.24)."""
    cors = cor_grid(params.patch_radius) if cors is None else np.asarray(cors, dtype=float)
    numeric = numeric_limit_surface(params, gamma, cors, finger=finger, f_g=f_g,
                                    n_radial=n_radial, n_angular=n_angular)
    a_m = ellipsoid_matrix_local(params, gamma, finger=finger, f_g=f_g)
    radial = np.abs(np.sqrt(np.einsum("ni,ij,nj->n", numeric, a_m, numeric)) - 1.0)
    ellipsoid = limit_surface_wrench(a_m, matched_velocity(cors))
    scales = pad_scales(params, gamma, finger=finger, f_g=f_g)
    matched = np.linalg.norm((numeric - ellipsoid) / scales, axis=1)
    return Agreement(float(gamma), finger, numeric, ellipsoid, radial, matched, scales)


def quadrature_convergence(params: PinchGraspParams, gamma: float, *,
                           f_g: float = APPENDIX_B_F_G,
                           orders=(4, 8, 16, 32, 64), reference_order: int = 256) -> dict:
    """Error of the polar quadrature (n_radial = n, n_angular = 4 n) vs a fine reference.

    Three groups of CORs: inside the patch (l_c < a: the direction field v-hat jumps at
    the COR, so the integrand is singular and the convergence algebraic), outside it
    (analytic integrand: spectral convergence) and at infinity (pure translation: the
    integrand is a polynomial, exact for any n). Errors are max-norms normalised by
    S = [mu f_N, mu f_N, c a mu f_N]. The rate is the least-squares slope of
    log(error) against log(n) for the inside group.
    """
    a = params.patch_radius
    groups = {
        "inside": np.array([[0.3 * a, 0.4], [0.7 * a, 2.0], [0.5 * a, 4.0], [0.9 * a, 5.5]]),
        "outside": np.array([[1.5 * a, 0.4], [3.0 * a, 2.0], [2.0 * a, 4.0], [10 * a, 5.5]]),
        "translation": np.array([[np.inf, 0.3], [-np.inf, 1.3], [np.inf, 4.0]]),
    }
    scales = pad_scales(params, gamma, finger=2, f_g=f_g)
    out = {"gamma": float(gamma), "orders": [int(n) for n in orders],
           "n_angular_per_n_radial": 4, "reference_order": int(reference_order)}
    for name, cors in groups.items():
        reference = numeric_limit_surface(params, gamma, cors, f_g=f_g,
                                          n_radial=reference_order,
                                          n_angular=4 * reference_order)
        errors = []
        for n in orders:
            w = numeric_limit_surface(params, gamma, cors, f_g=f_g, n_radial=n,
                                      n_angular=4 * n)
            errors.append(float(np.max(np.abs((w - reference) / scales))))
        out[name] = errors
    slope = np.polyfit(np.log(np.asarray(orders, float)), np.log(out["inside"]), 1)[0]
    out["inside_rate"] = float(slope)
    return out


# Fig. 4.7: three fingers on one face of the plate, one on the other. The thesis gives no
# numbers; we choose fingers 1-3 at the corners of a triangle around the CM with equal
# normal forces N and finger 4 at the CM with 3 N, so the normal forces and out-of-plane
# moments balance in a horizontal plane (sum_i N_i r_i = 0, gravity neglected). Each pad
# is a uniform-pressure soft finger: s1 = s2 = mu N_i, s3 = c a mu N_i (App. B.2.2).
FOUR_FINGER_NORMAL_FORCES = np.array([2.0, 2.0, 2.0, 6.0])  # [N]
FOUR_FINGER_POSITIONS = np.array([[-0.03, 0.015], [0.0, -0.03], [0.03, 0.015], [0.0, 0.0]])
FOUR_FINGER_MU = 0.5
FOUR_FINGER_RADIUS = 0.01  # patch radius a [m]
FOUR_FINGER_C = 0.63


def four_finger_example() -> tuple[np.ndarray, np.ndarray]:
    """(A (4, 3, 3) in F_i+, r (4, 2) [m]) of the documented Fig. 4.7 grasp."""
    s1 = FOUR_FINGER_MU * FOUR_FINGER_NORMAL_FORCES
    s3 = FOUR_FINGER_C * FOUR_FINGER_RADIUS * s1
    a = np.stack([np.diag([x**-2, x**-2, z**-2]) for x, z in zip(s1, s3)])
    return a, FOUR_FINGER_POSITIONS.copy()


def ellipsoid_mesh(a: np.ndarray, n: int = 24) -> np.ndarray:
    """(n, 2n, 3) points of f^T A f = 1 on a latitude-longitude grid."""
    w, q = np.linalg.eigh(a)
    th, ph = np.meshgrid(np.linspace(0, math.pi, n), np.linspace(0, 2 * math.pi, 2 * n),
                         indexing="ij")
    s = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=-1)
    return s @ (q @ np.diag(w**-0.5) @ q.T)


def four_finger_summary(n_points: int = 400, seed: int = 0) -> dict:
    """Numbers behind Fig. 4.7: each mapped LS inside the composite GLS, and its extents."""
    a, r = four_finger_example()
    gls = GraspLimitSurface(a, r)
    rng = np.random.default_rng(seed)
    max_gauge = []
    for i in range(len(a)):
        w, q = np.linalg.eigh(a[i])
        s = rng.normal(size=(n_points, 3))
        s /= np.linalg.norm(s, axis=1)[:, None]
        local = s @ (q @ np.diag(w**-0.5) @ q.T)
        max_gauge.append(float(np.max(gls.gauge(local @ wrench_map(r[i]).T))))
    boundary = gls.boundary_points(n_points)
    extents = gls.support(np.eye(3))
    return {
        "positions": r.tolist(),
        "normal_forces": FOUR_FINGER_NORMAL_FORCES.tolist(),
        "mu": FOUR_FINGER_MU,
        "patch_radius": FOUR_FINGER_RADIUS,
        "c": FOUR_FINGER_C,
        "max_gauge_of_mapped_ls": max_gauge,
        "boundary_gauge_max_deviation": float(np.max(np.abs(gls.gauge(boundary) - 1.0))),
        "gls_extent_fx_fy_mz": extents.tolist(),
    }


# --------------------------------------------------------------------------------------
# Command
# --------------------------------------------------------------------------------------
