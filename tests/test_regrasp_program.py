"""The 15-variable dynamic regrasp program (Secs. 4.5, 4.7.1): plan, validation, BCs,
inverse dynamics by forward simulation, exact Jacobians, and bad input.

The thesis example is solved once per module (a solve is ~0.3-1 s) and reused.
"""

import math

import numpy as np
import pytest

from drake_slide.app.commands.plan import plan_summary
from drake_slide.dual import seed
from drake_slide.params import ArmLimits, PinchGraspParams
from drake_slide.pinch import gamma_max
from drake_slide.pinch_sim import HandMotion, simulate_pinch
from planning.pinch.arm3r import Arm3R
from planning.pinch.problems import THESIS_GOAL, THESIS_INIT
from planning.pinch.regrasp_program import (
    CONSTRAINT_NAMES,
    PlannerConfig,
    RegraspProblem,
    dense_motion,
    plan_dynamic_regrasp,
    residuals,
    warn_if_radians,
)
from planning.pinch.validation import GOAL_TOLERANCE

# Boundary conditions hold by construction (cubics with the given end values, Chebyshev
# node 0 at tau = 0); what is left is rounding in the world <-> body rotations.
BC_ATOL = 1e-9
# Phase-to-phase continuity of the closed-form samples: the same numbers handed on,
# up to rounding.
CONTINUITY_ATOL = 1e-10
# Forward simulation vs the planned cubic r_f^B(t) in the slide: measured ~3e-9 m and
# 2.4e-8 rad (12-node Chebyshev quadrature of the inverse dynamics, the hand as a
# cubic Hermite on 2 ms knots, DOP853 at rtol 1e-10); ~30x margin.
INVERSE_DYNAMICS_ATOL = (1e-7, 1e-6)
# Central differences with relative step 1e-6: truncation ~1e-12 and rounding ~1e-10
# relative to the largest Jacobian entry (measured <= 3e-10); 1e-6 leaves room.
FD_STEP = 1e-6
FD_RTOL = 1e-6
# Joint-limit check at 1 ms on the saved joint spline: the planner keeps to
# limit_scale = 0.9 of Table 4.1 at its samples; the spline's second derivative is
# piecewise linear between 2 ms knots, so allow 2 % of the limit above that.
SPLINE_LIMIT_SLACK = 0.02


@pytest.fixture(scope="module")
def thesis_plan():
    return plan_dynamic_regrasp(THESIS_INIT, THESIS_GOAL)


@pytest.fixture(scope="module")
def thesis_problem():
    return RegraspProblem(THESIS_INIT, THESIS_GOAL, params=PinchGraspParams(), arm=Arm3R(),
                          config=PlannerConfig())


@pytest.fixture(scope="module")
def impossible_plan():
    """Table 4.1 limits scaled to 5 %: the thesis motion needs ~0.63 of the full ones."""
    return plan_dynamic_regrasp(THESIS_INIT, THESIS_GOAL,
                                arm=Arm3R(limits=ArmLimits().scaled(0.05)))


def _values(traj, t):
    return np.asarray(traj.vector_values(np.asarray(t, float))).T


def test_thesis_example_plans_and_validates(thesis_plan):
    plan = thesis_plan
    assert plan.success, plan.reason
    assert plan.solver == "snopt"
    v = plan.validation
    assert v is not None and v.valid, v.failures if v else None
    assert v.sticking_held
    assert math.hypot(v.final_error[0], v.final_error[1]) <= GOAL_TOLERANCE[0]
    assert abs(v.final_error[2]) <= GOAL_TOLERANCE[1]
    for kind, margin in v.joint_limit_margin.items():
        assert margin <= 0.0, f"{kind} limit exceeded by {margin} on the 1 ms grid"
    util = plan.constraint_residuals["utilisation"]
    assert 0.0 < util <= PlannerConfig().limit_scale
    assert np.all(plan.phase_times >= PlannerConfig().min_phase_time)
    for name in CONSTRAINT_NAMES:
        assert plan.constraint_residuals[name] <= PlannerConfig().feasibility_tolerance, name


def test_saved_joint_spline_respects_table_4_1_at_1ms(thesis_plan):
    plan = thesis_plan
    t = np.arange(0.0, plan.total_time, 1e-3)
    lim = plan.limits
    scale = PlannerConfig().limit_scale + SPLINE_LIMIT_SLACK
    q = _values(plan.joint_q, t)
    qd = _values(plan.joint_q.derivative(1), t)
    qdd = _values(plan.joint_q.derivative(2), t)
    assert np.all((q >= lim.position_min) & (q <= lim.position_max)), "joint position"
    assert np.all(np.abs(qd) <= scale * lim.velocity_max), "joint velocity"
    assert np.all(np.abs(qdd) <= scale * lim.acceleration_max), "joint acceleration"


def test_boundary_conditions_and_rest(thesis_plan):
    plan = thesis_plan
    t1, t12 = plan.sliding_interval
    total = plan.total_time
    r_f = plan.r_f_B
    r_dot = plan.r_f_B.derivative(1)
    np.testing.assert_allclose(r_f.value(t1).ravel(), THESIS_INIT, atol=BC_ATOL,
                               err_msg="r_f^B(T1) = r_init")
    np.testing.assert_allclose(r_f.value(t12).ravel(), THESIS_GOAL, atol=BC_ATOL,
                               err_msg="r_f^B(T1 + T2) = r_goal")
    for t in (t1, t12):
        np.testing.assert_allclose(r_dot.value(t).ravel(), 0.0, atol=BC_ATOL,
                                   err_msg=f"zero relative velocity at t = {t:.3f} s")
    # Sticking phases: the finger stays at r_init before T1 and at r_goal after T1 + T2.
    stick1 = np.linspace(0.0, t1, 7)
    stick3 = np.linspace(t12, total, 7)
    np.testing.assert_allclose(_values(r_f, stick1), np.tile(THESIS_INIT, (7, 1)),
                               atol=BC_ATOL, err_msg="r_f^B = r_init while sticking")
    np.testing.assert_allclose(_values(r_f, stick3), np.tile(THESIS_GOAL, (7, 1)),
                               atol=BC_ATOL, err_msg="r_f^B = r_goal while sticking")
    for name in ("q_object", "q_hand", "joint_q"):
        d = getattr(plan, name).derivative(1)
        for t in (0.0, total):
            np.testing.assert_allclose(d.value(t).ravel(), 0.0, atol=BC_ATOL,
                                       err_msg=f"{name} at rest at t = {t:.3f} s")


def test_phases_join_continuously(thesis_plan, thesis_problem):
    ph1, ph2, ph3 = thesis_problem.motion(thesis_plan.decision_variables)
    for (a, b, where) in ((ph1, ph2, "T1"), (ph2, ph3, "T1 + T2")):
        for key in ("q_o", "q_o_dot", "q_f", "q_f_dot"):
            np.testing.assert_allclose(getattr(a, key)[-1], getattr(b, key)[0],
                                       atol=CONTINUITY_ATOL, err_msg=f"{key} at {where}")
    # The dense motion used for the plan agrees at the boundaries too (either side).
    t1, t12 = thesis_plan.sliding_interval
    eps = 1e-9
    dense = dense_motion(thesis_problem, thesis_plan.decision_variables,
                         np.array([t1 - eps, t1, t12, t12 + eps]))
    for key in ("q_o", "q_f"):
        np.testing.assert_allclose(dense[key][0], dense[key][1], atol=1e-8,
                                   err_msg=f"{key} continuous at T1 (velocity x 1 ns)")
        np.testing.assert_allclose(dense[key][2], dense[key][3], atol=1e-8,
                                   err_msg=f"{key} continuous at T1 + T2")


def test_sliding_hand_motion_satisfies_the_inverse_dynamics(thesis_plan):
    """Forward-simulating the planned hand motion reproduces the planned cubic r_f^B(t)."""
    plan = thesis_plan
    t1, t12 = plan.sliding_interval
    hand = HandMotion.from_trajectory(plan.q_hand, breaks=(t1, t12))
    sim = simulate_pinch(hand, plan.r_init, plan.params, settle_time=0.5)
    assert sim.success, sim.reason
    starts = [t for t, what in sim.events if what == "slip starts"]
    assert len(starts) == 1 and abs(starts[0] - t1) < 1e-6, sim.events
    delta = THESIS_GOAL - THESIS_INIT
    inside = np.nonzero((sim.t > t1) & (sim.t < t12))[0]
    for k in inside[np.linspace(0, inside.size - 1, 9).astype(int)]:
        tau = (sim.t[k] - t1) / (t12 - t1)
        cubic = THESIS_INIT + (3 * tau**2 - 2 * tau**3) * delta
        err = sim.r_f_B[k] - cubic
        err[2] = math.remainder(err[2], 2 * math.pi)
        np.testing.assert_allclose(err[:2], 0.0, atol=INVERSE_DYNAMICS_ATOL[0],
                                   err_msg=f"x, y at tau = {tau:.3f}")
        np.testing.assert_allclose(err[2], 0.0, atol=INVERSE_DYNAMICS_ATOL[1],
                                   err_msg=f"theta at tau = {tau:.3f}")


def _decision_points(plan):
    x = np.concatenate([plan.decision_variables, [plan.constraint_residuals["utilisation"]]])
    rng = np.random.default_rng(3)
    step = np.r_[[0.01] * 3, [0.002] * 12, [0.01]]
    return {"solution": x, "perturbed": x + step * rng.normal(size=16)}


@pytest.mark.parametrize("point", ["solution", "perturbed"])
@pytest.mark.parametrize("name", CONSTRAINT_NAMES)
def test_constraint_jacobians_match_finite_differences(thesis_plan, thesis_problem, name,
                                                       point):
    x = _decision_points(thesis_plan)[point]
    jac = thesis_problem.constraints(seed(x))[name].grad
    fd = np.zeros_like(jac)
    for i in range(x.size):
        h = FD_STEP * max(1.0, abs(x[i]))
        e = np.zeros_like(x)
        e[i] = h
        fd[:, i] = (thesis_problem.constraints(x + e)[name]
                    - thesis_problem.constraints(x - e)[name]) / (2 * h)
    scale = max(1.0, float(np.max(np.abs(jac))))
    np.testing.assert_allclose(jac, fd, atol=FD_RTOL * scale, rtol=0,
                               err_msg=f"d {name} / d [z, s] at the {point} point")


def test_residuals_report_every_named_constraint(thesis_plan, thesis_problem):
    res = residuals(thesis_problem, thesis_plan.decision_variables)
    assert set(CONSTRAINT_NAMES) <= set(res)
    assert "phase_time_bounds" in res
    assert max(res.values()) <= PlannerConfig().feasibility_tolerance


def test_impossible_limits_fail_with_named_constraints(impossible_plan):
    plan = impossible_plan
    assert not plan.success
    assert plan.q_object is None and plan.q_hand is None and plan.joint_q is None
    assert np.all(plan.phase_times == 0.0)
    res = plan.constraint_residuals
    violated = {k for k, v in res.items()
                if k != "utilisation" and v > PlannerConfig().feasibility_tolerance}
    assert violated & {"joint_velocity", "joint_acceleration"}, res
    for name in violated:
        assert name in plan.reason, (name, plan.reason)
    assert res["utilisation"] > PlannerConfig().limit_scale
    assert f"needs {res['utilisation']:.2f} x" in plan.reason
    with pytest.raises(ValueError, match="nothing to execute"):
        plan.save("never_written.npz")
    summary = plan_summary(plan, config=PlannerConfig(), wall_time=0.0)
    assert summary["success"] is False
    assert set(summary["failed_constraints"]) == violated
    assert summary["utilisation"] == pytest.approx(res["utilisation"])


@pytest.mark.parametrize(
    "r_init, r_goal, params, match",
    [
        pytest.param(THESIS_INIT, [0.035, 0.0, math.pi], None, "gamma_max",
                     id="goal-beyond-gamma-max"),
        # A 0.04 m wide plate: the 25.4 mm pad at r_init = 0 hangs 7 % off (allowed, at
        # most 10 %); the goal's centre is off the plate.
        pytest.param([0.0, 0.0, math.pi], [0.0, 0.025, math.pi],
                     PinchGraspParams(object_size=np.array([0.12, 0.04])), "outside",
                     id="goal-outside-the-object"),
        pytest.param(THESIS_INIT, [0.0, 0.03, math.pi], None, "pad off the",
                     id="goal-pad-off-the-plate"),
        pytest.param(THESIS_INIT, [math.nan, 0.0, math.pi], None, "finite", id="nan"),
        pytest.param(THESIS_GOAL, THESIS_GOAL, None, "already at the goal",
                     id="init-equals-goal"),
        pytest.param(THESIS_GOAL, THESIS_GOAL + [1e-5, 0.0, 2 * math.pi], None,
                     "already at the goal", id="init-equals-goal-up-to-a-turn"),
    ],
)
def test_bad_input_is_refused(r_init, r_goal, params, match):
    with pytest.raises(ValueError, match=match):
        plan_dynamic_regrasp(r_init, r_goal, params=params)


def test_unknown_solver_lists_the_valid_ones():
    with pytest.raises(ValueError, match=r"'fmincon' is not one of \['snopt', 'ipopt', 'slsqp'\]"):
        PlannerConfig(solver="fmincon")


def test_goal_inside_the_limits_of_the_grasp_model():
    """The bad-input goals above are beyond gamma_max (33.6 mm for Table 4.2)."""
    assert 0.03 < gamma_max(PinchGraspParams()) < 0.035


@pytest.mark.parametrize("theta_deg, warns", [(3.14, True), (-6.0, True), (164.0, False),
                                             (0.0, False), (180.0, False)])
def test_radian_looking_angles_warn(theta_deg, warns, recwarn):
    warn_if_radians("goal", theta_deg)
    messages = [str(w.message) for w in recwarn]
    assert any("looks like radians" in m for m in messages) == warns, messages


def test_slide_ending_at_a_break_sticks_instead_of_creeping():
    """Regression: a slide whose stop event lands a hair before T1 + T2 (reported as a
    reversal with the sliding-phase acceleration) must stick at the break. It used to
    creep below stop_speed with ~1e-9 s steps for the rest of the simulation (minutes)
    while validating this plan, seen in the iterative trials (trial 4, seed 0)."""
    r_init = np.array([-0.00871546, -0.02019224, 2.81607436])
    plan = plan_dynamic_regrasp(r_init, THESIS_GOAL, validate=False)
    assert plan.success, plan.reason
    t1, t12 = plan.sliding_interval
    hand = HandMotion.from_trajectory(plan.q_hand, breaks=(t1, t12))
    sim = simulate_pinch(hand, plan.r_init, plan.params, settle_time=0.5)
    sticks = [t for t, what in sim.events if what.startswith("stick")]
    assert sticks and abs(sticks[-1] - t12) < 1e-6, sim.events
    assert sim.success, sim.reason


def test_motion_leaving_the_reach_between_samples_is_a_failed_validation(thesis_plan,
                                                                         thesis_problem):
    """A decision vector whose dense motion leaves the arm's reach (the object parked
    5 m away at the end) is refused as a failed validation naming the reach, not a crash
    of the joint spline's inverse kinematics (it once was, with time_weight = 0)."""
    from planning.pinch.regrasp_program import _built

    z = np.array(thesis_plan.decision_variables, float)
    plan, failure = _built(thesis_problem, z, knot_dt=2e-3, **_plan_base(thesis_plan))
    assert plan is not None and failure is None
    z[12] += 5.0  # q_o(T_total) x
    plan, failure = _built(thesis_problem, z, knot_dt=2e-3, **_plan_base(thesis_plan))
    assert plan is None and not failure.valid
    assert "leaves the arm's reach" in failure.failures[0]
    assert "out of the arm's reach" in failure.failures[0]


def _plan_base(plan):
    return dict(r_init=plan.r_init, r_goal=plan.r_goal, params=plan.params, limits=plan.limits,
                solver=plan.solver, solver_status=plan.solver_status,
                solve_time=plan.solve_time, constraint_residuals=plan.constraint_residuals,
                decision_variables=plan.decision_variables, slide_bulge=plan.slide_bulge)


def test_validation_checks_the_executed_joint_trajectory_too(thesis_plan, thesis_problem):
    # plan.joint_q is what the executor runs: a cubic Hermite through the joint positions
    # and velocities on the 2 ms knots. Velocities off by +-0.01 rad/s at alternate knots
    # (what interpolants of a slide on too few nodes did, 25 Dec) leave the closed-form
    # motion within the limits but put a ripple of tens of rad/s^2 on joint_q's
    # acceleration: the plan must fail validation, as the executor would refuse it.
    import dataclasses

    from planning.pinch.plan import check_joint_limits, hermite
    from planning.pinch.regrasp_program import exact_joint_margins
    from planning.pinch.validation import validate_plan

    margins = exact_joint_margins(thesis_problem, thesis_plan.decision_variables)
    assert validate_plan(thesis_plan, joint_margins=margins).valid
    check_joint_limits(thesis_plan, thesis_plan.limits)  # the executor accepts it

    traj = thesis_plan.joint_q
    knots = np.asarray(traj.get_segment_times())
    q = traj.vector_values(knots).T
    qd = traj.derivative(1).vector_values(knots).T
    qd += 0.01 * np.where(np.arange(knots.size) % 2 == 0, 1.0, -1.0)[:, None]
    rippled = dataclasses.replace(thesis_plan, joint_q=hermite(knots, q, qd))
    with pytest.raises(ValueError, match="the executor refuses the plan"):
        check_joint_limits(rippled, rippled.limits)
    check = validate_plan(rippled, joint_margins=margins)
    assert not check.valid
    assert any("joint_acceleration" in f and "plan.joint_q (the executed trajectory)" in f
               for f in check.failures), check.failures
