"""Finger spring compliance model, Sec. 5.1-5.2: Eqs. (5.1), (5.3)-(5.8), (5.37)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_slide.spring_finger import (
    contact_force,
    normal_tangential_split,
    programmed_spring_force,
    programmed_spring_torques,
    torque_control_stiffness,
    two_link_jacobian,
    two_link_stiffness,
    two_link_stiffness_closed_form,
    two_link_stiffness_eigenvalues,
)

# Closed forms against the general formula: both are exact, only round-off differs.
EXACT_RTOL = 1e-9
# Central finite differences with step 1e-6 rad: truncation ~1e-12, round-off ~1e-10.
FD_RTOL = 1e-6


def test_contact_force_is_minus_k_times_compression():
    """Eq. (5.1): f_c = -K (p_f - p_a - d_0); zero when the finger sits at its rest point."""
    k = np.array([[150.0, 10.0], [10.0, 100.0]])
    p_f = np.array([0.01, 0.02])
    p_a = np.array([-0.02, 0.05])
    d0 = np.array([0.001, -0.002])
    np.testing.assert_allclose(
        contact_force(stiffness=k, fingertip=p_f, anchor=p_a, rest_offset=d0),
        -k @ (p_f - p_a - d0), rtol=EXACT_RTOL, err_msg="Eq. (5.1)")
    np.testing.assert_allclose(
        contact_force(stiffness=k, fingertip=p_a + d0, anchor=p_a, rest_offset=d0),
        np.zeros(2), atol=1e-15, err_msg="no compression, no force")


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-10, 10), min_size=3, max_size=3),
       st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(
           lambda v: np.linalg.norm(v) > 0.1))
def test_normal_tangential_split_is_orthogonal(force, normal):
    """Eqs. (5.3)-(5.4): f_N along n, f_t perpendicular to n, f_N + f_t = f."""
    f = np.array(force)
    n = np.array(normal) / np.linalg.norm(normal)
    f_n, f_t = normal_tangential_split(force=f, normal=n)
    np.testing.assert_allclose(f_n + f_t, f, atol=1e-12, err_msg="parts sum to the force")
    np.testing.assert_allclose(f_t @ n, 0.0, atol=1e-10, err_msg="f_t is tangential")
    np.testing.assert_allclose(np.cross(f_n, n), np.zeros(3), atol=1e-10,
                               err_msg="f_N is along n")


def test_split_rejects_a_non_unit_normal():
    with pytest.raises(ValueError, match="norm"):
        normal_tangential_split(force=[1.0, 2.0], normal=[0.0, 2.0])


@pytest.mark.parametrize("theta1, theta2", [(0.0, 0.5), (0.3, 1.0), (1.2, 2.0), (-0.4, -1.0),
                                            (2.5, 0.2), (-1.0, 2.9)])
def test_two_link_general_stiffness_matches_eq_5_8(theta1, theta2):
    """Eq. (5.7) with constant unit torques reproduces the closed form (5.8) and is symmetric."""
    general = two_link_stiffness(theta1, theta2)
    closed = two_link_stiffness_closed_form(theta1, theta2)
    np.testing.assert_allclose(general, closed, rtol=EXACT_RTOL, atol=1e-12,
                               err_msg=f"K(theta) of Eq. (5.8) at {theta1, theta2}")
    np.testing.assert_allclose(general, general.T, atol=1e-12, err_msg="K symmetric")


@pytest.mark.parametrize("theta1, theta2", [(0.0, 0.7), (0.5, 1.3), (-0.8, 2.4)])
def test_two_link_stiffness_is_minus_force_gradient(theta1, theta2):
    """K = -df_c/dp_f (Eq. 5.7) by finite differences of f_c = J^-T tau along theta."""
    tau = np.ones(2)
    step = 1e-6
    jac = two_link_jacobian(theta1, theta2)
    df_dtheta = np.empty((2, 2))
    for k in range(2):
        d = np.zeros(2)
        d[k] = step
        f_plus = np.linalg.solve(two_link_jacobian(*(np.array([theta1, theta2]) + d)).T, tau)
        f_minus = np.linalg.solve(two_link_jacobian(*(np.array([theta1, theta2]) - d)).T, tau)
        df_dtheta[:, k] = (f_plus - f_minus) / (2 * step)
    numeric = -df_dtheta @ np.linalg.inv(jac)  # dp = J dtheta (Eq. 5.6)
    np.testing.assert_allclose(two_link_stiffness(theta1, theta2), numeric, rtol=FD_RTOL,
                               atol=1e-6, err_msg="K against finite differences")


@pytest.mark.parametrize("theta2", np.linspace(-3.0, 3.0, 25)[np.abs(np.linspace(-3, 3, 25))
                                                                > 0.1])
def test_two_link_eigenvalues_match_eq_5_8(theta2):
    """The eigenvalue formulas of Eq. (5.8) are the eigenvalues of K and ignore theta1."""
    expected = np.sort(np.array(two_link_stiffness_eigenvalues(theta2)))
    for theta1 in (0.0, 0.9, -2.0):
        actual = np.linalg.eigvalsh(two_link_stiffness(theta1, theta2))
        np.testing.assert_allclose(actual, expected, rtol=EXACT_RTOL, atol=1e-12,
                                   err_msg=f"eigenvalues at theta = {theta1, theta2}")


def test_two_link_positive_definite_range_is_zero_to_half_pi():
    """Fig. 5.4: K is positive definite exactly for 0 < theta_2 < pi/2."""
    theta2 = np.linspace(-np.pi, np.pi, 2001)
    keep = (np.abs(np.sin(theta2)) > 1e-3) & (np.abs(np.abs(theta2) - np.pi / 2) > 1e-3)
    theta2 = theta2[keep]
    lam1, lam2 = two_link_stiffness_eigenvalues(theta2)
    positive_definite = (lam1 > 0) & (lam2 > 0)
    expected = (theta2 > 0) & (theta2 < np.pi / 2)
    np.testing.assert_array_equal(positive_definite, expected,
                                  err_msg="PD range of the 2R finger")
    lam1_edge, _ = two_link_stiffness_eigenvalues(np.pi / 2)
    np.testing.assert_allclose(lam1_edge, 0.0, atol=1e-12, err_msg="lambda_1 = 0 at pi/2")


def test_two_link_rejects_singular_configuration():
    with pytest.raises(ValueError, match="theta2"):
        two_link_stiffness(0.3, 0.0)


def test_torque_control_stiffness_with_joint_stiffness():
    """Eq. (5.7) with dtau/dtheta = -diag(k) and zero torque: K = J^-T diag(k) J^-1."""
    jac = two_link_jacobian(0.2, 1.1)
    k_joint = np.diag([3.0, 5.0])
    k = torque_control_stiffness(jacobian=jac, jacobian_inv_t_derivatives=np.zeros((2, 2, 2)),
                                 torque=np.zeros(2), torque_derivative=-k_joint)
    jinv = np.linalg.inv(jac)
    np.testing.assert_allclose(k, jinv.T @ k_joint @ jinv, rtol=EXACT_RTOL,
                               err_msg="joint springs map to J^-T K_q J^-1")


def test_programmed_spring_torques_satisfy_virtual_work():
    """Eq. (5.37): tau = J^T K (p_0 - p_f), so tau . theta_dot = f . (J theta_dot)."""
    rng = np.random.default_rng(3)
    jac = rng.normal(size=(2, 4))  # a 4-joint Allegro finger in the plane of motion
    k = np.diag([150.0, 100.0])
    p0 = np.array([-0.025, 0.04])
    pf = np.array([-0.05, 0.06])
    tau = programmed_spring_torques(jacobian=jac, stiffness_H=k, rest_point_H=p0,
                                    fingertip_H=pf)
    force = programmed_spring_force(stiffness_H=k, rest_point_H=p0, fingertip_H=pf)
    np.testing.assert_allclose(force, k @ (p0 - pf), rtol=EXACT_RTOL, err_msg="5.37 force")
    qdot = rng.normal(size=4)
    np.testing.assert_allclose(tau @ qdot, force @ (jac @ qdot), rtol=EXACT_RTOL,
                               err_msg="virtual work")


@pytest.mark.parametrize("stiffness", [
    np.array([[150.0, 0.0], [0.0, -100.0]]),      # indefinite
    np.array([[1.0, 2.0], [2.0, 1.0]]),           # symmetric, not PD
    np.array([[150.0, 10.0], [-10.0, 100.0]]),    # not symmetric
])
def test_non_spd_stiffness_is_rejected(stiffness):
    """Assumption 3 of Sec. 5.1.1: the stiffness must be symmetric positive definite."""
    with pytest.raises(ValueError, match="stiffness"):
        contact_force(stiffness=stiffness, fingertip=[0.0, 0.0], anchor=[0.0, 0.01])
    with pytest.raises(ValueError, match="stiffness_H"):
        programmed_spring_force(stiffness_H=stiffness, rest_point_H=[0, 0], fingertip_H=[0, 0])
