"""Tests of ellipsoidal limit surfaces and the grasp limit surface (thesis Sec. 4.3).

Golden values are independent computations in the test: the closed-form support function
sqrt(v^T A^-1 v), explicit cross products for G (4.11), random points on the surface for
the maximum-work inequality, central finite differences for derivatives, and the
single-ellipsoid test f^T A f for a one-contact GLS.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

from drake_slide.limit_surface import (
    GraspLimitSurface,
    inverse_wrench_map,
    is_sticking,
    limit_surface_value,
    limit_surface_wrench,
    sliding_direction,
    wrench_map,
)

# Tolerances. Gamma, the quadratic form and the gauge are a few dozen floating-point
# operations on matrices with condition number <= 1e4 (the strategy below), so rounding
# is bounded by ~cond * 1e-16.
ROUND_RTOL = 1e-10
# The gauge is solved by Newton to a decrement of 1e-12 relative: its value is accurate to
# ~1e-12 and its normal to ~1e-6 (square root of the decrement), far below these checks.
GAUGE_ATOL = 1e-9
# The maximising normal u* of one wrench solved alone vs in a batch: both stop at the same
# decrement tolerance, so they agree to ~sqrt(1e-12) at worst (quadratic convergence
# usually gives ~1e-15).
NORMAL_RTOL = 1e-6
# Central differences with a step h relative to the input size: truncation O(h^2) ~ 1e-12,
# rounding O(eps / h) ~ 1e-10 for h = 1e-6; 1e-6 relative leaves margin for curvature.
FD_STEP = 1e-6
FD_RTOL = 1e-6

SETTINGS = settings(max_examples=40, deadline=None)


def _rotation(angles) -> np.ndarray:
    a, b, c = angles
    rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    rx = np.array([[1, 0, 0], [0, np.cos(c), -np.sin(c)], [0, np.sin(c), np.cos(c)]])
    return rz @ ry @ rx


@st.composite
def spd_matrices(draw):
    """Random SPD A = Q diag(lambda) Q^T, eigenvalues in [1e-2, 1e2] (cond <= 1e4)."""
    logs = draw(st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3))
    angles = draw(st.lists(st.floats(-np.pi, np.pi), min_size=3, max_size=3))
    q = _rotation(angles)
    a = q @ np.diag(10.0 ** np.array(logs)) @ q.T
    return 0.5 * (a + a.T)


@st.composite
def velocities(draw):
    v = np.array(draw(st.lists(st.floats(-10.0, 10.0), min_size=3, max_size=3)))
    if np.linalg.norm(v) < 1e-3:
        v = v + np.array([1e-3, 0.0, 0.0])
    return v


def _surface_points(a: np.ndarray, n: int, rng) -> np.ndarray:
    """n random points with f^T A f = 1: f = A^-1/2 s for unit s."""
    w, q = np.linalg.eigh(a)
    s = rng.normal(size=(n, 3))
    s /= np.linalg.norm(s, axis=1)[:, None]
    return s @ (q @ np.diag(w**-0.5) @ q.T)


# ---------------------------------------------------------------------------------------
# Gamma (Eq. 4.10)
# ---------------------------------------------------------------------------------------


@SETTINGS
@given(a=spd_matrices(), v=velocities())
def test_gamma_on_surface_and_maximum_work(a, v):
    f = limit_surface_wrench(a, v)
    np.testing.assert_allclose(f @ a @ f, 1.0, rtol=ROUND_RTOL, err_msg="f^T A f = 1 (4.6)")
    np.testing.assert_allclose(limit_surface_value(a, f), 1.0, rtol=ROUND_RTOL)
    # Maximum work (4.7): the surface normal A f is parallel to v, same sense.
    normal = a @ f
    np.testing.assert_allclose(
        normal / np.linalg.norm(normal), v / np.linalg.norm(v), atol=ROUND_RTOL * 10,
        err_msg="v parallel to A Gamma(v)",
    )
    # v . Gamma(v) is the support function sqrt(v^T A^-1 v) of the ellipsoid ...
    support = np.sqrt(v @ np.linalg.solve(a, v))
    np.testing.assert_allclose(v @ f, support, rtol=ROUND_RTOL, err_msg="v . Gamma(v)")
    # ... and no point of the surface does more work along v.
    others = _surface_points(a, 2000, np.random.default_rng(0))
    assert np.max(others @ v) <= v @ f * (1 + ROUND_RTOL), "Gamma(v) maximises v . f"


@SETTINGS
@given(a=spd_matrices(), v=velocities(), log_scale=st.floats(-6.0, 6.0))
def test_gamma_is_zero_homogeneous_and_inverted_by_sliding_direction(a, v, log_scale):
    f = limit_surface_wrench(a, v)
    np.testing.assert_allclose(
        limit_surface_wrench(a, 10.0**log_scale * v), f, rtol=ROUND_RTOL, atol=1e-14,
        err_msg="Gamma(lambda v) = Gamma(v) for lambda > 0",
    )
    np.testing.assert_allclose(
        sliding_direction(a, f), v / np.linalg.norm(v), atol=ROUND_RTOL * 10,
        err_msg="sliding_direction(Gamma(v)) = v / |v|",
    )
    # Off-surface wrenches along the same ray give the same direction (radial projection).
    np.testing.assert_allclose(sliding_direction(a, 0.3 * f), v / np.linalg.norm(v),
                               atol=ROUND_RTOL * 10)


def test_gamma_reverses_with_velocity():
    a = np.diag([4.0, 1.0, 100.0])
    v = np.array([0.3, -1.0, 0.02])
    np.testing.assert_allclose(limit_surface_wrench(a, -v), -limit_surface_wrench(a, v),
                               rtol=1e-15, err_msg="Gamma is odd")
    # Closed form on a diagonal A: Gamma(e_x) = [1/sqrt(A_xx), 0, 0].
    np.testing.assert_allclose(limit_surface_wrench(a, [2.0, 0.0, 0.0]), [0.5, 0.0, 0.0],
                               rtol=1e-15)


def test_gamma_vectorised_over_1e5_velocities():
    """(1e5, 3) in one call equals the per-row results (on a seeded subset of 500 rows, the
    full per-row loop would cost seconds) and an independent batched solve."""
    rng = np.random.default_rng(42)
    m = rng.normal(size=(3, 3))
    a = m @ m.T + 0.2 * np.eye(3)
    v = rng.normal(size=(100_000, 3))
    f = limit_surface_wrench(a, v)
    assert f.shape == v.shape
    binv_v = np.linalg.solve(a, v.T).T
    expected = binv_v / np.sqrt(np.sum(v * binv_v, axis=1))[:, None]
    np.testing.assert_allclose(f, expected, rtol=ROUND_RTOL, atol=1e-13,
                               err_msg="vectorised vs batched solve")
    rows = np.concatenate([[0, 99_999], rng.choice(100_000, 498, replace=False)])
    per_row = np.array([limit_surface_wrench(a, v[i]) for i in rows])
    np.testing.assert_allclose(f[rows], per_row, rtol=1e-14, atol=1e-15,
                               err_msg="vectorised vs per-row")


def test_gamma_broadcasts_per_row_matrices():
    rng = np.random.default_rng(7)
    m = rng.normal(size=(50, 3, 3))
    a = m @ np.swapaxes(m, 1, 2) + 0.1 * np.eye(3)
    v = rng.normal(size=(50, 3))
    f = limit_surface_wrench(a, v)
    for i in (0, 17, 49):
        np.testing.assert_allclose(f[i], limit_surface_wrench(a[i], v[i]), rtol=1e-13)
    np.testing.assert_array_equal(is_sticking(a, 0.999 * f), np.ones(50, bool))
    np.testing.assert_array_equal(is_sticking(a, 1.001 * f), np.zeros(50, bool))


def _gamma_jacobian(a, v):
    """dGamma/dv = B / s - (B v)(B v)^T / s^3 with B = A^-1, s = sqrt(v^T B v)."""
    b = np.linalg.inv(a)
    bv = b @ v
    s = np.sqrt(v @ bv)
    return b / s - np.outer(bv, bv) / s**3


def _central_difference(func, x, step=FD_STEP):
    x = np.asarray(x, dtype=float)
    cols = []
    for k in range(x.size):
        e = np.zeros(x.size)
        e[k] = step
        e = e.reshape(x.shape)
        cols.append((np.ravel(func(x + e)) - np.ravel(func(x - e))) / (2 * step))
    return np.stack(cols, axis=-1)


@SETTINGS
@given(a=spd_matrices(), v=velocities())
def test_gamma_autodiff_in_v(a, v):
    v_ad = InitializeAutoDiff(v).ravel()
    f_ad = limit_surface_wrench(a, v_ad)
    np.testing.assert_allclose(ExtractValue(f_ad).ravel(), limit_surface_wrench(a, v),
                               rtol=1e-14, atol=1e-15, err_msg="AutoDiff values")
    jac = ExtractGradient(f_ad)
    np.testing.assert_allclose(jac, _gamma_jacobian(a, v), rtol=1e-9,
                               atol=1e-9 * np.abs(jac).max(), err_msg="dGamma/dv closed form")
    fd = _central_difference(lambda x: limit_surface_wrench(a, x), v,
                             step=FD_STEP * np.linalg.norm(v))  # relative: Gamma is 0-homog.
    np.testing.assert_allclose(jac, fd, rtol=FD_RTOL, atol=FD_RTOL * np.abs(fd).max(),
                               err_msg="dGamma/dv vs finite differences")


def test_gamma_autodiff_in_a_and_batched():
    rng = np.random.default_rng(3)
    m = rng.normal(size=(3, 3))
    a = m @ m.T + 0.5 * np.eye(3)
    v = rng.normal(size=3)
    a_ad = InitializeAutoDiff(a.ravel()).reshape(3, 3)
    f_ad = limit_surface_wrench(a_ad, v)
    np.testing.assert_allclose(ExtractValue(f_ad).ravel(), limit_surface_wrench(a, v),
                               rtol=1e-13)

    def gamma_of_entries(x):
        return limit_surface_wrench(x.reshape(3, 3), v)

    # Perturbing single entries breaks symmetry, so this compares derivatives w.r.t. the
    # unconstrained entries; the adjugate inverse used for AutoDiff does not need symmetry.
    fd = _central_difference(lambda x: _gamma_unsymmetric(x.reshape(3, 3), v), a.ravel())
    np.testing.assert_allclose(ExtractGradient(f_ad), fd, rtol=FD_RTOL, atol=1e-7,
                               err_msg="dGamma/dA vs finite differences")
    assert gamma_of_entries(a.ravel()).shape == (3,)
    # A batch of AutoDiff velocities (N, 3) with a float matrix.
    vs = rng.normal(size=(4, 3))
    vs_ad = InitializeAutoDiff(vs.ravel()).reshape(4, 3)
    np.testing.assert_allclose(ExtractValue(limit_surface_wrench(a, vs_ad)).reshape(4, 3),
                               limit_surface_wrench(a, vs), rtol=1e-14)


def _gamma_unsymmetric(a, v):
    w = np.linalg.solve(a, v)
    return w / np.sqrt(v @ w)


@pytest.mark.parametrize(
    "a, match",
    [
        (-np.eye(3), "positive definite"),
        (np.array([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]), "positive definite"),
        (np.diag([1.0, 1.0, 0.0]), "positive definite"),
        (np.array([[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]), "symmetric"),
        (np.full((3, 3), np.nan), "finite"),
        (np.diag([1.0, np.inf, 1.0]), "finite"),
        (np.eye(2), r"shape \(2, 2\)"),
        (np.ones((3, 4)), "shape"),
    ],
)
def test_bad_matrix_raises(a, match):
    with pytest.raises(ValueError, match=match):
        limit_surface_wrench(a, [1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=match):
        is_sticking(a, [0.1, 0.0, 0.0])


@pytest.mark.parametrize(
    "v, match",
    [
        (np.zeros(3), "v != 0"),
        (np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]), r"v\[1\].*v != 0"),
        (np.array([np.nan, 0.0, 0.0]), "finite"),
        (np.array([1.0, np.inf, 0.0]), "finite"),
        (np.ones(2), r"shape \(2,\)"),
        (np.ones((4, 2)), r"shape \(4, 2\)"),
    ],
)
def test_bad_velocity_raises(v, match):
    with pytest.raises(ValueError, match=match):
        limit_surface_wrench(np.eye(3), v)


def test_sliding_direction_bad_input():
    with pytest.raises(ValueError, match="f != 0"):
        sliding_direction(np.eye(3), np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        sliding_direction(np.eye(3), [np.nan, 1.0, 0.0])


def test_autodiff_scalar_reductions():
    """A single (3,) AutoDiff vector reduces to an AutoDiffXd scalar (not an array):
    limit_surface_value, is_sticking and sliding_direction must still work."""
    a = np.diag([2.0, 3.0, 50.0])
    f_ad = InitializeAutoDiff(np.array([0.3, 0.2, 0.05])).ravel()
    value = limit_surface_value(a, f_ad)
    np.testing.assert_allclose(value.value(), 0.3**2 * 2 + 0.2**2 * 3 + 0.05**2 * 50,
                               rtol=1e-15)
    np.testing.assert_allclose(value.derivatives(), 2 * a @ np.array([0.3, 0.2, 0.05]),
                               rtol=1e-15, err_msg="d(f^T A f)/df = 2 A f")
    assert bool(is_sticking(a, f_ad)) is True
    d = sliding_direction(a, f_ad)
    np.testing.assert_allclose(ExtractValue(d).ravel(), sliding_direction(a, ExtractValue(
        f_ad).ravel()), rtol=1e-15)


# ---------------------------------------------------------------------------------------
# G(r) (Eq. 4.11)
# ---------------------------------------------------------------------------------------


@SETTINGS
@given(r=st.lists(st.floats(-0.2, 0.2), min_size=2, max_size=2),
       f=st.lists(st.floats(-5.0, 5.0), min_size=3, max_size=3))
def test_wrench_map_is_the_moment_transfer(r, f):
    r, f = np.array(r), np.array(f)
    mapped = wrench_map(r) @ f
    moment = f[2] + np.cross(np.append(r, 0.0), np.append(f[:2], 0.0))[2]
    np.testing.assert_allclose(mapped, [f[0], f[1], moment], rtol=1e-14, atol=1e-15,
                               err_msg="G f = [f_x, f_y, m_z + r x f]")
    np.testing.assert_allclose(inverse_wrench_map(r) @ mapped, f, rtol=1e-13, atol=1e-14,
                               err_msg="G^-1 G = I")


def test_wrench_map_batched_pose_and_autodiff():
    r = np.array([[0.01, 0.02, 0.3], [-0.03, 0.0, 0.0]])  # [x, y, theta] rows: theta unused
    g = wrench_map(r)
    assert g.shape == (2, 3, 3)
    np.testing.assert_array_equal(g[0], wrench_map(r[0, :2]))
    r_ad = InitializeAutoDiff(np.array([0.01, 0.02])).ravel()
    g_ad = wrench_map(r_ad)
    np.testing.assert_allclose(ExtractValue(g_ad[2]).ravel(), [-0.02, 0.01, 1.0])
    np.testing.assert_allclose(ExtractGradient(g_ad[2, :2]), [[0.0, -1.0], [1.0, 0.0]])
    with pytest.raises(ValueError, match="shape"):
        wrench_map(np.ones(4))
    with pytest.raises(ValueError, match="finite"):
        wrench_map([np.nan, 0.0])


# ---------------------------------------------------------------------------------------
# Grasp limit surface (Eq. 4.12)
# ---------------------------------------------------------------------------------------


def _soft_finger_matrix(normal_force: float, mu: float = 0.5, radius: float = 0.01,
                        c: float = 0.63) -> np.ndarray:
    """Uniform-pressure soft-finger ellipsoid: s1 = s2 = mu N, s3 = c a mu N (App. B.2.2)."""
    s1 = mu * normal_force
    return np.diag([s1**-2, s1**-2, (c * radius * s1) ** -2])


# Fig. 4.7: three fingers on one face of the plate, one on the other. The thesis gives no
# numbers; we choose fingers 1-3 at the corners of a triangle with equal normal forces N
# and finger 4 at the CM with 3N, so normal forces and out-of-plane moments balance
# (horizontal plane, gravity neglected): sum_i N_i r_i = 0.
FOUR_FINGER_N = 2.0
FOUR_FINGER_R = np.array([[-0.03, 0.015], [0.0, -0.03], [0.03, 0.015], [0.0, 0.0]])
FOUR_FINGER_A = np.stack([_soft_finger_matrix(FOUR_FINGER_N)] * 3
                         + [_soft_finger_matrix(3 * FOUR_FINGER_N)])


@pytest.fixture(scope="module")
def four_finger() -> GraspLimitSurface:
    return GraspLimitSurface(FOUR_FINGER_A, FOUR_FINGER_R)


def _random_gls(rng, n: int) -> GraspLimitSurface:
    a = []
    for _ in range(n):
        m = rng.normal(size=(3, 3)) * rng.uniform(0.2, 5.0, size=3)
        a.append(m @ m.T + 0.05 * np.eye(3))
    return GraspLimitSurface(np.array(a), rng.normal(size=(n, 2)) * 0.05)


GLS_CASES = ["four_finger", "random1", "random2", "random4"]


def _gls_case(name, four_finger):
    if name == "four_finger":
        return four_finger
    return _random_gls(np.random.default_rng(int(name[-1])), int(name[-1]))


def test_four_finger_balance_is_as_documented():
    normal = np.array([FOUR_FINGER_N] * 3 + [3 * FOUR_FINGER_N])
    np.testing.assert_allclose(normal[:3].sum(), normal[3], err_msg="force balance")
    np.testing.assert_allclose(normal[:3] @ FOUR_FINGER_R[:3], [0.0, 0.0], atol=1e-15,
                               err_msg="out-of-plane moment balance")


@pytest.mark.parametrize("name", GLS_CASES)
def test_gls_boundary_points_have_gauge_one(name, four_finger):
    gls = _gls_case(name, four_finger)
    points = gls.boundary_points(400)
    np.testing.assert_allclose(gls.gauge(points), 1.0, atol=GAUGE_ATOL,
                               err_msg=f"{name}: gauge of boundary points")
    assert np.all(gls.contains(0.99 * points)), f"{name}: 0.99 x boundary is inside"
    assert not np.any(gls.contains(1.01 * points)), f"{name}: 1.01 x boundary is outside"


@pytest.mark.parametrize("name", GLS_CASES)
def test_gls_support_and_sliding_wrench(name, four_finger):
    """sliding_wrench(u) = sum_i G_i Gamma_i(G_i^T u) and u . sliding_wrench(u) = h(u)."""
    gls = _gls_case(name, four_finger)
    rng = np.random.default_rng(11)
    u = rng.normal(size=(20, 3)) / gls.scale
    expected = sum(
        limit_surface_wrench(gls.A[i], u @ wrench_map(gls.r[i])) @ wrench_map(gls.r[i]).T
        for i in range(gls.n_contacts)
    )
    np.testing.assert_allclose(gls.sliding_wrench(u), expected, rtol=1e-12,
                               err_msg=f"{name}: Minkowski sum of per-contact Gamma")
    np.testing.assert_allclose(np.sum(u * expected, axis=1), gls.support(u), rtol=1e-12,
                               err_msg=f"{name}: Euler identity u . grad h(u) = h(u)")


@pytest.mark.parametrize("name", GLS_CASES)
def test_gauge_is_homogeneous_and_handles_zero(name, four_finger):
    """gauge(lambda f) = lambda gauge(f) down to 1e-18 (tiny wrenches once failed to
    converge), and zero rows give 0 without stalling the Newton loop of the others."""
    gls = _gls_case(name, four_finger)
    f = gls.boundary_points(50) * np.random.default_rng(5).uniform(0.1, 2.0, (50, 1))
    base = gls.gauge(f)
    for scale in (1e-18, 1e-9, 1e3):
        np.testing.assert_allclose(gls.gauge(scale * f), scale * base, rtol=1e-9,
                                   err_msg=f"{name}: gauge({scale:g} f)")
    with_zero = np.vstack([f[:5], np.zeros((2, 3)), f[5:10]])
    result = gls.solve_gauge(with_zero)
    np.testing.assert_array_equal(result.gauge[5:7], [0.0, 0.0])
    np.testing.assert_array_equal(result.normal[5:7], np.zeros((2, 3)))
    np.testing.assert_allclose(result.gauge[[0, 1, 2, 3, 4, 7, 8, 9, 10, 11]], base[:10],
                               rtol=1e-12)
    assert result.iterations < 20, f"{name}: Newton took {result.iterations} iterations"
    assert gls.solve_gauge(np.zeros((3, 3))).iterations == 0


@pytest.mark.parametrize("name", GLS_CASES)
def test_gauge_converges_quickly_on_random_wrenches(name, four_finger):
    gls = _gls_case(name, four_finger)
    f = np.random.default_rng(8).normal(size=(2000, 3)) * gls.scale
    result = gls.solve_gauge(f)
    assert result.iterations < 20, f"{name}: {result.iterations} Newton iterations"
    # The maximiser is feasible (h(u*) = 1) and attains the gauge (u* . f = gauge).
    np.testing.assert_allclose(gls.support(result.normal), 1.0, rtol=1e-12)
    np.testing.assert_allclose(np.sum(result.normal * f, axis=1), result.gauge, rtol=1e-12)
    # Weak duality against random feasible normals: no u with h(u) = 1 does better.
    u = np.random.default_rng(9).normal(size=(3000, 3)) / gls.scale
    u /= gls.support(u)[:, None]
    assert np.all(np.max(f @ u.T, axis=1) <= result.gauge * (1 + 1e-12) + 1e-15)


@pytest.mark.parametrize("name", GLS_CASES)
def test_gauge_gradient_matches_finite_differences(name, four_finger):
    gls = _gls_case(name, four_finger)
    rng = np.random.default_rng(13)
    f = gls.boundary_points(7) * rng.uniform(0.3, 1.5, (7, 1))
    normals = gls.solve_gauge(f).normal
    for i in range(len(f)):
        step = FD_STEP * np.linalg.norm(f[i])
        fd = _central_difference(lambda x: gls.gauge(x), f[i], step=step).ravel()
        np.testing.assert_allclose(normals[i], fd, rtol=1e-5, atol=1e-5 * np.abs(fd).max(),
                                   err_msg=f"{name}: d gauge / df = u* (envelope theorem)")
        f_ad = InitializeAutoDiff(f[i]).ravel()
        g_ad = gls.gauge(f_ad)
        np.testing.assert_allclose(g_ad.value(), gls.gauge(f[i]), rtol=1e-15)
        np.testing.assert_allclose(g_ad.derivatives(), normals[i], rtol=NORMAL_RTOL,
                                   err_msg="AutoDiff gauge derivative = u*")
    # Batched AutoDiff input (N, 3) -> (N,) AutoDiff gauges.
    f_ad = InitializeAutoDiff(f.ravel()).reshape(f.shape)
    g_ad = gls.gauge(f_ad)
    np.testing.assert_allclose(ExtractValue(g_ad).ravel(), gls.gauge(f), rtol=1e-15)
    jac = ExtractGradient(g_ad)
    for i in range(len(f)):
        np.testing.assert_allclose(jac[i, 3 * i:3 * i + 3], normals[i], rtol=NORMAL_RTOL)


@SETTINGS
@given(a=spd_matrices(), r=st.lists(st.floats(-0.1, 0.1), min_size=2, max_size=2),
       f=velocities())
def test_single_contact_gls_is_the_ellipsoid(a, r, f):
    """With one contact the GLS is G(E): gauge(f) = sqrt((G^-1 f)^T A (G^-1 f))."""
    gls = GraspLimitSurface(a, np.array(r))
    local = inverse_wrench_map(np.array(r)) @ f
    expected = np.sqrt(local @ a @ local)
    np.testing.assert_allclose(gls.gauge(f), expected, rtol=1e-10,
                               err_msg="single-contact gauge vs ellipsoid")
    for s in (0.98, 1.02):
        assert bool(gls.contains(s * f / expected)) == bool(
            is_sticking(a, s * local / expected)), f"contains vs is_sticking at {s}"


def test_four_finger_composite_contains_each_mapped_ls(four_finger):
    """Fig. 4.7 (c)-(h): every G_i LS_i lies inside the composite GLS (strictly, as the
    other contacts contain the origin), and the GLS extents are the independent sums
    sum_i mu N_i (force) and sum_i sqrt(s3_i^2 + s1_i^2 |r_i|^2) (moment about the CM)."""
    rng = np.random.default_rng(21)
    for i in range(4):
        local = _surface_points(FOUR_FINGER_A[i], 500, rng)
        mapped = local @ wrench_map(FOUR_FINGER_R[i]).T
        gauge = four_finger.gauge(mapped)
        assert np.max(gauge) < 1.0, f"finger {i + 1}: max gauge {np.max(gauge):.4f}"
        assert np.min(gauge) > 0.0
    # Sums of points picked inside each LS are inside the GLS (Eq. 4.12).
    picks = sum(
        _surface_points(FOUR_FINGER_A[i], 300, rng) * rng.uniform(0, 1, (300, 1))
        @ wrench_map(FOUR_FINGER_R[i]).T for i in range(4)
    )
    assert np.all(four_finger.gauge(picks) <= 1.0 + GAUGE_ATOL)
    mu, radius, c = 0.5, 0.01, 0.63
    normal = np.array([FOUR_FINGER_N] * 3 + [3 * FOUR_FINGER_N])
    f_max = mu * normal.sum()
    m_max = np.sum(np.sqrt((c * radius * mu * normal) ** 2
                           + (mu * normal) ** 2 * np.sum(FOUR_FINGER_R**2, axis=1)))
    axes = np.eye(3)
    np.testing.assert_allclose(four_finger.support(axes), [f_max, f_max, m_max], rtol=1e-12,
                               err_msg="GLS extents: support function on the axes")
    # Balanced normal forces put the force extremes on the force axes (zero moment).
    np.testing.assert_allclose(four_finger.gauge(np.array([[f_max, 0, 0], [0, -f_max, 0]])),
                               1.0, rtol=1e-10, err_msg="force extremes on the GLS")
    np.testing.assert_allclose(four_finger.sliding_wrench(axes[2])[2], m_max, rtol=1e-12)
    # Finger 4 sits at the CM: its LS is the same in F_4+ and B+ (Fig. 4.7 f).
    np.testing.assert_array_equal(four_finger.G[3], np.eye(3))


@pytest.mark.parametrize(
    "a, r, match",
    [
        (np.stack([np.eye(3)] * 2), np.zeros((3, 2)), "expected"),
        (np.eye(3), np.zeros(3), "expected"),
        (np.stack([np.eye(3), -np.eye(3)]), np.zeros((2, 2)), "positive definite"),
        (np.eye(3), np.array([np.nan, 0.0]), "finite"),
    ],
)
def test_gls_bad_construction(a, r, match):
    with pytest.raises(ValueError, match=match):
        GraspLimitSurface(a, r)


def test_gls_bad_queries(four_finger):
    with pytest.raises(ValueError, match="finite"):
        four_finger.gauge([np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="shape"):
        four_finger.gauge(np.ones((3, 2)))
    with pytest.raises(ValueError, match="twist != 0"):
        four_finger.sliding_wrench(np.zeros(3))
    assert four_finger.gauge(np.zeros(3)) == 0.0
    assert bool(four_finger.contains(np.zeros(3)))


@pytest.mark.parametrize("name", GLS_CASES)
def test_gauge_upper_bound(name, four_finger):
    """sqrt(f^T (sum B_i)^-1 f) bounds the gauge from above (inner ellipsoid of the GLS)."""
    gls = _gls_case(name, four_finger)
    f = np.random.default_rng(17).normal(size=(3000, 3)) * gls.scale
    bound, gauge = gls.gauge_upper_bound(f), gls.gauge(f)
    assert np.all(gauge <= bound * (1 + 1e-12)), f"{name}: bound below the gauge"
    # Not vacuous: within the sqrt(n) factor of the triangle inequality.
    assert np.all(bound <= gauge * np.sqrt(gls.n_contacts) * (1 + 1e-12))
    if gls.n_contacts == 1:
        np.testing.assert_allclose(bound, gauge, rtol=1e-10, err_msg="one contact: equal")
