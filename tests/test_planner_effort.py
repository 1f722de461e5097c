"""Issue 11: the planner's batched gauge, compact program rows, effort record, give-up
rule and pre-solve reach check, and the feasible-by-construction problem generator."""

import numpy as np
import pytest

from drake_slide.dual import seed
from drake_slide.params import ArmLimits, PinchGraspParams
from drake_slide.pinch import PinchGrasp
from planning.pinch.arm3r import Arm3R
from planning.pinch.feasible_problems import (
    FeasibleProblemConfig,
    _profile,
    arm_motion,
    draw_initial_grasp,
    grasp_allowed,
)
from planning.pinch.gauge_batch import GaugeRows
from planning.pinch.problems import THESIS_GOAL, THESIS_INIT
from planning.pinch.regrasp_program import (
    CONSTRAINT_NAMES,
    PlannerConfig,
    RegraspProblem,
    plan_dynamic_regrasp,
)

# Newton to 1e-12 relative decrement on both sides: equal to rounding.
GAUGE_ATOL = 1e-12


@pytest.fixture(scope="module")
def thesis_problem():
    return RegraspProblem(THESIS_INIT, THESIS_GOAL, params=PinchGraspParams(), arm=Arm3R(),
                          config=PlannerConfig())


@pytest.fixture(scope="module")
def thesis_plan():
    return plan_dynamic_regrasp(THESIS_INIT, THESIS_GOAL)


def test_batched_gauge_equals_one_surface_at_a_time():
    rng = np.random.default_rng(3)
    pinch = PinchGrasp(PinchGraspParams())
    surfaces = [pinch.grasp_limit_surface(rng.uniform(-0.02, 0.02, 2)) for _ in range(5)]
    index = rng.integers(0, 5, 40)
    f = rng.normal(0.0, 1.0, (40, 3)) * [0.5, 0.5, 0.01]
    f[7] = 0.0  # a zero wrench has gauge 0
    gauge, normal = GaugeRows(surfaces, index).solve(f)
    for k, i in enumerate(index):
        ref = surfaces[i].solve_gauge(f[k:k + 1])
        np.testing.assert_allclose(gauge[k], ref.gauge[0], atol=GAUGE_ATOL, rtol=0,
                                   err_msg=f"gauge of row {k} (surface {i})")
        np.testing.assert_allclose(normal[k], ref.normal[0], atol=1e-9, rtol=1e-9,
                                   err_msg=f"normal of row {k} (surface {i})")


def _row_violation(value, lower, upper) -> float:
    v = value.val
    return float(max(np.max(lower - v, initial=-np.inf), np.max(v - upper, initial=-np.inf)))


@pytest.mark.parametrize("shift", [0.0, 0.3, -0.3, 1.0])
def test_program_rows_describe_the_same_sets_as_the_constraints(thesis_plan, thesis_problem,
                                                                shift):
    rng = np.random.default_rng(int(10 * shift) + 5)
    z = np.asarray(thesis_plan.decision_variables, float).copy()
    z[3:] += shift * rng.normal(0.0, 0.05, 12)
    x = np.concatenate([z, [0.9]])
    rows = thesis_problem.program_rows(seed(x))
    margins = thesis_problem.constraints(x)
    for name in CONSTRAINT_NAMES:
        inside_rows = _row_violation(*rows[name]) <= 0.0
        inside_margins = float(np.min(margins[name])) >= 0.0
        assert inside_rows == inside_margins, (name, shift)


def test_program_row_jacobians_match_finite_differences(thesis_plan, thesis_problem):
    x = np.concatenate([thesis_plan.decision_variables, [0.8]])
    rows = thesis_problem.program_rows(seed(x))
    for name in ("workspace", "joint_position", "joint_velocity"):
        fd = np.zeros_like(rows[name][0].grad)
        for i in range(x.size):
            h = 1e-6 * max(1.0, abs(x[i]))
            e = np.zeros_like(x)
            e[i] = h
            fd[:, i] = (thesis_problem.program_rows(seed(x + e))[name][0].val
                        - thesis_problem.program_rows(seed(x - e))[name][0].val) / (2 * h)
        scale = max(1.0, float(np.max(np.abs(fd))))
        np.testing.assert_allclose(rows[name][0].grad, fd, atol=1e-5 * scale, rtol=0,
                                   err_msg=f"d {name} rows / d [z, s]")


def test_plan_records_its_effort(thesis_plan):
    plan = thesis_plan
    assert plan.success, plan.reason
    assert plan.evaluations > 0 and plan.starts_tried >= 1
    assert {"guess_scoring", "solve_start1", "robust_solve", "validation"} <= set(
        plan.stage_times), plan.stage_times
    solve_stages = sum(v for k, v in plan.stage_times.items() if k != "validation")
    assert solve_stages <= plan.solve_time * 1.05 + 0.05, (plan.stage_times, plan.solve_time)
    assert f"({plan.evaluations} evaluations)" in plan.reason


def test_hopeless_problem_gives_up_after_one_start_with_binding_constraints():
    plan = plan_dynamic_regrasp(THESIS_INIT, THESIS_GOAL,
                                arm=Arm3R(limits=ArmLimits().scaled(0.05)),
                                config=PlannerConfig(give_up_utilisation=1.3))
    assert not plan.success
    assert plan.starts_tried == 1, plan.reason
    assert "gave up after start 1" in plan.reason
    assert "binding there:" in plan.reason
    assert plan.evaluations > 0 and "solve_start1" in plan.stage_times


def test_rotation_beyond_the_hands_rate_is_refused_before_any_solve():
    slow = ArmLimits(velocity_min=np.array([-0.1, -0.2, -1.0]),
                     velocity_max=np.array([0.1, 0.2, 1.0]))
    with pytest.raises(ValueError, match="joint_velocity limit of the hand's rotation"):
        RegraspProblem(THESIS_INIT, THESIS_GOAL, params=PinchGraspParams(),
                       arm=Arm3R(limits=slow), config=PlannerConfig())


def test_generator_motion_is_rest_to_rest_and_smooth():
    rng = np.random.default_rng(0)
    dq, coeffs = rng.normal(0, 1, 3), rng.normal(0, 0.3, (2, 3))
    tau = np.linspace(0.0, 1.0, 2001)
    q, qd, qdd = _profile(tau, dq, coeffs, warp=0.7)
    np.testing.assert_allclose(q[[0, -1]], [np.zeros(3), dq], atol=1e-12,
                               err_msg="ends at 0 and dq")
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-12, err_msg="rest at both ends")
    np.testing.assert_allclose(qdd[[0, -1]], 0.0, atol=1e-12, err_msg="no jerk-step at ends")
    h = tau[1] - tau[0]
    np.testing.assert_allclose(np.gradient(q, h, axis=0)[1:-1], qd[1:-1], atol=1e-4,
                               err_msg="d q / d tau")
    np.testing.assert_allclose(np.gradient(qd, h, axis=0)[1:-1], qdd[1:-1], atol=1e-3,
                               err_msg="d qd / d tau")


def test_generator_hand_motion_maps_back_to_its_joint_trajectory():
    arm = Arm3R()
    q0, dq = np.array([0.3, 1.5, 0.2]), np.array([0.4, -0.5, 0.8])
    coeffs = np.array([[0.05, -0.1, 0.2]])
    duration = 0.9
    t = np.linspace(0.0, duration, 101)
    pose, pose_d, pose_dd = arm_motion(arm, duration, q0, dq, coeffs, 0.4).evaluate_inside(t)
    joints = arm.joint_motion(pose, pose_d, pose_dd)
    q, qd, qdd = _profile(t / duration, dq, coeffs, 0.4)
    np.testing.assert_allclose(joints.q, q0 + q, atol=1e-9, err_msg="IK of the hand pose")
    np.testing.assert_allclose(joints.qd, qd / duration, atol=1e-8, err_msg="joint rates")
    np.testing.assert_allclose(joints.qdd, qdd / duration**2, atol=1e-6,
                               err_msg="joint accelerations")


def test_generator_draws_only_grasps_the_planner_accepts(thesis_problem):
    """The generator's initial grasps (and kept goals, same rule) pass RegraspProblem's own
    grasp checks; a grasp with 10 % of the pad off the plate (one the first 50-problem set
    on a new machine drew, and the benchmark then refused) is not allowed."""
    params, cfg = PinchGraspParams(), FeasibleProblemConfig()
    rng = np.random.default_rng(5)
    edge = 0
    for _ in range(3000):
        r = draw_initial_grasp(rng, params, cfg)
        assert r is not None
        thesis_problem._check_grasp("r_init", r)  # raises if refused
        edge += abs(r[1]) > 0.025
    assert edge > 50, "the draws do not reach the plate's edge region"
    assert not grasp_allowed(np.array([0.0037, 0.0278]), params, 1.0)
    with pytest.raises(ValueError, match="pad off the"):
        thesis_problem._check_grasp("r_init", np.array([0.0037, 0.0278, 3.0]))


# Feasible-by-construction problem 9 of the seed-0 set (planning.pinch.feasible_problems):
# its first solve from the best heuristic guess stalls for ~700 evaluations at a
# utilisation of ~680 x the rate limits with SNOPT's default elastic weight.
STALLING_INIT = [-0.000912491954637551, -0.004812298057962648, 4.648360897670906]
STALLING_GOAL = [-0.0011372654845819541, -0.006685682647111731, 4.5520782194549705]


def test_elastic_weight_reaches_snopt_and_ends_the_stall_sooner():
    """After 15 major iterations the default weight is still at ~682 x the limits (s), the
    weight of 100 lower (measured ~197 x with the packages of 22 Dec, 466 x with numpy
    2.4.6 / scipy 1.17.1 on 24 Dec: SNOPT's path here is that sensitive to round-off, so
    only the direction is asserted): the option is passed, and it is why it is set. The
    stall is from the spin guess that the size rule starts with (push_first_score_ratio 0;
    the default's push guess does not stall: the next test)."""
    from planning.pinch.regrasp_program import _solve_once

    utilisation = {}
    for weight in (0.0, 100.0):
        problem = RegraspProblem(STALLING_INIT, STALLING_GOAL, params=PinchGraspParams(),
                                 arm=Arm3R(), config=PlannerConfig(
                                     snopt_elastic_weight=weight, push_first_score_ratio=0.0))
        x, _, _, _ = _solve_once(problem, problem.initial_guess(), iterations=15)
        utilisation[weight] = float(x[15])
    assert utilisation[0.0] > 100.0
    assert utilisation[100.0] < 0.9 * utilisation[0.0]


def test_guess_order_by_score_avoids_the_stall():
    """The same 15 major iterations from the default's first guess (the push family,
    which scores far lower here) end near the limits instead of hundreds of times over."""
    from planning.pinch.regrasp_program import _solve_once

    problem = RegraspProblem(STALLING_INIT, STALLING_GOAL, params=PinchGraspParams(),
                             arm=Arm3R(), config=PlannerConfig())
    x, _, _, _ = _solve_once(problem, problem.initial_guess(), iterations=15)
    assert float(x[15]) < 10.0


@pytest.mark.parametrize("weight", [-1.0, float("nan"), float("inf")])
def test_bad_elastic_weight_is_refused(weight):
    with pytest.raises(ValueError, match="snopt_elastic_weight"):
        PlannerConfig(snopt_elastic_weight=weight)


def test_hessian_frequency_reaches_snopt():
    """SNOPT's Hessian reset changes the iterates once it fires (after that many BFGS
    updates; before, they are the same): the option is passed."""
    from planning.pinch.regrasp_program import _solve_once

    def first_solve(frequency, iterations):
        problem = RegraspProblem(STALLING_INIT, STALLING_GOAL, params=PinchGraspParams(),
                                 arm=Arm3R(),
                                 config=PlannerConfig(snopt_hessian_frequency=frequency))
        return _solve_once(problem, problem.initial_guess(), iterations=iterations)[0]

    np.testing.assert_array_equal(first_solve(0, 4), first_solve(10, 4))
    assert not np.array_equal(first_solve(0, 30), first_solve(10, 30))


@pytest.mark.parametrize("frequency", [-1, 2.5])
def test_bad_hessian_frequency_is_refused(frequency):
    with pytest.raises(ValueError, match="snopt_hessian_frequency"):
        PlannerConfig(snopt_hessian_frequency=frequency)


def _worst_row_violation(problem, x):
    rows = problem.program_rows(np.asarray(x, float))
    worst = 0.0
    for name in CONSTRAINT_NAMES:
        value, lower, upper = rows[name]
        value = value.val if hasattr(value, "val") else np.asarray(value)
        worst = max(worst, float(np.max(lower - value)), float(np.max(value - upper)))
    return worst


def test_early_stop_ends_the_first_solve_at_a_point_within_its_tolerance(thesis_problem):
    """The stopped solve is the full one cut short (the same callbacks up to the stop):
    never more evaluations, and its point is within the tolerance and the limits, which
    the full solve's tighter point (1e-6) is too."""
    from planning.pinch.regrasp_program import _solve_once

    guess = thesis_problem.initial_guess()
    x_full, ok_full, status_full, n_full = _solve_once(thesis_problem, guess)
    x_early, ok, status, n_early = _solve_once(thesis_problem, guess, early_stop=True)
    assert ok_full and status_full.startswith("kSolutionFound")
    assert ok and status.startswith("kEarlyStop")
    assert n_early <= n_full
    tol = thesis_problem.config.early_stop_tolerance
    assert _worst_row_violation(thesis_problem, x_early) <= tol
    assert x_early[15] <= thesis_problem.config.limit_scale
    # Without early_stop (the robust solve, the refine's resumes) nothing changes.
    x_again, _, status_again, n_again = _solve_once(thesis_problem, guess)
    assert status_again == status_full and n_again == n_full
    np.testing.assert_array_equal(x_again, x_full)


def test_early_stopped_plan_is_robust_solved_once_and_valid(thesis_plan):
    assert thesis_plan.success and thesis_plan.validation.valid
    assert thesis_plan.solver_status.startswith("kEarlyStop")
    assert "then the robust solve from there" in thesis_plan.solver_status
    res = thesis_plan.constraint_residuals
    tol = PlannerConfig().feasibility_tolerance
    assert all(v <= tol for k, v in res.items() if k not in ("utilisation", "slip_margin"))
    assert res["slip_margin"] > PlannerConfig().slip_margin


def test_early_stop_without_a_robust_plan_resumes_the_first_solve():
    """With the robust solve disabled (max_slip_margin = slip_margin) the early point alone
    is not a plan: the first solve resumes from it and ends within 1e-6."""
    config = PlannerConfig(max_slip_margin=PlannerConfig().slip_margin)
    plan = plan_dynamic_regrasp(THESIS_INIT, THESIS_GOAL, config=config, validate=False)
    assert plan.success, plan.reason
    assert "resumed: kSolutionFound" in plan.solver_status
    res = plan.constraint_residuals
    assert all(v <= config.feasibility_tolerance for k, v in res.items()
               if k not in ("utilisation", "slip_margin"))
    assert "resumed_solve" in plan.stage_times


@pytest.mark.parametrize("tolerance", [-1e-3, float("nan"), 0.5])
def test_bad_early_stop_tolerance_is_refused(tolerance):
    with pytest.raises(ValueError, match="early_stop_tolerance"):
        PlannerConfig(early_stop_tolerance=tolerance)


@pytest.mark.parametrize("levels", [-1, 1.5, "2"])
def test_bad_refine_levels_are_refused(levels):
    with pytest.raises(ValueError, match=r"refine_levels = .* breaks 'an integer >= 0'"):
        PlannerConfig(refine_levels=levels)


def test_robust_step_limit_reaches_snopt(thesis_plan, thesis_problem):
    """The robust solve's first QP step jumps the slip margin from its floor toward the
    cap; SNOPT's "Major step limit" shortens it: with a tiny limit three iterations move
    m by almost nothing, without a limit they move it far."""
    from dataclasses import replace

    from planning.pinch.regrasp_program import _solve_once

    cfg = thesis_problem.config
    x0 = np.concatenate([thesis_plan.decision_variables,
                         [thesis_plan.constraint_residuals["utilisation"], cfg.slip_margin]])

    def margin_after(limit):
        problem = RegraspProblem(THESIS_INIT, THESIS_GOAL, params=PinchGraspParams(),
                                 arm=Arm3R(), config=replace(cfg, robust_step_limit=limit))
        x = _solve_once(problem, x0=x0, robust=True, iterations=3)[0]
        return float(x[16])

    assert margin_after(1e-6) - cfg.slip_margin < 0.01
    assert margin_after(0.0) - cfg.slip_margin > 0.1


@pytest.mark.parametrize("limit", [-0.1, float("nan"), 20.0])
def test_bad_robust_step_limit_is_refused(limit):
    with pytest.raises(ValueError, match="robust_step_limit"):
        PlannerConfig(robust_step_limit=limit)


def test_push_first_score_ratio_orders_the_starts_by_the_guess_scores():
    """A 5.5 deg, 1.9 mm regrasp (feasible-by-construction problem 9, rounded) is above
    push_first_below, so by size the spin family starts; its best push guess scores
    hundreds of times lower, so with the score ratio the push family starts. Checked
    against the scores of all candidates computed here."""
    from dataclasses import replace

    r_init, r_goal = [-0.000912, -0.004812, 4.648361], [-0.001137, -0.006686, 4.552078]
    by_size = RegraspProblem(r_init, r_goal, params=PinchGraspParams(), arm=Arm3R(),
                             config=PlannerConfig(push_first_score_ratio=0.0))
    candidates = by_size.candidate_guesses()
    scores = np.array([by_size.violation(z) for z in candidates])
    n_push = 4 * len(by_size.config.guess_push_slide_times)
    best_push, best_spin = np.argmin(scores[:n_push]), n_push + np.argmin(scores[n_push:])
    assert scores[best_push] * 100 < scores[best_spin]
    np.testing.assert_array_equal(by_size.initial_guess(), candidates[best_spin])
    by_score = RegraspProblem(r_init, r_goal, params=PinchGraspParams(), arm=Arm3R(),
                              config=replace(by_size.config, push_first_score_ratio=4.0))
    first, second = by_score.initial_guess(count=2)
    np.testing.assert_array_equal(first, candidates[best_push])
    np.testing.assert_array_equal(second, candidates[best_spin])


@pytest.mark.parametrize("ratio", [-1.0, float("nan"), float("inf")])
def test_bad_push_first_score_ratio_is_refused(ratio):
    with pytest.raises(ValueError, match="push_first_score_ratio"):
        PlannerConfig(push_first_score_ratio=ratio)
