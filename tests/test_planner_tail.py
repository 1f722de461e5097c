"""The planner's slow cases (issue 11's p95): the paths' last pass of starts, the rate
repair before refinement, the robust solve's kept iterate.

Problems are copied from the feasible-by-construction sets (planning.pinch.
feasible_problems, generator version 2): each was reached by a simulated arm motion
within 0.8 x Table 4.1, so a refusal is a planner failure.
"""

import math

import numpy as np
import pytest

from drake_slide.params import PinchGraspParams
from planning.pinch.arm3r import Arm3R
from planning.pinch.plan import joint_limit_margins
from planning.pinch.problems import THESIS_GOAL, THESIS_INIT
from planning.pinch.regrasp_program import (
    PlannerConfig,
    RegraspProblem,
    _Evaluator,
    _row_excess,
    dense_utilisation,
    plan_dynamic_regrasp,
)

# Problem 10 of the seed-4 set (as in test_detour): the straight path misses; along the
# [0, -8] mm detour the first start converges above 1.3 x and the second plans.
GIVE_UP_INIT = np.array([-0.0033159718762532375, 0.026368851407458718, 4.171308778046714])
GIVE_UP_GOAL = np.array([-0.0068898710834453605, 0.023474086584132664, 4.060250170752064])
# Problem 48: the robust plan holds joint 1's acceleration at the samples and breaks it
# between them (1.04 x the limit at t = 0.84 s).
RATE_INIT = np.array([-0.0002690963484695899, -0.011070340410016817, 3.2488810753982964])
RATE_GOAL = np.array([-0.007208791417357523, -0.0015532744179162696, 3.5725670203953355])
# Problem 16: the robust solve passes points within 1e-3 of every bound at m = 0.5 and
# ends at its iteration limit outside them.
KEEP_INIT = np.array([0.0027992217766489164, 0.01297364713808146, 4.289961159933109])
KEEP_GOAL = np.array([0.0006993541145679507, 0.011967067234263334, 4.098937811875239])


@pytest.mark.parametrize("config, match", [
    (dict(detour_starts=0), r"detour_starts = 0 breaks 'an integer >= 1'"),
    (dict(max_starts=0), r"max_starts = 0 breaks 'an integer >= 1'"),
    (dict(detour_starts=1.5), r"detour_starts = 1.5 breaks"),
    (dict(rate_repairs=-1), r"rate_repairs = -1 breaks 'an integer >= 0'"),
    (dict(robust_keep_best=-1e-3), r"robust_keep_best = -0.001 breaks"),
    (dict(robust_keep_best=math.nan), r"robust_keep_best = nan breaks"),
])
def test_bad_tail_settings_are_refused(config, match):
    with pytest.raises(ValueError, match=match):
        PlannerConfig(**config)


def test_a_path_missed_at_its_first_start_gets_its_other_starts_in_the_last_pass():
    """With one start per path in the first pass this problem misses along every path
    (measured: the [0, -8] mm detour's first start converges to 2.3 x the limits, every
    other path's starts to 1.03-2.7 x), and the [0, -8] mm detour's second start plans:
    only the last pass finds it."""
    plan = plan_dynamic_regrasp(GIVE_UP_INIT, GIVE_UP_GOAL, config=PlannerConfig(detour_starts=1))
    assert plan.success, plan.reason
    assert plan.validation.valid, plan.validation.failures
    assert "(start 2 or later)" in plan.solver_status
    # Every path of the first pass ran its first start only, the found one also its second.
    starts = [k for k in plan.stage_times
              if k.startswith(("detour", "warp")) and "solve_start" in k]
    assert any(k.endswith("solve_start2") for k in starts)
    assert sum(k.endswith("solve_start1") for k in starts) > sum(
        k.endswith("solve_start2") for k in starts)


def test_dense_utilisation_matches_the_built_joint_trajectory():
    """The closed-form dense check against the plan's joint spline (built separately, on
    its own knots): the largest rate / limit agrees to the spline's accuracy."""
    cfg = PlannerConfig()
    plan = plan_dynamic_regrasp(THESIS_INIT, THESIS_GOAL, config=cfg)
    assert plan.success, plan.reason
    problem = RegraspProblem(THESIS_INIT, THESIS_GOAL, params=PinchGraspParams(), arm=Arm3R(),
                             config=cfg)
    closed_form = dense_utilisation(problem, plan.decision_variables)
    limits = plan.limits
    t = np.arange(0.0, plan.total_time, 1e-3)
    raw = joint_limit_margins(plan.joint_q, limits, plan.joint_q.start_time() + t)
    # margins = value - low, high - value per joint: the worst rate / limit from them
    vel = raw["joint_velocity"]
    acc = raw["joint_acceleration"]
    qd = vel[:, :3] + np.asarray(limits.velocity_min)
    qdd = acc[:, :3] + np.asarray(limits.acceleration_min)
    spline = max(np.max(qd / limits.velocity_max), np.max(qd / limits.velocity_min),
                 np.max(qdd / limits.acceleration_max), np.max(qdd / limits.acceleration_min))
    assert closed_form == pytest.approx(spline, abs=0.02)
    # The robust solve spends the arm's budget: the samples sit at limit_scale.
    assert closed_form >= cfg.limit_scale - 0.02


def test_a_plan_breaking_a_rate_limit_between_samples_is_repaired_without_refinement():
    cfg = PlannerConfig()
    # The premise, checked first: without the repair (and the refinement) the plan fails
    # validation on rate limits only. Which plan SNOPT's path gives depends on round-off
    # (with another CPU's round-off simulated, OPENBLAS_CORETYPE=Sandybridge and
    # NPY_DISABLE_CPU_FEATURES=X86_V3, this problem's robust plan validates as it is).
    unrepaired = plan_dynamic_regrasp(RATE_INIT, RATE_GOAL, refine=False,
                                      config=PlannerConfig(rate_repairs=0))
    failures = [] if unrepaired.validation is None else unrepaired.validation.failures
    if unrepaired.success or not all(f.startswith(("joint_velocity", "joint_acceleration"))
                                     for f in failures):
        pytest.skip(f"this CPU's round-off gives a plan without the premise: {failures}")
    plan = plan_dynamic_regrasp(RATE_INIT, RATE_GOAL, config=cfg)
    assert plan.success, plan.reason
    assert plan.validation.valid, plan.validation.failures
    assert "rate repair 1: between the samples the plan needs" in plan.solver_status
    needed = float(plan.solver_status.split("the plan needs ")[1].split(" x")[0])
    assert needed > 1.0  # the robust plan did break the limit between its samples
    assert "refined" not in plan.solver_status
    assert not any(k.startswith("refine") for k in plan.stage_times)
    problem = RegraspProblem(RATE_INIT, RATE_GOAL, params=PinchGraspParams(), arm=Arm3R(),
                             config=cfg)
    # The repaired motion keeps its rates within limit_scale between the samples too.
    assert dense_utilisation(problem, plan.decision_variables) <= cfg.limit_scale + 0.02
    assert plan.constraint_residuals["slip_margin"] > cfg.slip_margin


def test_the_evaluator_keeps_the_largest_margin_point_within_tolerance():
    cfg = PlannerConfig()
    plan = plan_dynamic_regrasp(THESIS_INIT, THESIS_GOAL, config=cfg)
    problem = RegraspProblem(THESIS_INIT, THESIS_GOAL, params=PinchGraspParams(), arm=Arm3R(),
                             config=cfg)
    z = plan.decision_variables
    s = plan.constraint_residuals["utilisation"]
    m = plan.constraint_residuals["slip_margin"]
    evaluator = _Evaluator(problem)
    evaluator.keep_tolerance = 1e-3
    feasible = np.concatenate([z, [s, m]])
    assert max(0.0, *_row_excess(evaluator.values(feasible)).values()) <= 1e-3
    assert evaluator.best_point is not None and evaluator.best_point[16] == m
    # A larger margin that the grasp cannot give (rows far outside) is not kept ...
    evaluator.values(np.concatenate([z, [s, m + 1.0]]))
    assert evaluator.best_point[16] == m
    # ... nor a point over the allowed utilisation, nor a smaller margin.
    evaluator.values(np.concatenate([z, [cfg.limit_scale + 0.05, m + 1e-6]]))
    evaluator.values(np.concatenate([z, [s, m - 0.05]]))
    assert evaluator.best_point[16] == m


def test_a_robust_solve_ending_outside_the_rows_restores_its_best_iterate():
    # Problem 16: its robust solve ends at the iteration limit outside the rows after
    # passing points within 1e-3 of them, with this CPU's round-off and with the
    # simulated Sandybridge one (its later stages differ: refined or not).
    plan = plan_dynamic_regrasp(KEEP_INIT, KEEP_GOAL)
    assert plan.success, plan.reason
    assert plan.validation.valid, plan.validation.failures
    if "kept its iterate" not in plan.solver_status:
        pytest.skip("this CPU's round-off gives a robust solve that converges")
    assert "feasibility restored from there: kSolutionFound" in plan.solver_status
    assert plan.constraint_residuals["slip_margin"] > PlannerConfig().slip_margin


def test_the_robust_solve_can_stop_once_its_margin_is_at_the_bound():
    cfg = PlannerConfig(robust_stop_at_max=True)
    plan = plan_dynamic_regrasp(THESIS_INIT, THESIS_GOAL, config=cfg)
    assert plan.success, plan.reason
    assert plan.validation.valid, plan.validation.failures
    assert f"robust solve: kEarlyStop (m = {cfg.max_slip_margin:.3f} at its bound" in (
        plan.solver_status)
    # restored to the rows' tolerance without giving up the margin
    assert plan.constraint_residuals["slip_margin"] == pytest.approx(cfg.max_slip_margin, abs=0.01)
    default = plan_dynamic_regrasp(THESIS_INIT, THESIS_GOAL)
    assert not PlannerConfig().robust_stop_at_max
    assert "robust solve: kEarlyStop" not in default.solver_status
    assert default.constraint_residuals["slip_margin"] == pytest.approx(cfg.max_slip_margin,
                                                                        abs=0.01)


def test_the_refinement_stops_after_a_level_with_no_feasible_plan():
    # The thesis plan (mu = 0.16) handed to the refinement of the same regrasp at mu =
    # 0.3, where the slide needs far more than the arm's rates: no plan is feasible at 2x
    # the samples, so the 4x level (started from the same coarse plan) is skipped and
    # the failure says why; with refine_stop_unfeasible off the ladder goes on to 4x.
    from planning.pinch.regrasp_program import _refined

    plan = plan_dynamic_regrasp(THESIS_INIT, THESIS_GOAL)
    assert plan.success
    z = plan.decision_variables
    params = PinchGraspParams(mu=0.3)
    problem = RegraspProblem(THESIS_INIT, THESIS_GOAL, params=params, arm=Arm3R(),
                             config=PlannerConfig())
    base = dict(r_init=problem.r_init, r_goal=problem.r_goal, params=params,
                limits=problem.arm.limits, solver="snopt", solver_status="coarse",
                solve_time=0.0, constraint_residuals={}, decision_variables=z,
                slide_bulge=np.zeros(2), slide_warp=0.0)
    stats = {"stage_times": {}, "evaluations": 0}
    out = _refined(problem, z, 0.0, 2e-3, base, plan.validation, stats)
    assert not out.success
    assert "refinement stopped at 2x the samples: no plan feasible there" in out.reason
    assert "2x the samples" in out.solver_status and "4x" not in out.solver_status
    assert not any(k.startswith("refine2_") for k in stats["stage_times"])
