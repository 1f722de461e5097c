"""Tests of the analytic stick/slip pinch simulator (thesis Secs. 4.4, 4.6).

Golden values: the closed-form 1-DOF plan of Eqs. (4.1-4.5) and the App. A triangle
areas (A.1, A.2) when the pinch is reduced to one axis; the sticking dynamics (4.13)
and the GLS gauge recomputed independently along the trajectory; the closed-form time
at which a radially sliding finger reaches gamma_max; Drake's own PiecewisePolynomial
evaluation for the hand-motion wrapper.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from pydrake.trajectories import PiecewisePolynomial

from drake_slide.app.bench.mechanics import regrasp_motion
from drake_slide.one_dof import one_dof_plan, worst_case_sliding_errors
from drake_slide.params import PinchGraspParams
from drake_slide.pinch import PinchGrasp, gamma_max
from drake_slide.pinch_sim import HandMotion, Mode, simulate_pinch
from drake_slide.planar_dynamics import (
    relative_pose_body,
    relative_velocity,
    sticking_object_motion,
    sticking_wrench,
)

PARAMS = PinchGraspParams()
PINCH = PinchGrasp(PARAMS)
# a_o = mu (|f_N1| + f_N2) / m: the largest acceleration friction gives the object.
A_O = PINCH.max_friction_force / PARAMS.object_mass
# While sticking the object pose is recomputed from the hand pose and the fixed r_f^B
# (no integration): r_f^B is unchanged up to rounding of a few trig evaluations.
STICK_ATOL = 1e-12
# The slide ends at the event |v| = stop_speed = 1e-7 m/s instead of 0: the relative
# displacement left is ~stop_speed^2 / a ~ 1e-15 m, the time offset stop_speed / a
# ~ 1e-8 s; DOP853 at rtol 1e-10 adds ~1e-10 relative. The brief's 1e-7 m covers it.
DISPLACEMENT_ATOL = 1e-7
STOP_TIME_ATOL = 1e-7
# Slip onset is located by bisection to 1e-12 s between 0.25 ms check points.
ONSET_ATOL = 1e-9


def _constant_acceleration_hand(durations, accelerations, axis_values=(1.0, 0.0, 0.0)):
    """Piecewise-constant acceleration along ``axis_values`` as a cubic-Hermite trajectory
    (exact: a quadratic per segment is its own Hermite interpolant), breaks at the knots."""
    knots = np.concatenate([[0.0], np.cumsum(durations)])
    positions, velocities = [0.0], [0.0]
    for dt, acc in zip(durations, accelerations, strict=True):
        positions.append(positions[-1] + velocities[-1] * dt + 0.5 * acc * dt**2)
        velocities.append(velocities[-1] + acc * dt)
    axis = np.asarray(axis_values, dtype=float)[:, None]
    trajectory = PiecewisePolynomial.CubicHermite(knots, axis * np.array(positions),
                                                  axis * np.array(velocities))
    return HandMotion.from_trajectory(trajectory, breaks=tuple(knots[1:-1]))


def _required_gauge(hand, r_b, times):
    """Gauge of the sticking wrench (Eq. 4.13) at r_f^B along the hand motion."""
    q, qd, qdd = hand(times)
    qo, _, qodd = sticking_object_motion(q, qd, qdd, np.asarray(r_b)[None])
    f = sticking_wrench(PARAMS, qodd)
    c, s = np.cos(qo[:, 2]), np.sin(qo[:, 2])
    f_body = np.stack([c * f[:, 0] + s * f[:, 1], -s * f[:, 0] + c * f[:, 1], f[:, 2]], 1)
    return PINCH.grasp_limit_surface(np.asarray(r_b)[:2]).gauge(f_body)


# ---------------------------------------------------------------------------------------
# HandMotion
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["CubicHermite", "FirstOrderHold", "CubicSpline"])
def test_hand_motion_matches_drake_evaluation(kind):
    knots = np.array([0.0, 0.4, 0.5, 1.3])
    rng = np.random.default_rng(2)
    if kind == "CubicHermite":
        traj = PiecewisePolynomial.CubicHermite(knots, rng.normal(size=(3, 4)),
                                                rng.normal(size=(3, 4)))
    elif kind == "FirstOrderHold":
        traj = PiecewisePolynomial.FirstOrderHold(knots, rng.normal(size=(3, 4)))
    else:
        traj = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
            knots, rng.normal(size=(3, 4)))
    hand = HandMotion.from_trajectory(traj)
    d1, d2 = traj.derivative(1), traj.derivative(2)
    times = np.concatenate([knots, rng.uniform(0.0, 1.3, 50)])  # breaks: right-continuous
    q, qd, qdd = hand(times)
    for k, t in enumerate(times):
        for got, ref, what in ((q, traj, "q"), (qd, d1, "q_dot"), (qdd, d2, "q_ddot")):
            np.testing.assert_allclose(got[k], ref.value(t).ravel(), rtol=1e-12, atol=1e-12,
                                       err_msg=f"{kind} {what}({t})")
        single = hand(np.array([t]))  # the scalar fast path
        np.testing.assert_allclose(np.concatenate(single).ravel(),
                                   np.concatenate([q[k], qd[k], qdd[k]]), rtol=1e-14,
                                   atol=1e-14)
    # Outside [start, end] the hand rests at the end poses.
    q_out, qd_out, qdd_out = hand(np.array([-1.0, 2.0]))
    np.testing.assert_allclose(q_out, [traj.value(0.0).ravel(), traj.value(1.3).ravel()])
    np.testing.assert_array_equal(qd_out, 0.0)
    np.testing.assert_array_equal(qdd_out, 0.0)
    for t in (-1.0, 2.0):
        np.testing.assert_array_equal(hand(t)[1], 0.0)


def test_hand_motion_rejects_wrong_rows():
    traj = PiecewisePolynomial.FirstOrderHold([0.0, 1.0], np.zeros((2, 2)))
    with pytest.raises(ValueError, match="expected"):
        HandMotion.from_trajectory(traj)


# ---------------------------------------------------------------------------------------
# Holding: the object sticks while the required wrench is inside the GLS
# ---------------------------------------------------------------------------------------


@settings(max_examples=8, deadline=None)
@given(v_end=st.lists(st.floats(-0.3, 0.3), min_size=3, max_size=3),
       q_end=st.lists(st.floats(-0.2, 0.2), min_size=3, max_size=3),
       r_b=st.tuples(st.floats(-0.02, 0.02), st.floats(-0.02, 0.02), st.floats(-3, 3)))
def test_gentle_motion_holds_the_object(v_end, q_end, r_b):
    """Any hand motion whose required wrench stays inside the GLS (checked here on a fine
    grid) keeps the object in STICK with r_f^B unchanged."""
    knots = np.array([0.0, 0.3, 0.6])
    q = np.array([[0.0, 0.0, 0.0], 0.5 * np.array(q_end), q_end]).T
    v = np.array([[0.0, 0.0, 0.0], v_end, [0.0, 0.0, 0.0]]).T
    hand = HandMotion.from_trajectory(PiecewisePolynomial.CubicHermite(knots, q, v),
                                      breaks=(0.3,))
    r_b = np.array(r_b)
    fine = np.linspace(0.0, 0.6, 4001)
    margin = float(np.max(_required_gauge(hand, r_b, fine)))
    assume(margin < 0.95)  # this property is about motions inside the GLS
    result = simulate_pinch(hand, r_b, PARAMS, settle_time=0.1)
    assert result.success, result.reason
    assert not result.slide_intervals(), f"slid although max gauge = {margin:.3f}"
    assert np.all(result.mode == Mode.STICK)
    np.testing.assert_allclose(result.r_f_B, np.broadcast_to(r_b, result.r_f_B.shape),
                               atol=STICK_ATOL, err_msg="r_f^B constant while sticking")
    # The object pose is the rigid attachment (Eq. 4.18 with r_f^B fixed).
    qf, qfd, qfdd = hand(result.t)
    qo, qod, _ = sticking_object_motion(qf, qfd, qfdd, r_b[None])
    np.testing.assert_allclose(result.q_object, qo, atol=STICK_ATOL)
    np.testing.assert_allclose(result.q_object_dot, qod, atol=STICK_ATOL)


def test_a_fixed_gentle_motion_holds():
    """A deterministic case (the hypothesis test may skip non-gentle draws)."""
    hand = _constant_acceleration_hand([0.2, 0.2], [3.0, -3.0], (1.0, 0.5, 2.0))
    r_b = np.array([0.015, -0.008, 0.4])
    assert np.max(_required_gauge(hand, r_b, np.linspace(0, 0.4, 801))) < 0.5
    result = simulate_pinch(hand, r_b, PARAMS, settle_time=0.1)
    assert result.success and not result.slide_intervals()
    np.testing.assert_allclose(result.final_r_f_B, r_b, atol=STICK_ATOL)


# ---------------------------------------------------------------------------------------
# Reduction to the 1-DOF template (Sec. 4.1, App. A)
# ---------------------------------------------------------------------------------------


def _one_dof_case(d_goal=0.01):
    plan = one_dof_plan(1.7 * A_O, A_O, 0.4 * A_O, d_goal)
    schedule = plan.schedule()
    hand = _constant_acceleration_hand(schedule.durations, schedule.accelerations)
    return plan, hand


@pytest.mark.parametrize("d_goal", [0.01, -0.004])
def test_reduces_to_the_one_dof_plan(d_goal):
    """Finger at the CM, pure x translation: both pads are isotropic, so the pinch is the
    1-DOF system with a_o = mu (|f_N1| + f_N2) / m. The three-phase plan slides from T1 to
    T1 + T2 + T3 and moves the object by d_goal relative to the finger (d = q_o - q_f =
    -r_f^B)."""
    plan, hand = _one_dof_case(d_goal)
    result = simulate_pinch(hand, np.zeros(3), PARAMS)
    assert result.success, result.reason
    (start, stop), = result.slide_intervals()
    np.testing.assert_allclose(start, plan.T1, atol=ONSET_ATOL, err_msg="slip starts at T1")
    np.testing.assert_allclose(stop, plan.T1 + plan.T2 + plan.T3, atol=STOP_TIME_ATOL,
                               err_msg="slip stops at T1 + T2 + T3 (Eq. 4.2)")
    np.testing.assert_allclose(-result.final_r_f_B[0], d_goal, atol=DISPLACEMENT_ATOL,
                               err_msg="relative displacement d_goal (Eq. 4.3)")
    np.testing.assert_allclose(result.final_r_f_B[1:], 0.0, atol=1e-12,
                               err_msg="no motion off the axis")
    np.testing.assert_allclose(result.q_object_dot[-1], 0.0, atol=1e-12,
                               err_msg="all at rest at the end")


@pytest.mark.parametrize("sign, name", [(-1, "mu0 (1 - eps): overshoot d3 (A.2)"),
                                        (+1, "mu0 (1 + eps): undershoot d2 (A.1)")])
def test_one_dof_friction_error_equals_appendix_a(sign, name):
    """The plan assumes mu0; the simulated pinch has mu = mu0 (1 +- eps)."""
    epsilon = 0.2
    d_goal = 0.01
    plan, hand = _one_dof_case(d_goal)
    mu_true = PARAMS.mu * (1 + sign * epsilon)
    result = simulate_pinch(hand, np.zeros(3), PARAMS, mu=mu_true)
    d2, d3 = worst_case_sliding_errors(a_f=plan.a_f, a_o=A_O, a=plan.a, epsilon=epsilon,
                                       d_goal=d_goal)
    expected = d_goal - d2 if sign > 0 else d_goal + d3
    np.testing.assert_allclose(-result.final_r_f_B[0], expected, atol=DISPLACEMENT_ATOL,
                               err_msg=name)
    # The slide ends when the relative velocity (a_f - a_o') T2 is braked at a + a_o'.
    a_true = A_O * (1 + sign * epsilon)
    t3 = (plan.a_f - a_true) * plan.T2 / (plan.a + a_true)
    (start, stop), = result.slide_intervals()
    np.testing.assert_allclose(start, plan.T1, atol=ONSET_ATOL)
    np.testing.assert_allclose(stop, plan.T1 + plan.T2 + t3, atol=STOP_TIME_ATOL)


# ---------------------------------------------------------------------------------------
# Sliding with rotation (finger off-centre): invariants
# ---------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def regrasp():
    hand, r_b0, _ = regrasp_motion()
    return hand, r_b0, simulate_pinch(hand, r_b0, PARAMS)


def test_regrasp_slides_with_rotation_and_ends_at_rest(regrasp):
    hand, r_b0, result = regrasp
    assert result.success, result.reason
    intervals = result.slide_intervals()
    assert len(intervals) == 1
    start, stop = intervals[0]
    np.testing.assert_allclose(start, 1.0, atol=ONSET_ATOL, err_msg="slips at the sharp break")
    assert 1.1 < stop < 2.3, "the slide ends during the gentle stop"
    # Before the slip r_f^B is the initial grasp; after it, a new constant grasp that has
    # turned (the finger is off-centre, so the slide rotates the object).
    before, after = result.t < start, result.t > stop
    np.testing.assert_allclose(result.r_f_B[before], np.broadcast_to(r_b0, (before.sum(), 3)),
                               atol=STICK_ATOL)
    final = result.final_r_f_B
    np.testing.assert_allclose(result.r_f_B[after], np.broadcast_to(final, (after.sum(), 3)),
                               atol=STICK_ATOL)
    assert abs(final[2]) > 0.1, f"relative rotation {final[2]:.3f} rad"
    assert np.hypot(final[0], final[1]) < gamma_max(PARAMS)
    # The relative velocity ends at zero: the object moves with the (resting) hand.
    qf, qfd, _ = hand(result.t[-1:])
    v = relative_velocity(result.q_object_dot[-1], qfd[0], qf[0] - result.q_object[-1])
    np.testing.assert_allclose(v, 0.0, atol=1e-12, err_msg="relative velocity at the end")
    # The required wrench is inside the GLS just before the slip and outside at it.
    g = _required_gauge(hand, r_b0, np.array([start - 1e-6, start]))
    assert g[0] < 1.0 <= g[1]


def test_sliding_friction_is_on_the_gls_and_dissipates(regrasp):
    """During sliding the total friction is Gamma_1 + Gamma_2 of the relative velocity: a
    boundary point of the GLS at the current r_f (gauge 1), doing positive work on the
    relative motion (maximum work), and it drives the object: M q_o_ddot = G f + g."""
    hand, _, result = regrasp
    start, stop = result.slide_intervals()[0]
    pick = np.nonzero((result.t > start + 2e-3) & (result.t < stop - 2e-3))[0][::10]
    qf, qfd, _ = hand(result.t[pick])
    mass = np.array([PARAMS.object_mass, PARAMS.object_mass, PARAMS.object_inertia])
    for j, i in enumerate(pick):
        q_o, q_o_dot = result.q_object[i], result.q_object_dot[i]
        r_f = qf[j] - q_o
        v = relative_velocity(q_o_dot, qfd[j], r_f)
        f = PINCH.friction_wrench(r_f[:2], v)
        f_cm = np.array([f[0], f[1], f[2] - r_f[1] * f[0] + r_f[0] * f[1]])  # G f, Eq. 4.11
        gauge = PINCH.grasp_limit_surface(r_f[:2]).gauge(f_cm)
        np.testing.assert_allclose(gauge, 1.0, atol=1e-9, err_msg=f"t = {result.t[i]:.4f}")
        assert f @ v > 0.0, "friction does positive work along the relative velocity"
        # Object acceleration by central differences of the sampled velocity (1 ms).
        acc = (result.q_object_dot[i + 1] - result.q_object_dot[i - 1]) / (
            result.t[i + 1] - result.t[i - 1])
        np.testing.assert_allclose(acc, (f_cm + PARAMS.gravity_wrench) / mass, rtol=2e-3,
                                   atol=2e-3 * np.abs(f_cm / mass).max(),
                                   err_msg="Eqs. 4.10, 4.16 integrated")
    assert np.all(result.mode[pick] == Mode.SLIDE)


def test_regrasp_is_deterministic(regrasp):
    hand, r_b0, result = regrasp
    again = simulate_pinch(hand, r_b0, PARAMS)
    np.testing.assert_array_equal(again.final_r_f_B, result.final_r_f_B)
    assert again.events == result.events


# ---------------------------------------------------------------------------------------
# Losing the grasp and bad input
# ---------------------------------------------------------------------------------------


def test_grasp_lost_beyond_gamma_max():
    """Finger at [25, 0] mm, hand accelerating at 40 m/s^2 along +x (radially, along y'):
    the pads' friction is a pure force along y' (no moment), the object lags at a_o, and
    the finger reaches gamma_max at t* = sqrt(2 (gamma_max - 0.025) / (40 - a_o))."""
    hand = _constant_acceleration_hand([0.2], [40.0])
    r_b0 = np.array([0.025, 0.0, 0.0])
    result = simulate_pinch(hand, r_b0, PARAMS)
    assert result.success is False
    assert "grasp lost" in result.reason
    t_star = math.sqrt(2 * (gamma_max(PARAMS) - 0.025) / (40.0 - A_O))
    np.testing.assert_allclose(result.failure_time, t_star, atol=1e-9,
                               err_msg="time the finger reaches gamma_max")
    np.testing.assert_allclose(np.hypot(*result.final_r_f_B[:2]), gamma_max(PARAMS),
                               rtol=1e-9)
    assert result.t[-1] == pytest.approx(result.failure_time)


def test_object_that_cannot_stick_at_rest_fails_cleanly():
    """Tilted plane: gravity alone beats friction, so the object cannot stick."""
    tilted = PinchGraspParams(plane_tilt=1.5, mu=0.05)
    pinch = PinchGrasp(tilted)
    assert tilted.object_mass * 9.8 * math.sin(1.5) > pinch.max_friction_force
    hand = _constant_acceleration_hand([0.1], [0.0])
    result = simulate_pinch(hand, np.zeros(3), tilted, settle_time=0.05)
    assert result.success is False
    assert result.failure_time is not None


@pytest.mark.parametrize(
    "r_b0, match",
    [
        ([0.034, 0.0, 0.0], "gamma_max"),
        ([0.0, -0.0336, 0.0], "gamma_max"),
        ([0.01, 0.0], "shape"),
        ([np.nan, 0.0, 0.0], "finite"),
        ([0.0, 0.0, np.inf], "finite"),
    ],
)
def test_invalid_initial_grasp_raises(r_b0, match):
    hand = _constant_acceleration_hand([0.1], [1.0])
    with pytest.raises(ValueError, match=match):
        simulate_pinch(hand, r_b0, PARAMS)


@pytest.mark.parametrize("name", ["sample_dt", "check_dt"])
def test_invalid_steps_raise(name):
    hand = _constant_acceleration_hand([0.1], [1.0])
    with pytest.raises(ValueError, match=name):
        simulate_pinch(hand, np.zeros(3), PARAMS, **{name: 0.0})


def test_relative_pose_of_results_is_consistent(regrasp):
    _, _, result = regrasp
    np.testing.assert_allclose(relative_pose_body(result.q_object, result.q_hand),
                               result.r_f_B, atol=1e-15)
    assert np.all(np.diff(result.t) > 0), "samples strictly increasing in time"


def test_a_budgeted_hand_stops_a_simulation_that_needs_more_evaluations():
    from drake_slide.pinch_sim import SimulationBudgetExceeded, budgeted
    from hardware_sim.pinch.hand_motion import velocity_pulse_hand_motion
    from planning.pinch.plan import hermite

    pulse = velocity_pulse_hand_motion(start=[0.6, 0.1, 0.3], direction=[0.6, 0.8],
                                       peak_speed=0.6, rise_time=0.04, fall_time=0.2,
                                       hold_before=0.05, hold_after=0.05)
    hand = HandMotion.from_trajectory(hermite(pulse.t, pulse.pose, pulse.velocity))
    r0 = np.array([-0.004, -0.008, math.pi - 0.1])
    calls = [0]

    def counted(t):
        calls[0] += 1
        return hand.evaluate_inside(t)

    full = simulate_pinch(HandMotion(counted, hand.start, hand.end, hand.breaks), r0,
                          PinchGraspParams(), settle_time=0.1, onset_hold_speed=1e-4)
    assert full.success and calls[0] > 100
    same = simulate_pinch(budgeted(hand, calls[0]), r0, PinchGraspParams(), settle_time=0.1,
                          onset_hold_speed=1e-4)
    np.testing.assert_array_equal(same.final_r_f_B, full.final_r_f_B)
    with pytest.raises(SimulationBudgetExceeded, match=f"more than {calls[0] // 2}"):
        simulate_pinch(budgeted(hand, calls[0] // 2), r0, PinchGraspParams(),
                       settle_time=0.1, onset_hold_speed=1e-4)
    with pytest.raises(ValueError, match="budget"):
        budgeted(hand, 0)
