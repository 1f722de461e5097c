"""Tests of the 1-DOF sliding template (thesis Sec. 4.1, Theorem 1, App. A)."""

from __future__ import annotations

import json
import math
from itertools import pairwise

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_slide import one_dof
from drake_slide.app import cli
from drake_slide.one_dof import (
    AccelerationSchedule,
    check_theorem1,
    forward_dynamics,
    inverse_dynamics,
    iterate_error_reduction,
    one_dof_plan,
    simulate_one_dof,
    theorem1_a_f_bound,
    theorem1_a_f_bound_appendix,
    theorem1_conditions,
    worst_case_error_reduction,
    worst_case_sliding_errors,
)

# Closed-form expressions evaluated in double precision: a few dozen roundings of ~1e-16.
CLOSED_FORM_RTOL = 1e-12
# Exact event-driven simulation against closed forms: same rounding budget, in metres for
# displacements of ~0.05 m (the brief's "~1e-12").
SIM_ATOL = 1e-12
# Slack on "|e_k| <= rho^k |e_0|": at a_f equal to the bound the ratio is exactly rho, so
# the check may only absorb rounding accumulated over a few iterations.
BOUND_RTOL = 1e-9

THESIS = dict(a_o=1.0, epsilon=0.2, a=0.4, rho=0.5)  # Sec. 4.1.4 example (a_o = unit)

# (a_f, a_o, a, d_goal): the thesis example, other ratios, a negative (mirrored) goal.
PLAN_CASES = [
    (1.7, 1.0, 0.4, 0.05),
    (3.0, 1.0, 0.9, 0.01),
    (1.05, 1.0, 0.05, 0.2),
    (25.0, 1.568, 0.3, 0.003),
    (1.7, 1.0, 0.4, -0.05),
]

accels = st.floats(-10.0, 10.0, allow_nan=False)
positive = st.floats(0.05, 10.0)


# ---------------------------------------------------------------------------------------
# Forward and inverse dynamics
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "d_dot, finger_accel, expected, why",
    [
        (0.3, 0.5, -1.0 - 0.5, "sliding ahead: friction -a_o on the object"),
        (-0.3, 0.5, 1.0 - 0.5, "sliding behind: friction +a_o on the object"),
        (0.0, 0.7, 0.0, "|q_f_ddot| < a_o sticks"),
        (0.0, -1.0, 0.0, "|q_f_ddot| = a_o still sticks (<=)"),
        (0.0, -1.7, -1.0 + 1.7, "braking harder than a_o starts slip, object -a_o"),
        (0.0, 2.5, 1.0 - 2.5, "accelerating harder than a_o starts slip, object +a_o"),
    ],
)
def test_forward_dynamics_cases(d_dot, finger_accel, expected, why):
    np.testing.assert_allclose(
        forward_dynamics(d_dot, finger_accel, 1.0), expected, rtol=CLOSED_FORM_RTOL, err_msg=why
    )


def test_forward_dynamics_matches_plan_phase_two():
    """During T2 the object decelerates at a_o: d_ddot = a_f - a_o, as Eq. (4.3) needs."""
    plan = one_dof_plan(1.7, 1.0, 0.4, 0.05)
    d_ddot_start = forward_dynamics(0.0, -plan.a_f, plan.a_o)
    d_ddot_sliding = forward_dynamics(1e-3, -plan.a_f, plan.a_o)
    np.testing.assert_allclose(
        [d_ddot_start, d_ddot_sliding], [plan.a_f - plan.a_o] * 2, rtol=CLOSED_FORM_RTOL,
        err_msg="the relative acceleration that gives Eq. (4.3)'s triangle area",
    )


def test_inverse_dynamics_sticking_returns_interval():
    answer = inverse_dynamics(0.0, 0.0, 2.0)
    assert (answer.low, answer.high) == (-2.0, 2.0)
    assert not answer.is_unique
    with pytest.raises(ValueError, match="unique value"):
        _ = answer.value
    for u in (-2.0, 0.0, 1.99, 2.0):
        assert answer.contains(u)
        assert forward_dynamics(0.0, u, 2.0) == 0.0, f"u = {u} inside the interval must stick"


@settings(max_examples=200, deadline=None)
@given(d_dot=st.one_of(st.just(0.0), accels), d_ddot=accels, a_o=positive)
def test_inverse_then_forward_returns_the_input(d_dot, d_ddot, a_o):
    answer = inverse_dynamics(d_dot, d_ddot, a_o)
    if d_dot == 0.0 and d_ddot == 0.0:
        assert not answer.is_unique
        return
    d_ddot_back = forward_dynamics(d_dot, answer.value, a_o)
    np.testing.assert_allclose(
        d_ddot_back, d_ddot, rtol=CLOSED_FORM_RTOL, atol=CLOSED_FORM_RTOL * (a_o + 10),
        err_msg=f"inverse({d_dot}, {d_ddot}, {a_o}) = {answer.value} does not invert",
    )


@settings(max_examples=200, deadline=None)
@given(d_dot=st.one_of(st.just(0.0), accels), u=accels, a_o=positive)
def test_forward_then_inverse_contains_the_finger_acceleration(d_dot, u, a_o):
    answer = inverse_dynamics(d_dot, forward_dynamics(d_dot, u, a_o), a_o)
    tol = CLOSED_FORM_RTOL * (a_o + 10)
    assert answer.low - tol <= u <= answer.high + tol, (d_dot, u, a_o, answer)


@pytest.mark.parametrize(
    "func, kwargs, match",
    [
        (forward_dynamics, dict(d_dot=math.nan, finger_acceleration=0.0, a_o=1.0), "d_dot"),
        (forward_dynamics, dict(d_dot=0.0, finger_acceleration=math.inf, a_o=1.0),
         "finger_acceleration"),
        (forward_dynamics, dict(d_dot=0.0, finger_acceleration=0.0, a_o=0.0), "a_o = 0.0"),
        (inverse_dynamics, dict(d_dot=0.0, d_ddot=0.0, a_o=-1.0), "a_o = -1.0 breaks"),
        (inverse_dynamics, dict(d_dot=0.0, d_ddot="x", a_o=1.0), "d_ddot"),
    ],
)
def test_dynamics_reject_bad_input(func, kwargs, match):
    with pytest.raises(ValueError, match=match):
        func(**kwargs)


# ---------------------------------------------------------------------------------------
# The three-phase plan, Eqs. (4.1)-(4.5)
# ---------------------------------------------------------------------------------------


def _assert_plan_equations(plan):
    a_f, a_o, a, d = plan.a_f, plan.a_o, plan.a, abs(plan.d_goal)
    t1, t2, t3, t4 = plan.phase_times
    scale = max(t1, t2, t3) ** 2 * max(a_f, a_o)
    np.testing.assert_allclose(2 * a * t1, a_f * t2, rtol=CLOSED_FORM_RTOL, err_msg="Eq. (4.1)")
    np.testing.assert_allclose(a_o * (t2 + t3), a * (2 * t1 - t3), rtol=CLOSED_FORM_RTOL,
                               atol=CLOSED_FORM_RTOL * scale, err_msg="Eq. (4.2)")
    np.testing.assert_allclose(d, 0.5 * (a_f - a_o) * (t2**2 + t2 * t3), rtol=CLOSED_FORM_RTOL,
                               err_msg="Eq. (4.3)")
    np.testing.assert_allclose(t4, t1 - t3, rtol=CLOSED_FORM_RTOL, err_msg="Eq. (4.4)")
    assert t4 > 0, "T4 = T1 - T3 must be positive when a_f > a_o > a > 0"


@pytest.mark.parametrize("a_f, a_o, a, d_goal", PLAN_CASES)
def test_plan_satisfies_equations_and_returns_the_finger_to_rest(a_f, a_o, a, d_goal):
    plan = one_dof_plan(a_f, a_o, a, d_goal)
    _assert_plan_equations(plan)
    s = np.sign(d_goal)
    schedule = plan.schedule()
    assert schedule.accelerations == (s * a, -s * a_f, s * a)
    np.testing.assert_allclose(schedule.durations, [plan.T1, plan.T2, plan.T34], rtol=0,
                               err_msg="segments T1, T2, T3 + T4")
    q, v = plan.finger_motion([plan.T1, plan.T1 + plan.T2, plan.duration])
    np.testing.assert_allclose(v[1], -v[0], rtol=CLOSED_FORM_RTOL,
                               err_msg="Eq. (4.1): velocity reverses over T2")
    np.testing.assert_allclose([q[2], v[2]], [0.0, 0.0], atol=SIM_ATOL,
                               err_msg="zero net finger displacement and velocity")


@settings(max_examples=100, deadline=None)
@given(
    a_o=st.floats(0.1, 20.0),
    a_ratio=st.floats(0.01, 0.99),
    a_f_ratio=st.floats(1.01, 50.0),
    d_goal=st.floats(1e-5, 1.0) | st.floats(-1.0, -1e-5),
)
def test_plan_equations_hold_for_any_valid_input(a_o, a_ratio, a_f_ratio, d_goal):
    _assert_plan_equations(one_dof_plan(a_f_ratio * a_o, a_o, a_ratio * a_o, d_goal))


def test_negative_goal_mirrors_the_plan():
    pos, neg = one_dof_plan(1.7, 1.0, 0.4, 0.05), one_dof_plan(1.7, 1.0, 0.4, -0.05)
    np.testing.assert_allclose(neg.phase_times, pos.phase_times, rtol=0,
                               err_msg="mirrored plan has the same durations")
    assert neg.schedule().accelerations == tuple(-x for x in pos.schedule().accelerations)
    t = np.linspace(0, pos.duration, 7)
    np.testing.assert_allclose(neg.finger_acceleration(t), -pos.finger_acceleration(t), rtol=0,
                               err_msg="mirrored acceleration profile")


def test_zero_goal_gives_zero_duration_plan_that_does_nothing():
    plan = one_dof_plan(1.7, 1.0, 0.4, 0.0)
    assert plan.duration == 0.0 and plan.direction == 1.0
    np.testing.assert_array_equal(plan.phase_times, np.zeros(4))
    sim = simulate_one_dof(plan.schedule(), a_o_true=1.0)
    assert (sim.final_d, sim.end_time) == (0.0, 0.0)


@pytest.mark.parametrize(
    "a_f, a_o, a, d_goal, match",
    [
        (0.9, 1.0, 0.4, 0.05, r"a_f = 0\.9 breaks 'a_f > a_o = 1'"),
        (1.0, 1.0, 0.4, 0.05, r"a_f = 1\.0 breaks 'a_f > a_o = 1'"),
        (1.7, 0.4, 0.4, 0.05, r"a_o = 0\.4 breaks 'a_o > a = 0\.4'"),
        (1.7, 1.0, 0.0, 0.05, r"a = 0\.0 breaks 'a > 0'"),
        (1.7, 1.0, -0.1, 0.05, r"a = -0\.1 breaks 'a > 0'"),
        (math.inf, 1.0, 0.4, 0.05, "a_f = inf"),
        (1.7, math.nan, 0.4, 0.05, "a_o = nan"),
        (1.7, 1.0, 0.4, math.nan, "d_goal = nan"),
        (1.7, 1.0, 0.4, "5 cm", "d_goal = '5 cm' is not a number"),
    ],
)
def test_plan_rejects_bad_input(a_f, a_o, a, d_goal, match):
    with pytest.raises(ValueError, match=match):
        one_dof_plan(a_f, a_o, a, d_goal)


def test_schedule_rejects_bad_input():
    with pytest.raises(ValueError, match=r"durations\[1\] = -0\.1 breaks"):
        AccelerationSchedule(durations=(0.1, -0.1), accelerations=(1.0, 1.0))
    with pytest.raises(ValueError, match="accelerations has 1 entries, expected 2"):
        AccelerationSchedule(durations=(0.1, 0.1), accelerations=(1.0,))
    with pytest.raises(ValueError, match="accelerations"):
        AccelerationSchedule(durations=(0.1,), accelerations=(math.nan,))


# ---------------------------------------------------------------------------------------
# Theorem 1
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("a_o", [1.0, 2.5, 0.16 * 9.8])
def test_theorem1_reproduces_the_thesis_example(a_o):
    """eps = 0.2, a = 0.4 a_o: rho > 0.167, and rho = 0.5 needs a_f >= 1.7 a_o (Sec. 4.1.4)."""
    c = theorem1_conditions(a_o, 0.2, 0.4 * a_o, 0.5)
    assert round(c.rho_min, 3) == 0.167, c.rho_min
    np.testing.assert_allclose(c.rho_min, 1 / 6, rtol=CLOSED_FORM_RTOL, err_msg="rho_min")
    np.testing.assert_allclose(c.a_f_min, 1.7 * a_o, rtol=CLOSED_FORM_RTOL,
                               err_msg="a_f bound, theorem statement")
    np.testing.assert_allclose(theorem1_a_f_bound_appendix(a_o, 0.2, 0.4 * a_o, 0.5),
                               1.7 * a_o, rtol=CLOSED_FORM_RTOL, err_msg="a_f bound, App. A")
    np.testing.assert_allclose([c.a_min, c.a_max], [0.0, 0.8 * a_o], rtol=CLOSED_FORM_RTOL,
                               atol=0, err_msg="a in (max(0, a_o(2 eps - 1)), a_o(1 - eps))")
    assert c.rho_max == 1.0


@settings(max_examples=150, deadline=None)
@given(
    epsilon=st.floats(0.01, 0.65),
    a_frac=st.floats(0.01, 0.99),
    rho_frac=st.floats(0.01, 0.99),
    a_o=st.floats(0.1, 10.0),
)
def test_theorem1_bound_forms_agree_and_equal_the_overshoot_condition(
    epsilon, a_frac, rho_frac, a_o
):
    """Statement form == App. A form == the a_f that makes d_3 = rho d_goal (Eq. A.2)."""
    a_min, a_max = one_dof.theorem1_a_bounds(a_o, epsilon)
    a = a_min + a_frac * (a_max - a_min)
    rho_min = one_dof.theorem1_rho_min(a_o, epsilon, a)
    rho = rho_min + rho_frac * (1 - rho_min)
    bound = theorem1_a_f_bound(a_o, epsilon, a, rho)
    np.testing.assert_allclose(theorem1_a_f_bound_appendix(a_o, epsilon, a, rho), bound,
                               rtol=1e-9, err_msg="App. A and statement forms")
    assert bound > a_o * (1 + epsilon), "the bound makes the high-friction case slip"
    _, d3 = worst_case_sliding_errors(a_f=bound, a_o=a_o, a=a, epsilon=epsilon, d_goal=1.0)
    # Near rho_min the bound is large and its conditioning worse: relative 1e-9 covers it.
    np.testing.assert_allclose(d3, rho, rtol=1e-9, err_msg="d_3 / d_goal at the bound")


def test_theorem1_bound_grows_as_rho_shrinks():
    """Remark 1: smaller rho needs a larger minimum a_f."""
    rhos = np.linspace(0.17, 0.99, 30)
    bounds = [theorem1_a_f_bound(1.0, 0.2, 0.4, r) for r in rhos]
    assert np.all(np.diff(bounds) < 0), bounds


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(epsilon=2 / 3), r"epsilon = 0\.666666\d* breaks 'epsilon < 0\.666667'"),
        (dict(epsilon=0.7), r"epsilon = 0\.7 breaks 'epsilon < 0\.666667'"),
        (dict(epsilon=0.0), r"epsilon = 0\.0 breaks 'epsilon > 0'"),
        (dict(epsilon=-0.1), r"epsilon = -0\.1 breaks 'epsilon > 0'"),
        (dict(a=0.8), r"a = 0\.8 breaks 'a < 0\.8'"),
        (dict(a=0.0), r"a = 0\.0 breaks 'a > 0'"),
        (dict(epsilon=0.6, a=0.15, rho=0.9), r"a = 0\.15 breaks 'a > 0\.2'"),  # a_o(2eps-1)
        (dict(rho=1 / 6), r"rho = 0\.1666\d* breaks 'rho > 0\.166667'"),
        (dict(rho=0.1), r"rho = 0\.1 breaks 'rho > 0\.166667'"),
        (dict(rho=1.0), r"rho = 1\.0 breaks 'rho < 1'"),
        (dict(a_f=1.69), r"a_f = 1\.69 breaks 'a_f >= a_f_min = 1\.7'"),
        (dict(a_f=1.0), r"a_f = 1\.0 breaks 'a_f > a_o = 1'"),
        (dict(a_f=math.nan), "a_f = nan"),
    ],
)
def test_check_theorem1_rejects_each_broken_condition(kwargs, match):
    args = dict(THESIS, a_f=1.7) | kwargs
    with pytest.raises(ValueError, match=match):
        check_theorem1(**args)


def test_check_theorem1_accepts_the_bound_itself():
    c = check_theorem1(**THESIS, a_f=1.7)
    assert c.a_f_min == pytest.approx(1.7, rel=CLOSED_FORM_RTOL)


# ---------------------------------------------------------------------------------------
# Exact simulator
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("a_f, a_o, a, d_goal", PLAN_CASES)
def test_simulation_with_planned_friction_reaches_the_goal(a_f, a_o, a, d_goal):
    plan = one_dof_plan(a_f, a_o, a, d_goal)
    sim = simulate_one_dof(plan.schedule(), a_o_true=a_o)
    np.testing.assert_allclose(sim.final_d, d_goal, rtol=0, atol=SIM_ATOL, err_msg="final d")
    np.testing.assert_allclose([sim.final_q_f, sim.final_v_f, sim.final_d_dot], 0.0,
                               atol=SIM_ATOL, err_msg="finger and object at rest, finger home")
    slide = "slip+" if d_goal > 0 else "slip-"
    assert sim.modes == ("stick", slide, slide, "stick")
    assert [e.kind for e in sim.events] == [
        "start", "break", "slip", "break", "stick", "schedule_end", "end"
    ]
    times = {e.kind: e.time for e in sim.events}
    np.testing.assert_allclose(
        [times["slip"], times["stick"], times["end"]],
        [plan.T1, plan.T1 + plan.T2 + plan.T3, plan.duration],
        rtol=CLOSED_FORM_RTOL, err_msg="slip at T1, re-stick at T1+T2+T3 (Eq. 4.2), end",
    )
    assert sim.sliding_intervals == [(times["slip"], times["stick"])]


# App. A's triangles assume the object sticks at a and slips at a_f for both frictions.
TRIANGLE_CASES = [
    (*case, eps)
    for case in PLAN_CASES
    for eps in (0.05, 0.2, 0.3)
    if case[2] < case[1] * (1 - eps) and case[0] > case[1] * (1 + eps)
]


@pytest.mark.parametrize("a_f, a_o, a, d_goal, epsilon", TRIANGLE_CASES)
def test_simulated_worst_case_errors_match_triangle_areas(a_f, a_o, a, d_goal, epsilon):
    """Undershoot for mu0 (1 + eps) is d_2 (A.1); overshoot for mu0 (1 - eps) is d_3 (A.2)."""
    plan = one_dof_plan(a_f, a_o, a, d_goal)
    d2, d3 = worst_case_sliding_errors(a_f=a_f, a_o=a_o, a=a, epsilon=epsilon, d_goal=d_goal)
    assert d2 < d3, "App. A: d_2 < d_3 for any a_f > a_o"
    s = np.sign(d_goal)
    low = simulate_one_dof(plan.schedule(), a_o_true=a_o * (1 - epsilon))
    high = simulate_one_dof(plan.schedule(), a_o_true=a_o * (1 + epsilon))
    np.testing.assert_allclose(s * (low.final_d - d_goal), d3, rtol=1e-10, atol=SIM_ATOL,
                               err_msg="overshoot d_3, Eq. (A.2)")
    np.testing.assert_allclose(s * (d_goal - high.final_d), d2, rtol=1e-10, atol=SIM_ATOL,
                               err_msg="undershoot d_2, Eq. (A.1)")


def _time_stepping_reference(schedule, a_o_true, dt):
    """Independent first-order time-stepping of Coulomb friction (velocity-level impulses).

    Each step the friction impulse on the object is whatever makes it move with the
    finger, clipped to +-a_o_true dt: no events, no mode logic.
    """
    n = int(round(schedule.duration / dt))
    t = np.arange(1, n + 1) * dt
    q_f, v_f = schedule.finger_motion(t)
    q_o, v_o = 0.0, 0.0
    for v_f_next in v_f:
        v_o += min(max(v_f_next - v_o, -a_o_true * dt), a_o_true * dt)
        q_o += v_o * dt
    return q_o - q_f[-1], v_o - v_f[-1]


@settings(max_examples=25, deadline=None)
@given(
    durations=st.lists(st.floats(0.02, 0.3), min_size=1, max_size=4),
    accel_seed=st.integers(0, 2**32 - 1),
    a_o_true=st.floats(0.3, 2.0),
)
def test_simulation_matches_independent_time_stepping(durations, accel_seed, a_o_true):
    rng = np.random.default_rng(accel_seed)
    durations = [round(d, 2) for d in durations]  # whole steps of the reference
    schedule = AccelerationSchedule(tuple(durations), tuple(rng.uniform(-4, 4, len(durations))))
    sim = simulate_one_dof(schedule, a_o_true=a_o_true, settle=False)
    dt = 1e-4
    d_ref, d_dot_ref = _time_stepping_reference(schedule, a_o_true, dt)
    # First-order scheme: it detects each mode switch up to one step late, an error of
    # ~ |accel| dt = 4e-4 m/s per switch. The worst over 200 seeded random schedules was
    # 7e-5 m and 1e-4 m/s, so 5e-4 is a 5x margin that still catches a wrong sign or mode.
    np.testing.assert_allclose(sim.final_d, d_ref, atol=5e-4, err_msg="d at schedule end")
    np.testing.assert_allclose(sim.final_d_dot, d_dot_ref, atol=5e-4,
                               err_msg="d_dot at schedule end")


@settings(max_examples=60, deadline=None)
@given(
    durations=st.lists(st.floats(0.0, 0.5), min_size=0, max_size=6),
    accel_seed=st.integers(0, 2**32 - 1),
    a_o_true=st.floats(0.1, 3.0),
    v_f0=st.floats(-0.5, 0.5),
)
def test_simulation_invariants(durations, accel_seed, a_o_true, v_f0):
    """Continuity at events, Coulomb bound and mode-consistent accelerations."""
    rng = np.random.default_rng(accel_seed)
    accelerations = tuple(rng.uniform(-5, 5, len(durations)))
    sim = simulate_one_dof(AccelerationSchedule(tuple(durations), accelerations),
                           a_o_true=a_o_true, v_f0=v_f0)
    assert sim.final_d_dot == 0.0 and sim.events[-1].mode == "stick", "settles to sticking"
    tol = 1e-12 * (1 + sim.end_time) ** 2 * 5
    for before, after in pairwise(sim.segments):
        np.testing.assert_allclose(after.t0, before.t1, rtol=0, atol=0, err_msg="contiguous")
        end = np.array(before.state_at(before.t1))
        start = np.array([after.q_f0, after.v_f0, after.d0, after.d_dot0])
        np.testing.assert_allclose(start, end, atol=tol, err_msg="state continuous at events")
    for seg in sim.segments:
        object_accel = seg.finger_acceleration + seg.d_ddot
        if seg.mode == "stick":
            assert seg.d_dot0 == 0.0 and seg.d_ddot == 0.0
            assert abs(object_accel) <= a_o_true * (1 + 1e-12)
        else:
            sign = 1.0 if seg.mode == "slip+" else -1.0
            np.testing.assert_allclose(object_accel, -sign * a_o_true, rtol=1e-12,
                                       err_msg="sliding object feels exactly -+a_o_true")
            assert sign * seg.d_dot0 >= 0.0, "mode sign agrees with d_dot"


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_finger_acceleration_equal_to_friction_limit_sticks(sign):
    """Sec. 4.1.1: d_dot = 0 and |q_f_ddot| <= a_o sticks, including equality."""
    sim = simulate_one_dof(AccelerationSchedule((0.3, 0.2), (sign * 0.8, -sign * 0.8)),
                           a_o_true=0.8)
    assert set(sim.modes) == {"stick"}, sim.modes
    assert "slip" not in [e.kind for e in sim.events]
    assert sim.final_d == 0.0


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_sliding_that_stops_at_the_friction_limit_sticks(sign):
    """Brake at 2 a_o (slip, d_dot = 0.1 m/s after 0.1 s), then push at exactly a_o: d_dot
    reaches 0 after 0.05 s with |q_f_ddot| = a_o, so the object sticks, not reverses."""
    sim = simulate_one_dof(AccelerationSchedule((0.1, 0.2), (-sign * 2.0, sign * 1.0)),
                           a_o_true=1.0)
    kinds = [e.kind for e in sim.events]
    assert "stick" in kinds and "reverse" not in kinds, kinds
    assert sim.modes[-1] == "stick"
    # d = 0.5 * 1 * 0.1^2 + 0.1 * 0.05 - 0.5 * 2 * 0.05^2 = 0.0075 m
    np.testing.assert_allclose(sim.final_d, sign * 0.0075, rtol=CLOSED_FORM_RTOL,
                               err_msg="two triangles of relative velocity")


def test_slip_in_a_subnormal_segment_does_not_leave_a_stale_mode():
    """Regression (found by hypothesis): slip starting in a 5e-324 s segment moves nothing,
    so at the next break the object is at relative rest and must stick under |u| < a_o."""
    # d_ddot = 1.3 - 1 = 0.3 and 0.3 * 5e-324 rounds to 0: d_dot stays exactly 0.
    sim = simulate_one_dof(AccelerationSchedule((5e-324, 0.5), (-1.3, 0.15)), a_o_true=1.0)
    assert sim.modes[-1] == "stick" and sim.final_d == 0.0, sim.segments


def test_slip_reversal_is_an_event():
    """Drag the object forward, then brake hard: d_dot crosses zero and slip reverses."""
    sim = simulate_one_dof(AccelerationSchedule((0.2, 0.4), (3.0, -3.0)), a_o_true=1.0)
    kinds = [e.kind for e in sim.events]
    assert kinds[:5] == ["start", "slip", "break", "reverse", "schedule_end"], kinds
    assert sim.modes[:3] == ("slip-", "slip-", "slip+")
    reverse = next(e for e in sim.events if e.kind == "reverse")
    # d_dot(0.2) = (1 - 3) 0.2 = -0.4, then d_ddot = 1 + 3 = 4: zero 0.1 s after the break.
    np.testing.assert_allclose(reverse.time, 0.3, rtol=CLOSED_FORM_RTOL, err_msg="t reverse")


def test_dense_samples_integrate_to_the_final_displacement():
    plan = one_dof_plan(1.7, 1.0, 0.4, 0.05)
    sim = simulate_one_dof(plan.schedule(), a_o_true=0.8)
    x = sim.dense(20001)
    assert np.all(np.isin(sim.event_times, x.t)), "event times are sample points"
    # Trapezoid rule on a piecewise-linear d_dot with kinks at sample points is exact up to
    # rounding; 1e-9 m leaves room for the sum of 2e4 terms.
    np.testing.assert_allclose(np.trapezoid(x.d_dot, x.t), sim.final_d, atol=1e-9,
                               err_msg="integral of the relative velocity")
    np.testing.assert_allclose(x.q_o - x.q_f, x.d, atol=SIM_ATOL, err_msg="d = q_o - q_f")
    assert np.all(x.d_dot[~x.sliding] == 0.0), "no relative motion while sticking"
    with pytest.raises(ValueError, match="end_time"):
        sim.sample([sim.end_time + 1.0])


def test_simulator_rejects_bad_input():
    schedule = one_dof_plan(1.7, 1.0, 0.4, 0.05).schedule()
    with pytest.raises(ValueError, match="a_o_true = 0.0 breaks 'a_o_true > 0'"):
        simulate_one_dof(schedule, a_o_true=0.0)
    with pytest.raises(ValueError, match="not an AccelerationSchedule"):
        simulate_one_dof([(1.0, 0.1)], a_o_true=1.0)
    with pytest.raises(ValueError, match="d0 = nan"):
        simulate_one_dof(schedule, a_o_true=1.0, d0=math.nan)


# ---------------------------------------------------------------------------------------
# Iterative error reduction, Fig. 4.4
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("a_f_over_bound", [1.0, 1.3, 3.0])
@pytest.mark.parametrize("d_goal", [0.05, -0.02])
def test_error_shrinks_at_least_as_fast_as_rho_k(a_f_over_bound, d_goal):
    bound = theorem1_a_f_bound(**{k: THESIS[k] for k in ("a_o", "epsilon", "a", "rho")})
    a_f = a_f_over_bound * bound
    k = np.arange(9)
    for result in worst_case_error_reduction(a_f=a_f, a_o=1.0, a=0.4, d_goal=d_goal,
                                             epsilon=0.2, iterations=8):
        ratio = np.abs(result.normalized_errors) / THESIS["rho"] ** k
        assert np.all(ratio <= 1 + BOUND_RTOL), (result.a_o_true, ratio)
        assert result.errors[0] == d_goal


def test_error_ratios_are_the_appendix_rates():
    """At the bound: low friction overshoots by exactly rho (A.5), high friction undershoots
    by rho (a_o + a - a_eps) / (a_o + a + a_eps) (A.4), every iteration."""
    low, high = worst_case_error_reduction(a_f=1.7, a_o=1.0, a=0.4, d_goal=0.05, epsilon=0.2,
                                           iterations=6)
    np.testing.assert_allclose(low.ratios, 0.5, rtol=1e-10, err_msg="|e_k+1/e_k| = rho")
    np.testing.assert_allclose(high.ratios, 0.5 * 1.2 / 1.6, rtol=1e-10, err_msg="(A.4)")
    assert np.all(np.diff(np.sign(low.errors)) != 0), "overshoot alternates the error sign"
    assert np.all(high.errors > 0), "undershoot keeps the error sign"


def test_a_f_below_the_bound_breaks_the_rate():
    """The bound is tight: a_f = 1.6 a_o, below 1.7 a_o but above the 1.467 a_o that the
    undershoot d_2 alone would need, lets the low-friction error exceed rho^k."""
    low, _ = worst_case_error_reduction(a_f=1.6, a_o=1.0, a=0.4, d_goal=0.05, epsilon=0.2,
                                        iterations=6)
    assert np.abs(low.normalized_errors[-1]) > 0.5**6 * 1.1


def test_an_undershoot_only_bound_would_not_reproduce_the_thesis_rate():
    """Reading App. A's last paragraph literally (bound from d_2 <= rho d_goal) gives
    a_f = 1.467 a_o: the undershoot then shrinks by rho, but the overshoot only by 2/3."""
    a_o, eps, a, rho = 1.0, 0.2, 0.4, 0.5
    a_eps = eps * a_o
    a_f_d2 = (a * a_eps + rho * a_o * (a + a_o + a_eps)) / (rho * (a + a_o + a_eps) - a_eps)
    np.testing.assert_allclose(a_f_d2, 1.4667, rtol=1e-4, err_msg="d_2-only bound")
    low, high = worst_case_error_reduction(a_f=a_f_d2, a_o=a_o, a=a, d_goal=0.05,
                                           epsilon=eps, iterations=3)
    np.testing.assert_allclose(high.ratios, rho, rtol=1e-10, err_msg="undershoot rate")
    np.testing.assert_allclose(low.ratios, 2 / 3, rtol=1e-10, err_msg="overshoot rate")


def test_exact_friction_converges_in_one_iteration():
    result = iterate_error_reduction(a_f=1.7, a_o=1.0, a=0.4, d_goal=0.05, a_o_true=1.0,
                                     iterations=3)
    np.testing.assert_allclose(result.errors[1:], 0.0, atol=SIM_ATOL, err_msg="no error left")


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(d_goal=0.0), "d_goal = 0.0 breaks 'd_goal != 0'"),
        (dict(iterations=0), "iterations = 0 breaks"),
        (dict(iterations=2.5), "iterations = 2.5 breaks"),
        (dict(a_o_true=-1.0), "a_o_true = -1.0 breaks"),
    ],
)
def test_iteration_rejects_bad_input(kwargs, match):
    args = dict(a_f=1.7, a_o=1.0, a=0.4, d_goal=0.05, a_o_true=0.8, iterations=3) | kwargs
    with pytest.raises(ValueError, match=match):
        iterate_error_reduction(**args)


# ---------------------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------------------


def test_cli_writes_summary_and_figures(tmp_path, capsys):
    assert cli.main(["one-dof", "--out", str(tmp_path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["inputs"]["a_f_source"] == "theorem1_bound"
    np.testing.assert_allclose(summary["inputs"]["a_f"], 1.7, rtol=CLOSED_FORM_RTOL,
                               err_msg="default a_f is the thesis bound")
    assert summary["theorem1"]["satisfied"] is True
    assert summary["error_reduction"]["within_rho_k_bound"] is True
    np.testing.assert_allclose(summary["nominal_simulation"]["final_d"], 0.05, atol=SIM_ATOL,
                               err_msg="nominal execution reaches d_goal")
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk == summary
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == sorted(summary["files"]), "no temporary files left behind"
    for name in summary["files"][1:]:
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name


def test_cli_table_and_a_f_below_bound(tmp_path, capsys):
    assert cli.main(["one-dof", "--out", str(tmp_path), "--a-f", "1.3", "--iterations", "3"]) == 0
    out = capsys.readouterr().out
    assert "NOT satisfied: a_f = 1.3 breaks 'a_f >= a_f_min = 1.7'" in out
    assert "for both cases: NO" in out
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["error_reduction"]["within_rho_k_bound"] is False


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--eps", "0.7"], "epsilon = 0.7 breaks 'epsilon < 0.666667'; Theorem 1 gives no"),
        (["--a-f", "0.5"], "a_f = 0.5 breaks 'a_f > a_o = 1'"),
        (["--d-goal", "0"], "--d-goal = 0.0 breaks 'd_goal != 0'"),
        (["--iterations", "0"], "--iterations = 0 breaks"),
        (["--rho", "nan"], "--rho = nan breaks 'finite'"),
    ],
)
def test_cli_reports_bad_input(tmp_path, capsys, argv, message):
    assert cli.main(["one-dof", "--out", str(tmp_path), *argv]) == 2
    assert message in capsys.readouterr().err
