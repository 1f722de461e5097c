"""Iterative planning and execution on the analytic executor (Secs. 4.7.2-4.7.3)."""

import math
from itertools import pairwise

import numpy as np
import pytest

from drake_slide.params import ArmLimits, PinchGraspParams
from drake_slide.pinch_sim import HandMotion, simulate_pinch
from planning.pinch.arm3r import Arm3R
from planning.pinch.iterate import (
    AnalyticExecutor,
    AnalyticExecutorConfig,
    iterate_regrasp,
    pose_error,
)
from planning.pinch.problems import THESIS_GOAL, THESIS_INIT, trial_initial_grasps
from planning.pinch.regrasp_program import PlannerConfig, plan_dynamic_regrasp

ITERATIONS = 3
# Executor seed of the convergence run. Measured with it (24 Dec, with the first solve's
# early stop), true errors to the goal (position norm, |theta|): 24.6 -> 10.07 -> 4.64 ->
# 0.74 mm and 16.0 -> 3.61 -> 0.48 -> 0.63 deg: the angle's third iteration is at the
# executor's noise floor (measurement 0.5 mm / 0.2 deg std per axis, tracking 0.5 mm /
# 0.15 deg: 3 sigma combined 3.0 mm / 0.75 deg), where the thesis too sees no further
# improvement (Sec. 4.7.3), so the errors must fall only while they are above
# NOISE_FLOOR and stay below it after. (Earlier plans gave 24.6 -> 22.75 -> 19.99 ->
# 19.03 mm and 16.0 -> 14.3 -> 11.5 -> 10.8 deg.)
CONVERGENCE_SEED = 1
POSITION_RATIO_MAX = 0.85
ANGLE_RATIO_MAX = 0.8
# (position norm mm, |theta| deg): 3 sigma of what a replan cannot see or undo, the start's
# measurement noise and the execution's tracking error (per axis, combined).
_STD = np.hypot(AnalyticExecutorConfig().measurement_noise_std,
                AnalyticExecutorConfig().tracking_error_std)
NOISE_FLOOR = (3e3 * math.hypot(_STD[0], _STD[1]), 3 * math.degrees(_STD[2]))
# Onset hold at 1e-4 m/s vs the exact model in a fast case (sharp slip onset at T1,
# mu 0.17): measured 4.0e-6 m and 8.1e-5 rad (0.005 deg) in the final pose, linear in
# the hold speed (1e-5 m/s: 4e-7 m); small beside the executor's 0.5 mm noise.
HOLD_ATOL = (1e-5, 2e-4)


@pytest.fixture(scope="module")
def report():
    executor = AnalyticExecutor(THESIS_INIT,
                                config=AnalyticExecutorConfig(seed=CONVERGENCE_SEED))
    return iterate_regrasp(executor, THESIS_GOAL, iterations=ITERATIONS)


def _norms(err):
    return 1e3 * math.hypot(err[0], err[1]), abs(math.degrees(err[2]))


def test_every_iteration_plans_and_executes(report):
    assert report.stopped_because == f"completed {ITERATIONS} iterations"
    assert [r.index for r in report.records] == list(range(ITERATIONS))
    for rec in report.records:
        assert rec.plan_success, rec.plan_reason
        assert rec.execution is not None and rec.execution.success, rec.execution.reason
        assert rec.planning_time > 0
        assert np.all(rec.phase_times > 0)
    # Each iteration starts where the previous one ended.
    for prev, nxt in pairwise(report.records):
        np.testing.assert_array_equal(nxt.r_start_true, prev.r_end_true,
                                      err_msg=f"iteration {nxt.index} start")


def test_error_to_the_goal_falls_over_the_iterations(report):
    errors = [_norms(report.records[0].error_before(THESIS_GOAL))]
    errors += [_norms(rec.error_after(THESIS_GOAL)) for rec in report.records]
    positions, angles = zip(*errors, strict=True)
    for values, floor in ((positions, NOISE_FLOOR[0]), (angles, NOISE_FLOOR[1])):
        assert all(b < a or (a <= floor and b <= floor)
                   for a, b in pairwise(values)), (values, floor)
    assert positions[-1] < POSITION_RATIO_MAX * positions[0], positions
    assert angles[-1] < ANGLE_RATIO_MAX * angles[0], angles
    final = _norms(report.final_error)
    assert final == pytest.approx((positions[-1], angles[-1]))


def test_summary_is_json_ready_and_in_labelled_units(report):
    import json

    summary = report.summary()
    text = json.dumps(summary)
    assert "error_after_mm_mm_deg" in text and "planning_time_s" in text
    first = summary["iterations"][0]["error_before_mm_mm_deg"]
    np.testing.assert_allclose(first[2], math.degrees(
        report.records[0].error_before(THESIS_GOAL)[2]), err_msg="degrees in the summary")


@pytest.mark.parametrize(
    "planner_kwargs, goal, reason",
    [
        pytest.param({"arm": Arm3R(limits=ArmLimits().scaled(0.05)),
                      "config": PlannerConfig(max_starts=1)}, THESIS_GOAL,
                     "needs", id="infeasible-limits"),
        pytest.param({}, [0.035, 0.0, math.pi], "gamma_max", id="goal-refused"),
    ],
)
def test_loop_stops_with_the_reason_when_planning_fails(planner_kwargs, goal, reason):
    executor = AnalyticExecutor(THESIS_INIT, config=AnalyticExecutorConfig(seed=0))
    before = executor.true_relative_pose()
    result = iterate_regrasp(executor, goal, iterations=3, planner_kwargs=planner_kwargs)
    assert result.stopped_because == "planning failed at iteration 0"
    assert len(result.records) == 1
    rec = result.records[0]
    assert not rec.plan_success and rec.execution is None and rec.plan is None
    assert reason in rec.plan_reason, rec.plan_reason
    np.testing.assert_array_equal(executor.true_relative_pose(), before,
                                  err_msg="nothing was executed")
    assert result.summary()["iterations"][0]["plan_reason"] == rec.plan_reason


def test_loop_stops_early_at_the_goal():
    config = AnalyticExecutorConfig(measurement_noise_std=(0.0, 0.0, 0.0))
    executor = AnalyticExecutor(THESIS_GOAL, config=config)
    result = iterate_regrasp(executor, THESIS_GOAL, iterations=3)
    assert result.records == []
    assert "within tolerance" in result.stopped_because


@pytest.mark.parametrize("bad, match", [
    ({"iterations": 0}, "iterations >= 1"),
    ({"executor": object()}, "RegraspExecutor"),
])
def test_loop_rejects_bad_arguments(bad, match):
    kwargs = {"executor": AnalyticExecutor(THESIS_INIT), "iterations": 2, **bad}
    with pytest.raises(ValueError, match=match):
        iterate_regrasp(kwargs.pop("executor"), THESIS_GOAL, **kwargs)


def test_executor_is_seeded():
    a = AnalyticExecutor(THESIS_INIT, config=AnalyticExecutorConfig(seed=7))
    b = AnalyticExecutor(THESIS_INIT, config=AnalyticExecutorConfig(seed=7))
    c = AnalyticExecutor(THESIS_INIT, config=AnalyticExecutorConfig(seed=8))
    ma, mb, mc = (e.measure_relative_pose() for e in (a, b, c))
    np.testing.assert_array_equal(ma, mb, err_msg="same seed, same measurement")
    assert not np.array_equal(ma, mc)
    np.testing.assert_array_equal(pose_error(ma, ma), 0.0)


def test_trial_initial_grasps_are_seeded_and_near_the_thesis_start():
    first = trial_initial_grasps(5, seed=3)
    again = trial_initial_grasps(5, seed=3)
    for r, s in zip(first, again, strict=True):
        np.testing.assert_array_equal(r, s)
        err = pose_error(r, THESIS_INIT)
        assert np.all(np.abs(err[:2]) <= 0.003) and abs(math.degrees(err[2])) <= 3.0


def test_onset_hold_changes_a_sharp_onset_negligibly():
    """The executor's onset hold (1e-4 m/s) against the exact model at mu = 0.17."""
    plan = plan_dynamic_regrasp(THESIS_INIT, THESIS_GOAL, validate=False)
    t1, t12 = plan.sliding_interval
    hand = HandMotion.from_trajectory(plan.q_hand, breaks=(t1, t12))
    params = PinchGraspParams()
    exact = simulate_pinch(hand, THESIS_INIT, params, mu=0.17, settle_time=0.5)
    held = simulate_pinch(hand, THESIS_INIT, params, mu=0.17, settle_time=0.5,
                          onset_hold_speed=AnalyticExecutorConfig().onset_hold_speed)
    # The exact model resolves a stop that restarts at once (a "reversal" repeated at the
    # same instant) instead of repeating it to the end of the run; on an AVX-512 machine
    # this plan did that ~thousands of times and never re-stuck (20 Dec 2026).
    assert len(exact.events) < 50, exact.events[:5]
    err = pose_error(held.final_r_f_B, exact.final_r_f_B)
    np.testing.assert_allclose(err[:2], 0.0, atol=HOLD_ATOL[0], err_msg="x, y [m]")
    np.testing.assert_allclose(err[2], 0.0, atol=HOLD_ATOL[1], err_msg="theta [rad]")
    with pytest.raises(ValueError, match="onset_hold_speed"):
        simulate_pinch(hand, THESIS_INIT, params, onset_hold_speed=-1.0)


class _TighterLimitsExecutor(AnalyticExecutor):
    """The analytic executor with the station executor's joint-limit check of the plan
    (plan.check_joint_limits), against limits far tighter than the planner's from the
    second plan on: that plan is refused before anything runs."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.calls = 0

    def execute(self, plan):
        from planning.pinch.plan import check_joint_limits

        self.calls += 1
        if self.calls >= 2:
            check_joint_limits(plan, ArmLimits().scaled(0.05))
        return super().execute(plan)


def test_a_plan_the_executor_refuses_ends_the_loop_and_keeps_what_ran():
    executor = _TighterLimitsExecutor(THESIS_INIT, config=AnalyticExecutorConfig(seed=0))
    result = iterate_regrasp(executor, THESIS_GOAL, iterations=3)
    assert result.stopped_because == "the executor refused the plan at iteration 1"
    first, refused = result.records
    assert first.plan_success and first.execution is not None and first.execution.success
    assert not refused.plan_success and refused.execution is None
    assert refused.plan is not None
    assert refused.plan_reason.startswith("the executor refused the plan: plan.joint_q: WAM joint")
    assert result.summary()["iterations"][1]["plan_reason"] == refused.plan_reason


def _fixed_estimate(mu):
    """An estimator callable returning one identifiable estimate of ``mu`` (the loop's
    fallback is under test here, not the estimator: tests/test_friction_estimate.py)."""
    from planning.pinch.friction_estimate import FrictionEstimate

    def estimator(result, plan, params):
        z = np.zeros(3)
        return FrictionEstimate(True, "fixed for the test", float(params.mu), mu, 0.005,
                                z, z, z, None, None, [], 0.0)

    return estimator


def test_the_loop_records_the_estimate_it_found_no_plan_for_and_plans_with_the_prior():
    # The planner refuses every plan at the estimate 0.17 (a tenth of the rate limits,
    # straight path only: no plan, decided at once) and plans normally at the prior 0.16.
    calls = []

    def planner(r_init, r_goal, params):
        calls.append(params.mu)
        config = (PlannerConfig(limit_scale=0.1, max_detours=0, slide_warps=(), slide_leads=())
                  if params.mu != 0.16 else PlannerConfig())
        return plan_dynamic_regrasp(r_init, r_goal, params=params, config=config)

    executor = AnalyticExecutor(THESIS_INIT, config=AnalyticExecutorConfig(seed=0))
    report = iterate_regrasp(executor, THESIS_GOAL, iterations=2, planner=planner,
                             planner_kwargs={"params": PinchGraspParams(mu=0.16)},
                             estimator=_fixed_estimate(0.17))
    first, second = report.records
    assert calls == [0.16, 0.17, 0.16]
    assert first.no_plan_at_mu is None and first.planned_mu == 0.16
    assert second.plan_success and second.no_plan_at_mu == 0.17 and second.planned_mu == 0.16
    assert "planned with the prior friction (none with the estimate)" in second.plan_reason
    rows = report.summary()["iterations"]
    assert "no_plan_at_mu" not in rows[0] and rows[1]["no_plan_at_mu"] == 0.17
    # The planner's input (the measured pose) is reported beside the true pose's error.
    measured = np.array(rows[1]["measured_error_before_mm_mm_deg"])
    true = np.array(rows[1]["error_before_mm_mm_deg"])
    assert 0 < np.abs(measured - true).max() < 3.0  # the executor's 0.5 mm / 0.2 deg noise


def test_the_loop_does_not_plan_twice_when_no_estimate_is_usable():
    calls = []

    def planner(r_init, r_goal, params):
        calls.append(params.mu)
        config = (PlannerConfig(limit_scale=0.1, max_detours=0, slide_warps=(), slide_leads=())
                  if len(calls) > 1 else PlannerConfig())
        return plan_dynamic_regrasp(r_init, r_goal, params=params, config=config)

    def unidentifiable(result, plan, params):
        estimate = _fixed_estimate(0.17)(result, plan, params)
        estimate.identifiable = False
        return estimate

    executor = AnalyticExecutor(THESIS_INIT, config=AnalyticExecutorConfig(seed=0))
    report = iterate_regrasp(executor, THESIS_GOAL, iterations=2, planner=planner,
                             planner_kwargs={"params": PinchGraspParams(mu=0.16)},
                             estimator=unidentifiable)
    # The second plan fails at the prior itself: planning again with the same prior
    # would only repeat it.
    assert calls == [0.16, 0.16]
    assert report.stopped_because == "planning failed at iteration 1"
    assert report.records[1].no_plan_at_mu is None


class _CreepingExecutor(AnalyticExecutor):
    """The analytic executor with a move to each plan's start that shifts the object in
    the grasp by ``creep`` (as the station's fast approach does, 0.1-0.6 mm)."""

    def __init__(self, *args, creep, **kwargs):
        super().__init__(*args, **kwargs)
        self.creep = np.asarray(creep, float)
        self.approached = []

    def approach(self, plan):
        self.approached.append(plan.r_f_B.value(plan.r_f_B.start_time())[:, 0].copy())
        if len(self.approached) == 1:  # the first plan's move; the replan's is short
            self._r_true = self._r_true + self.creep
        return 1.0


def test_the_loop_replans_from_the_grasp_measured_after_the_move_to_the_start():
    creep = np.array([4e-4, 5e-4, 0.0])
    executor = _CreepingExecutor(THESIS_INIT, creep=creep, config=AnalyticExecutorConfig(
        seed=0, measurement_noise_std=(1e-6, 1e-6, 1e-6)))
    calls = []

    def planner(r_init, r_goal, **kwargs):
        calls.append(np.array(r_init))
        return plan_dynamic_regrasp(r_init, r_goal, **kwargs)

    report = iterate_regrasp(executor, THESIS_GOAL, iterations=1, planner=planner,
                             replan_after_approach=(1e-4, math.radians(0.1)))
    record = report.records[0]
    assert record.replanned_after_approach, record.plan_reason
    np.testing.assert_allclose(record.approach_shift, creep, atol=1e-5)
    # The second plan starts where the object is after the move, and it ran.
    assert len(calls) == 2
    np.testing.assert_allclose(calls[1], THESIS_INIT + creep, atol=1e-5)
    np.testing.assert_allclose(record.r_start_measured, calls[1])
    np.testing.assert_allclose(record.r_start_true, THESIS_INIT + creep)
    np.testing.assert_allclose(record.plan.r_f_B.value(record.plan.r_f_B.start_time())[:, 0],
                               calls[1], atol=1e-9)
    assert record.execution.success


def test_the_loop_keeps_the_plan_when_the_move_did_not_shift_the_grasp():
    executor = _CreepingExecutor(THESIS_INIT, creep=np.zeros(3), config=AnalyticExecutorConfig(
        seed=0, measurement_noise_std=(1e-6, 1e-6, 1e-6)))
    report = iterate_regrasp(executor, THESIS_GOAL, iterations=1,
                             replan_after_approach=(1e-4, math.radians(0.1)))
    record = report.records[0]
    assert not record.replanned_after_approach
    assert np.all(np.abs(record.approach_shift) < 1e-5)
    assert len(executor.approached) == 1
    row = report.summary()["iterations"][0]
    assert row["replanned_after_approach"] is False
    assert len(row["approach_shift_mm_mm_deg"]) == 3


def test_a_grasp_lost_in_the_move_to_the_start_is_not_measured_again():
    class Losing(_CreepingExecutor):
        grasp_lost = None
        calls: list = []

        def approach(self, plan):
            self.calls.append("approach")
            self.grasp_lost = (0.1, "the object left the grasp in the move")
            return super().approach(plan)

        def measure_relative_pose(self):
            self.calls.append("measure")
            return super().measure_relative_pose()

        def execute(self, plan):
            self.calls.append("execute")
            return super().execute(plan)

    executor = Losing(THESIS_INIT, creep=np.zeros(3), config=AnalyticExecutorConfig(seed=0))
    report = iterate_regrasp(executor, THESIS_GOAL, iterations=1,
                             replan_after_approach=(1e-4, math.radians(0.1)))
    # No measurement between the move and the execution (the station's would raise); the
    # plan goes to the executor as made, which reports the lost grasp itself.
    assert executor.calls[:3] == ["measure", "approach", "execute"], executor.calls
    record = report.records[0]
    assert record.approach_shift is None and not record.replanned_after_approach
