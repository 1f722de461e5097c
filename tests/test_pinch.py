"""Tests of the pinch-grasp contact model (thesis Sec. 4.6, App. B).

Golden values: the thesis' gamma_max ~ 1.279 a (App. B.2.1, f_g = -0.5 N), the closed
forms B.1-B.12 and B.21 evaluated by hand, force/moment balance (B.7, B.8) by numerical
integration of the pressures, the uniform-disc moment 2/3 a mu N, and Gamma (4.10) with
the matrices of B.26 as the reference for the closed-form pinch friction.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

from drake_slide.app.outputs import MARKER
from drake_slide.limit_surface import limit_surface_wrench
from drake_slide.limit_surface_study import agreement, cor_grid, quadrature_convergence
from drake_slide.params import PinchGraspParams
from drake_slide.pinch import (
    PinchGrasp,
    check_grasp_holds,
    ellipsoid_matrix_local,
    gamma_max,
    local_to_plus_rotation,
    min_spring_force,
    numeric_limit_surface,
    pinch_limit_surfaces,
    polar_quadrature,
    pressure_model,
    translation_cors,
)

PARAMS = PinchGraspParams()
A_PATCH = PARAMS.patch_radius
F_G_APPENDIX = -0.5  # App. B evaluates gamma_max with f_g = -0.5 N
# Closed forms of a handful of operations: double-precision rounding only.
CLOSED_RTOL = 1e-12
# The polar Gauss rule integrates polynomials in (x, y) of the degrees used here exactly
# (Gauss-Legendre in r with n >= 2 for r^3, uniform angles for trig polynomials of order
# <= 2), so quadrature of the linear pressures is exact up to rounding.
QUADRATURE_RTOL = 1e-12

SETTINGS = settings(max_examples=40, deadline=None)


def _gamma_max_default() -> float:
    return gamma_max(PARAMS)


# ---------------------------------------------------------------------------------------
# Pressures, gamma_max and the spring bound (B.1-B.12, 4.21)
# ---------------------------------------------------------------------------------------


def test_gamma_max_is_the_thesis_number():
    """App. B.2.1: L_S = 0.05 m, L = 0.17 m, f_g = -0.5 N, S = -7 N gives ~1.279 a."""
    ratio = gamma_max(PARAMS, f_g=F_G_APPENDIX) / A_PATCH
    # The thesis prints 4 significant digits: half a unit of the last digit.
    assert abs(ratio - 1.279) <= 0.0005, f"gamma_max = {ratio:.6f} a, thesis 1.279 a"
    # Exact value: (1 + (0.05 * 7) / (0.5 * 0.17)) / 4 = (1 + 70/17) / 4 = 87/68.
    np.testing.assert_allclose(ratio, 87 / 68, rtol=CLOSED_RTOL, err_msg="B.12 by hand")
    # Table 4.2's own f_g = -m g cos(alpha) = -0.4802 N gives a slightly larger reach.
    np.testing.assert_allclose(
        _gamma_max_default() / A_PATCH, (1 + 0.05 * 7 / (0.049 * 9.8 * 0.17)) / 4,
        rtol=CLOSED_RTOL,
    )


def test_pressure_model_closed_forms():
    """B.1, B.2, B.9-B.11 evaluated by hand at gamma = a / 2, f_g = -0.5 N."""
    gamma = 0.5 * A_PATCH
    model = pressure_model(PARAMS, gamma, f_g=F_G_APPENDIX)
    f_n1 = 0.05 * -7.0 / 0.17
    area = math.pi * A_PATCH**2
    np.testing.assert_allclose(model.f_n1, f_n1, rtol=CLOSED_RTOL, err_msg="B.1")
    np.testing.assert_allclose(model.f_n2, -(F_G_APPENDIX + f_n1), rtol=CLOSED_RTOL,
                               err_msg="B.11")
    np.testing.assert_allclose(model.p1, abs(f_n1) / area, rtol=CLOSED_RTOL, err_msg="B.2")
    np.testing.assert_allclose(model.c2, -(F_G_APPENDIX + f_n1) / area, rtol=CLOSED_RTOL,
                               err_msg="B.9")
    np.testing.assert_allclose(model.k, 4 * F_G_APPENDIX * gamma / (math.pi * A_PATCH**4),
                               rtol=CLOSED_RTOL, err_msg="B.10")


def _pad_points(n: int = 4000) -> np.ndarray:
    """Points covering the closed pad: quadrature nodes plus the rim (incl. point B)."""
    nodes, _ = polar_quadrature(A_PATCH, 20, 64)
    theta = np.linspace(0, 2 * math.pi, n, endpoint=False)
    # Just inside the rim (exactly on it, rounding may put r^2 > a^2: zero pressure).
    rim = (1 - 1e-12) * A_PATCH * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    return np.vstack([nodes, rim, [[0.0, A_PATCH]]])  # and point B itself


@pytest.mark.parametrize("f_g", [F_G_APPENDIX, None], ids=["f_g=-0.5", "table"])
@pytest.mark.parametrize("fraction", [0.0, 0.5, 0.9, 1.0])
def test_p2_nonnegative_up_to_gamma_max(f_g, fraction):
    g_max = gamma_max(PARAMS, f_g=f_g)
    model = pressure_model(PARAMS, fraction * g_max, f_g=f_g)
    p2 = model.pressure_finger2(_pad_points())
    # At gamma_max the minimum is exactly 0 at B = [0, a]: allow rounding of c2 ~ 1e3 Pa.
    assert np.min(p2) >= -1e-9 * model.c2, f"min p2 = {np.min(p2):.3g} Pa at {fraction} g_max"
    np.testing.assert_allclose(model.min_pressure_finger2, np.min(p2), rtol=1e-12,
                               atol=1e-9 * model.c2, err_msg="minimum of p2 is at point B")
    if fraction == 1.0:
        assert abs(model.min_pressure_finger2) <= 1e-9 * model.c2, "p2(B) = 0 at gamma_max"


@pytest.mark.parametrize("excess", [1e-6, 0.01, 0.3])
def test_p2_negative_beyond_gamma_max(excess):
    g = gamma_max(PARAMS, f_g=F_G_APPENDIX) * (1 + excess)
    model = pressure_model(PARAMS, g, f_g=F_G_APPENDIX, check=False)
    assert model.min_pressure_finger2 < 0.0
    assert model.pressure_finger2(np.array([[0.0, A_PATCH]]))[0] < 0.0, "p2(B) < 0"
    with pytest.raises(ValueError, match=r"gamma = .* breaks 'gamma <= gamma_max"):
        pressure_model(PARAMS, g, f_g=F_G_APPENDIX)


@pytest.mark.parametrize("fraction", [0.0, 0.3, 0.7, 1.0])
def test_force_and_moment_balance_by_quadrature(fraction):
    """B.7: f_N1 + f_N2 + f_g = 0 and B.8: m_t1 + m_t2 = 0, integrating the pressures.

    Signs are the thesis': p1 = L_S S / (pi a^2 L) < 0 presses down, p2 > 0 pushes up;
    the moment arm about the CM is y' + gamma (B.5, B.6).
    """
    gamma = fraction * _gamma_max_default()
    f_g = PARAMS.out_of_plane_gravity
    model = pressure_model(PARAMS, gamma)
    nodes, weights = polar_quadrature(A_PATCH, 8, 16)
    p1 = -model.pressure_finger1(nodes)  # signed: finger 1 pushes down
    p2 = model.pressure_finger2(nodes)
    f_n1, f_n2 = weights @ p1, weights @ p2
    arm = nodes[:, 1] + gamma
    m_t1, m_t2 = weights @ (arm * p1), weights @ (arm * p2)
    np.testing.assert_allclose(f_n1, PARAMS.spring_location * PARAMS.spring_load
                               / PARAMS.gripper_arm_length, rtol=QUADRATURE_RTOL,
                               err_msg="B.1")
    np.testing.assert_allclose(f_n2, model.f_n2, rtol=QUADRATURE_RTOL, err_msg="B.4 = B.11")
    np.testing.assert_allclose(f_n1 + f_n2 + f_g, 0.0, atol=QUADRATURE_RTOL * abs(f_n1),
                               err_msg="B.7 force balance")
    np.testing.assert_allclose(m_t1 + m_t2, 0.0, atol=QUADRATURE_RTOL * abs(f_n1) * A_PATCH,
                               err_msg="B.8 moment balance")
    np.testing.assert_allclose(m_t1, f_n1 * gamma, rtol=QUADRATURE_RTOL,
                               atol=1e-15, err_msg="B.5")
    np.testing.assert_allclose(
        m_t2, math.pi * A_PATCH**2 / 4 * (A_PATCH**2 * model.k + 4 * model.c2 * gamma),
        rtol=QUADRATURE_RTOL, atol=1e-15, err_msg="B.6")


def test_polar_quadrature_exactness_and_errors():
    nodes, weights = polar_quadrature(0.02, 6, 12)
    np.testing.assert_allclose(weights.sum(), math.pi * 0.02**2, rtol=1e-14, err_msg="area")
    np.testing.assert_allclose(weights @ nodes[:, 0] ** 2, math.pi * 0.02**4 / 4, rtol=1e-13,
                               err_msg="second moment of the disc")
    np.testing.assert_allclose(weights @ (nodes[:, 0] * nodes[:, 1]), 0.0, atol=1e-20)
    assert np.all(np.hypot(nodes[:, 0], nodes[:, 1]) < 0.02)
    with pytest.raises(ValueError, match="n_radial"):
        polar_quadrature(0.02, 0, 12)
    with pytest.raises(ValueError, match="n_angular"):
        polar_quadrature(0.02, 4, 2)


@pytest.mark.parametrize("fraction", [0.0, 0.25, 0.5, 1.0])
def test_min_spring_force_consistent_with_gamma_max(fraction):
    g_max = _gamma_max_default()
    gamma = fraction * g_max
    s_min = min_spring_force(PARAMS, gamma)
    f_g = PARAMS.out_of_plane_gravity
    np.testing.assert_allclose(s_min, f_g * 0.17 / 0.05 * (4 * gamma / A_PATCH - 1),
                               rtol=CLOSED_RTOL, atol=1e-14, err_msg="Eq. 4.21 by hand")
    # The spring holds the grasp iff S <= S_min(gamma) (both negative); equality at g_max.
    assert PARAMS.spring_load <= s_min * (1 - 1e-12) + 1e-12
    if fraction == 1.0:
        np.testing.assert_allclose(s_min, PARAMS.spring_load, rtol=CLOSED_RTOL,
                                   err_msg="S = S_min(gamma_max)")
    # With exactly S_min the grasp reaches exactly gamma: gamma_max(S_min(gamma)) = gamma.
    if s_min < 0:
        params = PinchGraspParams(spring_load=s_min)
        np.testing.assert_allclose(gamma_max(params), gamma, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(min_spring_force(PARAMS, A_PATCH / 4), 0.0, atol=1e-15,
                               err_msg="no spring needed up to gamma = a/4")


def test_spring_below_bound_raises_naming_it():
    gamma = 0.8 * _gamma_max_default()
    weak = PinchGraspParams(spring_load=0.9 * min_spring_force(PARAMS, gamma))
    with pytest.raises(ValueError, match=r"gamma = .*S <= .*Eq\. 4\.21"):
        check_grasp_holds(weak, gamma)
    with pytest.raises(ValueError, match="gamma"):
        pinch_limit_surfaces(weak, [0.0, gamma])
    with pytest.raises(ValueError, match="gamma"):
        numeric_limit_surface(weak, gamma, [[np.inf, 0.0]])
    check_grasp_holds(PARAMS, gamma)  # the Table 4.2 spring holds it


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: gamma_max(PARAMS, f_g=0.1), "f_g"),
        (lambda: min_spring_force(PARAMS, -0.01), "gamma"),
        (lambda: pressure_model(PARAMS, np.nan), "gamma"),
        (lambda: pinch_limit_surfaces(PARAMS, [0.0, 0.034]), "gamma_max"),
        (lambda: pinch_limit_surfaces(PARAMS, [[0.0, 0.01], [0.05, 0.0]]), "gamma_max"),
        (lambda: pinch_limit_surfaces(PARAMS, [0.0, 0.01, 0.0]), "p_rel has shape"),
        (lambda: pinch_limit_surfaces(PARAMS, [np.nan, 0.01]), "finite"),
        (lambda: numeric_limit_surface(PARAMS, 0.01, [[1.0, 2.0, 3.0]]), "cors"),
        (lambda: numeric_limit_surface(PARAMS, 0.01, [[np.nan, 0.0]]), "cors"),
        (lambda: numeric_limit_surface(PARAMS, 0.01, [[0.01, 0.0]], finger=3), "finger"),
        (lambda: ellipsoid_matrix_local(PARAMS, 0.01, mu=0.0), "mu"),
        (lambda: PinchGrasp(PARAMS, mu=-0.1), "mu"),
        (lambda: PinchGrasp(PARAMS).limit_surfaces([0.04, 0.0]), "gamma_max"),
    ],
)
def test_bad_input_raises(call, match):
    with pytest.raises(ValueError, match=match):
        call()


# ---------------------------------------------------------------------------------------
# Numeric limit surface (B.13-B.17) and its quadrature
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("fraction", [0.0, 0.4, 1.0])
def test_translation_cor_closed_forms(fraction):
    """B.21: m_z* = -mu f_g gamma at (l_c, psi) = (-inf, 0); every pure translation gives
    |f_t| = mu f_N2 (B.18's circle) and lies exactly on the ellipsoid A_m."""
    gamma = fraction * gamma_max(PARAMS, f_g=F_G_APPENDIX)
    mu = PARAMS.mu
    model = pressure_model(PARAMS, gamma, f_g=F_G_APPENDIX)
    star = numeric_limit_surface(PARAMS, gamma, [[-np.inf, 0.0]], f_g=F_G_APPENDIX)[0]
    scale = mu * model.f_n2
    np.testing.assert_allclose(star[2], -mu * F_G_APPENDIX * gamma, rtol=QUADRATURE_RTOL,
                               atol=QUADRATURE_RTOL * scale * A_PATCH, err_msg="B.21")
    np.testing.assert_allclose(star[:2], [scale, 0.0], rtol=QUADRATURE_RTOL,
                               atol=QUADRATURE_RTOL * scale, err_msg="f_x* = mu f_N2")
    psi = np.linspace(0, 2 * math.pi, 13)
    translations = numeric_limit_surface(PARAMS, gamma, translation_cors(psi), f_g=F_G_APPENDIX)
    np.testing.assert_allclose(np.hypot(translations[:, 0], translations[:, 1]), scale,
                               rtol=QUADRATURE_RTOL, err_msg="|f_t| = mu f_N2")
    np.testing.assert_allclose(translations[:, :2],
                               -scale * np.stack([np.cos(psi), np.sin(psi)], 1),
                               atol=QUADRATURE_RTOL * scale, err_msg="friction opposes v")
    a_m = ellipsoid_matrix_local(PARAMS, gamma, f_g=F_G_APPENDIX)
    np.testing.assert_allclose(np.einsum("ni,ij,nj->n", translations, a_m, translations), 1.0,
                               rtol=1e-11, err_msg="translations lie on the ellipsoid (B.22)")


def test_pure_rotation_of_uniform_pad():
    """l_c = 0, uniform p1: f_t = 0 and m_z = -(2/3) a mu |f_N1| (uniform disc)."""
    w = numeric_limit_surface(PARAMS, 0.0, [[0.0, 0.0], [0.0, 1.0]], finger=1)
    f_n1 = abs(pressure_model(PARAMS, 0.0).f_n1)
    np.testing.assert_allclose(w[:, 2], -2 / 3 * A_PATCH * PARAMS.mu * f_n1, rtol=1e-12,
                               err_msg="torsional friction of a uniform disc")
    np.testing.assert_allclose(w[:, :2], 0.0, atol=1e-15)


def test_quadrature_convergence():
    """Error vs a fine reference (n_radial = 128, n_angular = 512) falls as n grows.

    CORs inside the patch make the integrand singular (v-hat jumps at the COR), so the
    convergence is algebraic and not monotone: observed n^-1.6 for n = 4..32 here (n^-1.4
    to n^-2 for other COR sets and ranges), i.e. ~N^-0.8 in the node count N = 4 n^2.
    CORs outside the patch give an analytic integrand (spectral: 1e-15 by n = 16);
    translations are exact for any n. (The reference itself is ~1e-5 off inside.)
    """
    c = quadrature_convergence(PARAMS, 0.8 * _gamma_max_default(), f_g=None,
                               orders=(4, 8, 16, 32), reference_order=128)
    inside, outside = np.array(c["inside"]), np.array(c["outside"])
    assert c["inside_rate"] < -1.0, f"observed inside rate n^{c['inside_rate']:.2f}"
    assert inside[-1] < inside[0] / 20, f"inside errors {inside}"
    assert inside[-1] < 5e-4, "n = 32: better than 5e-4 of mu f_N"
    assert outside[2] < 1e-12, f"outside errors {outside} (spectral)"
    assert np.all(outside[1:] < outside[0])
    assert max(c["translation"]) < 1e-13


@pytest.mark.parametrize("fraction", [0.0, 0.25, 0.5, 0.75, 1.0])
@pytest.mark.parametrize("finger", [1, 2])
def test_ellipsoid_matches_numeric_limit_surface(fraction, finger):
    """Ellipsoid (B.18-B.24, c = 0.63) vs numeric integral over the 24 x 12 COR grid.

    Measured on this grid (24 x 96 nodes): radial error |sqrt(f^T A_m f) - 1| max 0.058
    (gamma = 0; c = 0.63 vs the uniform disc's 2/3 sets this) to 0.085 (gamma_max), mean
    <= 0.025; matched-velocity error |S^-1 (f - Gamma(v))| max 0.17-0.196, mean <= 0.071.
    The bounds are those plus ~10 %; the quadrature contributes < 1e-3.
    """
    gamma = fraction * gamma_max(PARAMS, f_g=F_G_APPENDIX)
    result = agreement(PARAMS, gamma, finger=finger, f_g=F_G_APPENDIX)
    assert result.numeric.shape == (len(cor_grid(A_PATCH)), 3)
    assert np.max(result.radial_error) <= 0.095
    assert np.mean(result.radial_error) <= 0.03
    assert np.max(result.matched_error) <= 0.22
    assert np.mean(result.matched_error) <= 0.08
    # Independent recomputation of the radial metric from the public functions.
    cors = cor_grid(A_PATCH)
    f = numeric_limit_surface(PARAMS, gamma, cors, finger=finger, f_g=F_G_APPENDIX)
    a_m = ellipsoid_matrix_local(PARAMS, gamma, finger=finger, f_g=F_G_APPENDIX)
    np.testing.assert_allclose(np.abs(np.sqrt(np.einsum("ni,ij,nj->n", f, a_m, f)) - 1),
                               result.radial_error, rtol=1e-12, atol=1e-15)


def test_ellipsoid_deformation_structure():
    """A_m = D^-1 A_e D^-T with D = [[1, 0, kappa], [0, 1, 0], [0, 0, 1]] (B.23-B.24)."""
    gamma = 0.6 * A_PATCH
    f_g = F_G_APPENDIX
    model = pressure_model(PARAMS, gamma, f_g=f_g)
    s1 = PARAMS.mu * model.f_n2
    s3 = PARAMS.moment_constant * A_PATCH * s1
    kappa = -f_g * gamma / model.f_n2
    d = np.array([[1.0, 0.0, kappa], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    a_e = np.diag([s1**-2, s1**-2, s3**-2])
    expected = np.linalg.inv(d) @ a_e @ np.linalg.inv(d).T
    np.testing.assert_allclose(ellipsoid_matrix_local(PARAMS, gamma, f_g=f_g), expected,
                               rtol=CLOSED_RTOL, err_msg="B.24")
    a1 = ellipsoid_matrix_local(PARAMS, gamma, finger=1, f_g=f_g)
    s1_1 = PARAMS.mu * abs(model.f_n1)
    np.testing.assert_allclose(
        a1, np.diag([s1_1**-2, s1_1**-2, (PARAMS.moment_constant * A_PATCH * s1_1) ** -2]),
        rtol=CLOSED_RTOL, err_msg="A1 = A(0) with f_N1")
    g_ad = InitializeAutoDiff(np.array([gamma])).ravel()[0]
    a_ad = ellipsoid_matrix_local(PARAMS, g_ad, f_g=f_g)
    np.testing.assert_allclose(ExtractValue(a_ad), expected, rtol=CLOSED_RTOL)
    h = 1e-7 * A_PATCH
    fd = (ellipsoid_matrix_local(PARAMS, gamma + h, f_g=f_g)
          - ellipsoid_matrix_local(PARAMS, gamma - h, f_g=f_g)) / (2 * h)
    grad = np.vectorize(lambda e: e.derivatives()[0] if hasattr(e, "derivatives") else 0.0,
                        otypes=[float])(a_ad)
    np.testing.assert_allclose(grad, fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


# ---------------------------------------------------------------------------------------
# Finger matrices in F+ (B.25, B.26) and the closed-form pinch friction
# ---------------------------------------------------------------------------------------


def _rot3(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_local_frame_axes():
    """B.25: y' points from the CM to the finger, x' = y' turned by -90 deg."""
    for phi in (0.0, 0.7, math.pi / 2, 2.5, -2.0):
        p = 0.02 * np.array([math.cos(phi), math.sin(phi)])
        rot = local_to_plus_rotation(p)
        np.testing.assert_allclose(rot @ np.array([p[0], p[1], 0.0]) / 0.02, [0, 1, 0],
                                   atol=1e-15, err_msg="y' along p_rel")
        np.testing.assert_allclose(rot @ np.array([math.sin(phi), -math.cos(phi), 0.0]),
                                   [1, 0, 0], atol=1e-15, err_msg="x' = (sin phi, -cos phi)")
        np.testing.assert_allclose(rot @ rot.T, np.eye(3), atol=1e-15)
    # Finger on the +y axis: F' and F+ coincide, A2 = A_m(gamma).
    gamma = 0.02
    _, a2 = pinch_limit_surfaces(PARAMS, [0.0, gamma])
    a_m = ellipsoid_matrix_local(PARAMS, gamma)
    np.testing.assert_allclose(a2, a_m, rtol=CLOSED_RTOL, atol=1e-15 * np.abs(a_m).max())


gammas = st.floats(0.0, 0.999)
angles = st.floats(-math.pi, math.pi)
vel = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).filter(
    lambda v: np.linalg.norm(v) > 1e-3)


@SETTINGS
@given(frac=gammas, phi=angles, v=vel, turn=angles)
def test_a2_rotates_with_the_finger_direction(frac, phi, v, turn):
    """Rotating p_rel by R rotates A2 (B.25) and the friction: f(R p, R v) = R f(p, v)."""
    gamma = frac * _gamma_max_default()
    p = gamma * np.array([math.cos(phi), math.sin(phi)])
    v = np.array(v) * np.array([1.0, 1.0, 40.0])  # omega ~ v / a
    rot = _rot3(turn)
    p_turned = rot[:2, :2] @ p
    a1, a2 = pinch_limit_surfaces(PARAMS, p)
    a1_t, a2_t = pinch_limit_surfaces(PARAMS, p_turned)
    np.testing.assert_allclose(a2_t, rot @ a2 @ rot.T, rtol=1e-10,
                               atol=1e-10 * np.abs(a2).max(), err_msg="A2(R p) = R A2 R^T")
    np.testing.assert_allclose(a1_t, a1, rtol=CLOSED_RTOL, err_msg="A1 is isotropic")
    pinch = PinchGrasp(PARAMS)
    f = pinch.friction_wrench(p, v)
    np.testing.assert_allclose(pinch.friction_wrench(p_turned, rot @ v), rot @ f, rtol=1e-10,
                               atol=1e-12, err_msg="friction rotates with the finger")


@SETTINGS
@given(frac=gammas, phi=angles, v=vel, mu=st.floats(0.05, 0.6))
def test_pinch_friction_equals_gamma_with_b26_matrices(frac, phi, v, mu):
    """PinchGrasp.friction_wrench = Gamma(A1, v) + Gamma(A2, v) (4.10 with B.26)."""
    gamma = frac * _gamma_max_default()
    p = gamma * np.array([math.cos(phi), math.sin(phi)])
    v = np.array(v) * np.array([1.0, 1.0, 40.0])
    pinch = PinchGrasp(PARAMS, mu=mu)
    a1, a2 = pinch.limit_surfaces(p)
    expected = limit_surface_wrench(a1, v) + limit_surface_wrench(a2, v)
    np.testing.assert_allclose(pinch.friction_wrench(p, v), expected, rtol=1e-10,
                               atol=1e-12, err_msg="closed form vs Gamma with B.26 matrices")


def test_pinch_friction_vectorised_and_autodiff():
    rng = np.random.default_rng(4)
    n = 200
    radius = rng.uniform(0, 0.99 * _gamma_max_default(), n)
    phi = rng.uniform(-math.pi, math.pi, n)
    p = np.stack([radius * np.cos(phi), radius * np.sin(phi)], 1)
    p[0] = 0.0  # the finger at the CM (gamma = 0) is a valid grasp
    v = rng.normal(size=(n, 3)) * [0.1, 0.1, 4.0]
    pinch = PinchGrasp(PARAMS)
    batch = pinch.friction_wrench(p, v)
    single = np.array([pinch.friction_wrench(p[i], v[i]) for i in range(n)])
    np.testing.assert_allclose(batch, single, rtol=1e-12, atol=1e-15,
                               err_msg="vectorised vs per-sample (Python-float fast path)")
    a1, a2 = pinch_limit_surfaces(PARAMS, p)
    reference = limit_surface_wrench(a1, v) + limit_surface_wrench(a2, v)
    np.testing.assert_allclose(batch, reference, rtol=1e-10, atol=1e-12)
    # The total friction of a pure translation is the largest tangential force.
    f = pinch.friction_wrench(p[1], np.array([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(np.hypot(f[0], f[1]), pinch.max_friction_force, rtol=1e-12)
    # AutoDiff through p_rel and v gives the finite-difference Jacobian.
    x0 = np.concatenate([p[3], v[3]])
    x_ad = InitializeAutoDiff(x0).ravel()
    f_ad = pinch.friction_wrench(x_ad[:2], x_ad[2:])
    np.testing.assert_allclose(ExtractValue(f_ad).ravel(), batch[3], rtol=1e-13)
    h = 1e-7
    fd = np.stack([(pinch.friction_wrench((x0 + h * e)[:2], (x0 + h * e)[2:])
                    - pinch.friction_wrench((x0 - h * e)[:2], (x0 - h * e)[2:])) / (2 * h)
                   for e in np.eye(5)], axis=1)
    np.testing.assert_allclose(ExtractGradient(f_ad), fd, rtol=1e-5,
                               atol=1e-5 * np.abs(fd).max())


def test_pinch_limit_surfaces_autodiff_in_p_rel():
    p = np.array([0.012, -0.007])
    p_ad = InitializeAutoDiff(p).ravel()
    a1_ad, a2_ad = pinch_limit_surfaces(PARAMS, p_ad)
    _, a2 = pinch_limit_surfaces(PARAMS, p)
    np.testing.assert_allclose(ExtractValue(a2_ad), a2, rtol=1e-13)
    h = 1e-9
    for k in range(2):
        e = np.eye(2)[k] * h
        fd = (pinch_limit_surfaces(PARAMS, p + e)[1] - pinch_limit_surfaces(PARAMS, p - e)[1])
        fd /= 2 * h
        grad = np.vectorize(lambda x, k=k: x.derivatives()[k] if hasattr(x, "derivatives")
                            and x.derivatives().size else 0.0, otypes=[float])(a2_ad)
        np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-5 * np.abs(fd).max(),
                                   err_msg=f"dA2/dp_{'xy'[k]}")


def test_grasp_limit_surface_of_the_pinch():
    """The pinch GLS has the force extent mu (|f_N1| + f_N2) and contains the required
    wrench of gentle accelerations only."""
    pinch = PinchGrasp(PARAMS)
    gls = pinch.grasp_limit_surface([0.0, 0.0])
    f_max = pinch.max_friction_force
    np.testing.assert_allclose(gls.gauge(np.array([[f_max, 0.0, 0.0], [0.0, f_max, 0.0]])),
                               1.0, rtol=1e-10)
    off = pinch.grasp_limit_surface([0.01, 0.02])
    assert bool(off.contains(np.array([0.5 * f_max, 0.0, 0.0])))
    assert not bool(off.contains(np.array([1.01 * f_max, 0.0, 0.0])))


def test_limit_surface_cli_writes_the_report(tmp_path, capsys):
    """``drake-slide limit-surface``: summary.json + 3 PNGs, no temporary files left, and
    the reported numbers are the ones the functions above compute."""
    import json

    from drake_slide.app import cli

    out = tmp_path / "ls"
    assert cli.main(["limit-surface", "--out", str(out), "--json", "--gammas", "2"]) == 0
    printed = json.loads(capsys.readouterr().out)
    files = sorted(p.name for p in out.iterdir() if p.name != MARKER)
    assert files == sorted(["summary.json", "figB3_numeric_vs_ellipsoid.png",
                            "figB4_cor_on_y_axis.png", "fig4_7_four_finger_gls.png"])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["agreement"] == printed["agreement"]
    np.testing.assert_allclose(summary["gamma_max_over_a"], 87 / 68, rtol=1e-12)
    rows = {(r["finger"], round(r["gamma_over_a"], 6)): r for r in summary["agreement"]}
    top = rows[(2, round(87 / 68, 6))]
    direct = agreement(PARAMS, gamma_max(PARAMS, f_g=F_G_APPENDIX), finger=2,
                       f_g=F_G_APPENDIX)
    np.testing.assert_allclose(top["radial_error_max"], np.max(direct.radial_error),
                               rtol=1e-12)
    assert summary["quadrature_convergence"]["inside_rate"] < -1.0
    assert max(summary["four_finger_fig4_7"]["max_gauge_of_mapped_ls"]) < 1.0
    for png in out.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_limit_surface_cli_rejects_bad_arguments(tmp_path, capsys):
    from drake_slide.app import cli

    assert cli.main(["limit-surface", "--out", str(tmp_path), "--f-g", "0.3"]) == 2
    assert "f_g" in capsys.readouterr().err
    assert cli.main(["limit-surface", "--out", str(tmp_path), "--gammas", "1"]) == 2
    assert not any(tmp_path.iterdir()), "nothing written on bad input"


def test_friction_wrench_of_a_zero_twist_is_refused():
    """Coulomb friction of a zero relative twist is set-valued: the one-sample path says so
    (it raised ZeroDivisionError before) instead of returning a direction it cannot know."""
    pinch = PinchGrasp(PARAMS)
    with pytest.raises(ValueError, match=r"v = \[0, 0, 0\] has no direction"):
        pinch.friction_wrench(np.array([0.01, 0.02]), np.zeros(3))
    # A tiny twist (its quadratic form underflows) has the direction of a large one.
    tiny = pinch.friction_wrench(np.array([0.01, 0.02]), np.array([1e-300, 0.0, 3e-300]))
    np.testing.assert_allclose(
        tiny, pinch.friction_wrench(np.array([0.01, 0.02]), np.array([1.0, 0.0, 3.0])),
        rtol=1e-12)
