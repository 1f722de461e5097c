"""Tests of the planar sticking/sliding dynamics and relative kinematics (thesis Sec. 4.4).

Golden values: Newton's law written out by hand (4.13), rigid-body point velocities
(4.14), finite differences of r_f(t) = T(theta(t)) r_f^B(t) for Eqs. (4.19-4.20), and the
round trip inverse dynamics -> forward dynamics (4.17).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

from drake_slide.params import PinchGraspParams
from drake_slide.pinch import pinch_limit_surfaces
from drake_slide.planar_dynamics import (
    relative_pose_body,
    relative_to_world,
    relative_velocity,
    rotation_se2,
    sliding_forward_dynamics,
    sliding_inverse_dynamics,
    sliding_object_acceleration,
    sticking_object_motion,
    sticking_wrench,
)

PARAMS = PinchGraspParams()
TILTED = PinchGraspParams(plane_tilt=0.4)  # a non-zero in-plane gravity g (Eq. 4.13)
# Kinematics and dynamics are a few dozen flops on O(1) numbers: rounding only.
ROUND_ATOL = 1e-12
# Central differences with h = 1e-5 s on trajectories with O(10) third derivatives:
# truncation h^2 f''' / 6 ~ 1e-9, rounding eps / h ~ 1e-11.
FD_H = 1e-5
FD_ATOL = 1e-7

SETTINGS = settings(max_examples=40, deadline=None)
small = st.floats(-0.02, 0.02)  # |r| <= 0.028 m < gamma_max = 0.0336 m
rates = st.floats(-3.0, 3.0)
angles = st.floats(-math.pi, math.pi)


def _vec(*values):
    return np.array(values, dtype=float)


@pytest.mark.parametrize("params", [PARAMS, TILTED], ids=["horizontal", "tilted"])
def test_sticking_wrench_is_newton(params):
    """Eq. (4.13): sum_i G_i f_i = M q_o_ddot - g with g = [0, -m g sin(alpha), 0]."""
    q_ddot = np.array([[1.5, -2.0, 30.0], [0.0, 0.0, 0.0]])
    m, inertia = 0.049, 2.78e-4
    g_y = -m * 9.8 * math.sin(params.plane_tilt)
    expected = np.array([[m * 1.5, m * -2.0 - g_y, inertia * 30.0], [0.0, -g_y, 0.0]])
    np.testing.assert_allclose(sticking_wrench(params, q_ddot), expected, rtol=1e-15,
                               atol=1e-18, err_msg="M q_ddot - g")


def test_rotation_se2():
    t = rotation_se2(0.3)
    np.testing.assert_allclose(t[:2, :2], [[math.cos(0.3), -math.sin(0.3)],
                                           [math.sin(0.3), math.cos(0.3)]], rtol=1e-15)
    np.testing.assert_array_equal(t[2], [0.0, 0.0, 1.0])
    assert rotation_se2(np.zeros(4)).shape == (4, 3, 3)


# A smooth test motion: body-frame relative pose and object angle as polynomials in t.
R_B_COEFFS = np.array([[0.01, -0.02, 0.3, 1.1], [-0.005, 0.04, -0.5, 0.7], [0.1, 0.5, -2.0, 3.0]])
THETA_COEFFS = np.array([0.2, 1.3, -4.0, 2.5])


def _poly(coeffs, t, derivative=0):
    c = np.polynomial.polynomial.polyder(coeffs, derivative) if derivative else coeffs
    return np.polynomial.polynomial.polyval(t, c)


def _body_motion(t, derivative=0):
    return np.array([_poly(c, t, derivative) for c in R_B_COEFFS])


def _r_f(t):
    """Eq. (4.18): r_f = T(theta) r_f^B."""
    return rotation_se2(_poly(THETA_COEFFS, t)) @ _body_motion(t)


@pytest.mark.parametrize("t", [0.0, 0.13, 0.4, 0.77])
def test_relative_to_world_matches_finite_differences(t):
    r_f, r_f_dot, r_f_ddot = relative_to_world(
        _body_motion(t), _body_motion(t, 1), _body_motion(t, 2),
        _poly(THETA_COEFFS, t), _poly(THETA_COEFFS, t, 1), _poly(THETA_COEFFS, t, 2))
    np.testing.assert_allclose(r_f, _r_f(t), atol=ROUND_ATOL, err_msg="Eq. 4.18")
    fd1 = (_r_f(t + FD_H) - _r_f(t - FD_H)) / (2 * FD_H)
    fd2 = (_r_f(t + FD_H) - 2 * _r_f(t) + _r_f(t - FD_H)) / FD_H**2
    np.testing.assert_allclose(r_f_dot, fd1, atol=FD_ATOL, err_msg="Eq. 4.19 vs d/dt 4.18")
    # Second differences: rounding 4 eps |r| / h^2 ~ 1e-13 / 1e-10 = 1e-3 dominates.
    np.testing.assert_allclose(r_f_ddot, fd2, atol=1e-4, err_msg="Eq. 4.20 vs d2/dt2 4.18")
    fd2_from_dot = (relative_to_world(
        _body_motion(t + FD_H), _body_motion(t + FD_H, 1), _body_motion(t + FD_H, 2),
        _poly(THETA_COEFFS, t + FD_H), _poly(THETA_COEFFS, t + FD_H, 1), 0.0)[1]
        - relative_to_world(
        _body_motion(t - FD_H), _body_motion(t - FD_H, 1), _body_motion(t - FD_H, 2),
        _poly(THETA_COEFFS, t - FD_H), _poly(THETA_COEFFS, t - FD_H, 1), 0.0)[1]) / (2 * FD_H)
    np.testing.assert_allclose(r_f_ddot, fd2_from_dot, atol=FD_ATOL,
                               err_msg="Eq. 4.20 vs d/dt of Eq. 4.19")


def test_relative_to_world_batched():
    t = np.array([0.0, 0.2, 0.5])
    r_b = np.stack([_body_motion(x) for x in t])
    out = relative_to_world(r_b, r_b * 0.5, r_b * 2.0, t, 1.0 + t, -t)
    for k, x in enumerate(t):
        single = relative_to_world(r_b[k], r_b[k] * 0.5, r_b[k] * 2.0, x, 1.0 + x, -x)
        for a, b in zip(out, single, strict=True):
            np.testing.assert_allclose(a[k], b, rtol=1e-15, atol=1e-18)


@SETTINGS
@given(q_o=st.tuples(st.floats(-1, 1), st.floats(-1, 1), angles),
       r_b=st.tuples(small, small, angles))
def test_relative_pose_body_inverts_relative_to_world(q_o, r_b):
    q_o, r_b = np.array(q_o), np.array(r_b)
    zero = np.zeros(3)
    r_f, _, _ = relative_to_world(r_b, zero, zero, q_o[2], 0.0, 0.0)
    np.testing.assert_allclose(relative_pose_body(q_o, q_o + r_f), r_b, atol=ROUND_ATOL,
                               err_msg="r_f^B(q_o, q_o + T r_f^B) = r_f^B")


@SETTINGS
@given(q_o_dot=st.tuples(rates, rates, rates), q_f_dot=st.tuples(rates, rates, rates),
       r=st.tuples(small, small))
def test_relative_velocity_is_the_material_point_velocity(q_o_dot, q_f_dot, r):
    """Eq. (4.14): v = q_f_dot - G^T q_o_dot, G^T q_o_dot = velocity of the point at r."""
    q_o_dot, q_f_dot = np.array(q_o_dot), np.array(q_f_dot)
    r_f = np.array([r[0], r[1], 0.0])
    point = q_o_dot[:2] + q_o_dot[2] * np.array([-r_f[1], r_f[0]])  # v + omega x r
    expected = q_f_dot - np.array([point[0], point[1], q_o_dot[2]])
    np.testing.assert_allclose(relative_velocity(q_o_dot, q_f_dot, r_f), expected,
                               atol=ROUND_ATOL)


def test_sticking_object_motion_is_rigid():
    """Object attached to the finger with fixed r_f^B: pose and rates by differences."""
    def finger(t):
        return np.array([0.1 * t + 0.3 * t**2, -0.2 * t**3, 0.4 + 2.0 * t - 3.0 * t**2])

    def finger_d(t, k):
        h = FD_H
        if k == 1:
            return (finger(t + h) - finger(t - h)) / (2 * h)
        return (finger(t + h) - 2 * finger(t) + finger(t - h)) / h**2

    r_b = np.array([0.015, -0.01, 0.2])
    t = 0.3
    q_o, q_o_dot, q_o_ddot = sticking_object_motion(
        finger(t)[None], finger_d(t, 1)[None], finger_d(t, 2)[None], r_b[None])
    np.testing.assert_allclose(relative_pose_body(q_o[0], finger(t)), r_b, atol=ROUND_ATOL,
                               err_msg="the object keeps r_f^B")

    def object_pose(x):
        return sticking_object_motion(finger(x)[None], finger_d(x, 1)[None],
                                      finger_d(x, 2)[None], r_b[None])[0][0]

    fd1 = (object_pose(t + FD_H) - object_pose(t - FD_H)) / (2 * FD_H)
    np.testing.assert_allclose(q_o_dot[0], fd1, atol=1e-6, err_msg="q_o_dot")
    fd2 = (object_pose(t + 1e-4) - 2 * object_pose(t) + object_pose(t - 1e-4)) / 1e-8
    np.testing.assert_allclose(q_o_ddot[0], fd2, atol=1e-3, err_msg="q_o_ddot")
    # The finger has no velocity relative to the material point under it.
    r_f = finger(t) - q_o[0]
    np.testing.assert_allclose(relative_velocity(q_o_dot[0], finger_d(t, 1), r_f), 0.0,
                               atol=1e-6)


def _pinch_matrices(r_b, theta):
    p_rel = rotation_se2(theta)[:2, :2] @ r_b[:2]
    a1, a2 = pinch_limit_surfaces(PARAMS, p_rel)
    return np.stack([a1, a2])


@SETTINGS
@given(q_o=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), angles),
       q_o_dot=st.tuples(rates, rates, rates),
       r_b=st.tuples(small, small, angles),
       r_b_dot=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), rates),
       r_b_ddot=st.tuples(st.floats(-20, 20), st.floats(-20, 20), st.floats(-200, 200)),
       tilt=st.sampled_from([0.0, 0.4]))
def test_inverse_then_forward_dynamics_returns_the_input(q_o, q_o_dot, r_b, r_b_dot, r_b_ddot,
                                                         tilt):
    """Sec. 4.4.2: q_f_ddot from the inverse dynamics, fed to Eq. (4.17), gives back the
    requested body-frame relative acceleration (both pads of the pinch at one point)."""
    params = PinchGraspParams(plane_tilt=tilt)
    q_o, q_o_dot = np.array(q_o), np.array(q_o_dot)
    r_b, r_b_dot, r_b_ddot = np.array(r_b), np.array(r_b_dot), np.array(r_b_ddot)
    if np.linalg.norm(r_b_dot) < 1e-6:  # sliding needs a relative velocity (else onset)
        r_b_dot = r_b_dot + np.array([1e-3, 0.0, 0.0])
    a = _pinch_matrices(r_b, q_o[2])
    rb2, rbd2, rbdd2 = np.stack([r_b] * 2), np.stack([r_b_dot] * 2), np.stack([r_b_ddot] * 2)
    q_f_ddot, q_o_ddot = sliding_inverse_dynamics(params, a, q_o, q_o_dot, rb2, rbd2, rbdd2)
    r_f, r_f_dot, _ = relative_to_world(rb2, rbd2, 0 * rbdd2, q_o[2], q_o_dot[2], 0.0)
    q_f, q_f_dot = q_o + r_f, q_o_dot + r_f_dot
    r_f_ddot, q_o_ddot_fwd = sliding_forward_dynamics(params, a, q_o, q_o_dot, q_f, q_f_dot,
                                                      q_f_ddot)
    np.testing.assert_allclose(q_o_ddot_fwd, q_o_ddot, rtol=1e-12, atol=1e-9,
                               err_msg="object acceleration")
    # Invert Eq. (4.20) independently: r_B_ddot = T^-1 (r_f_ddot - T_ddot r - 2 T_dot r_dot).
    th, thd, thdd = q_o[2], q_o_dot[2], q_o_ddot_fwd[2]
    c, s = math.cos(th), math.sin(th)
    t_mat = np.array([[c, -s], [s, c]])
    t_prime = np.array([[-s, -c], [c, -s]])
    t_dot = thd * t_prime
    t_ddot = thdd * t_prime - thd**2 * t_mat
    for i in range(2):
        lin = t_mat.T @ (r_f_ddot[i, :2] - t_ddot @ r_b[:2] - 2 * t_dot @ r_b_dot[:2])
        recovered = np.array([lin[0], lin[1], r_f_ddot[i, 2]])
        np.testing.assert_allclose(recovered, r_b_ddot, rtol=1e-9, atol=1e-8,
                                   err_msg=f"finger {i + 1}: r_B_ddot round trip")


def test_sliding_object_acceleration_by_hand():
    """One pad sliding in pure x translation at the CM: a = -+ mu f_N / m."""
    a_single = np.diag([1 / 0.3**2, 1 / 0.3**2, 1 / (0.63 * 0.02 * 0.3) ** 2])[None]
    acc = sliding_object_acceleration(PARAMS, a_single, np.zeros((1, 2)),
                                      np.array([[0.5, 0.0, 0.0]]))
    np.testing.assert_allclose(acc, [0.3 / 0.049, 0.0, 0.0], rtol=1e-14,
                               err_msg="friction drags the object along the finger velocity")


def test_inverse_dynamics_slip_onset_direction():
    """At zero relative velocity the friction acts along T(theta) r_B_ddot (Sec. 4.1.2)."""
    q_o, q_o_dot = np.array([0.0, 0.0, 0.5]), np.zeros(3)
    r_b = np.array([[0.0, 0.0, 0.0]] * 2)
    r_b_ddot = np.array([[2.0, 0.0, 0.0]] * 2)
    a = _pinch_matrices(r_b[0], q_o[2])
    _, q_o_ddot = sliding_inverse_dynamics(PARAMS, a, q_o, q_o_dot, r_b, 0 * r_b, r_b_ddot)
    direction = np.array([math.cos(0.5), math.sin(0.5)])
    np.testing.assert_allclose(q_o_ddot[:2] / np.linalg.norm(q_o_ddot[:2]), direction,
                               atol=1e-12, err_msg="onset friction along T r_B_ddot")
    f_total = PARAMS.mu * (abs(0.05 * -7 / 0.17) + (0.049 * 9.8 + 0.05 * 7 / 0.17))
    np.testing.assert_allclose(np.linalg.norm(q_o_ddot[:2]) * 0.049, f_total, rtol=1e-12,
                               err_msg="|friction| = mu (|f_N1| + f_N2) in translation")
    # An explicit slip direction overrides the default.
    _, q_o_ddot2 = sliding_inverse_dynamics(PARAMS, a, q_o, q_o_dot, r_b, 0 * r_b, r_b_ddot,
                                            slip_direction=np.array([[0.0, -1.0, 0.0]] * 2))
    np.testing.assert_allclose(q_o_ddot2[:2] / np.linalg.norm(q_o_ddot2[:2]), [0.0, -1.0],
                               atol=1e-12)


def test_dynamics_on_autodiff():
    """The inverse dynamics differentiates (AutoDiffXd) like finite differences."""
    x0 = np.array([0.1, -0.2, 0.3, 0.05, -0.02, 0.4])  # q_o, q_o_dot
    r_b = np.array([[0.01, 0.005, 0.1]] * 2)
    r_b_dot = np.array([[0.1, -0.05, 0.3]] * 2)
    r_b_ddot = np.array([[2.0, 1.0, -5.0]] * 2)
    a = _pinch_matrices(r_b[0], x0[2])

    def q_f_ddot(x):
        return sliding_inverse_dynamics(PARAMS, a, x[:3], x[3:], r_b, r_b_dot, r_b_ddot)[0]

    x_ad = InitializeAutoDiff(x0).ravel()
    out = q_f_ddot(x_ad)
    np.testing.assert_allclose(ExtractValue(out).reshape(2, 3), q_f_ddot(x0), rtol=1e-13)
    h = 1e-7
    fd = np.stack([(q_f_ddot(x0 + h * e) - q_f_ddot(x0 - h * e)).ravel() / (2 * h)
                   for e in np.eye(6)], axis=1)
    np.testing.assert_allclose(ExtractGradient(out.ravel()), fd, rtol=1e-5,
                               atol=1e-5 * np.abs(fd).max(), err_msg="d q_f_ddot / d state")
