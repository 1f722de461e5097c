"""Tests of the physics executor (hardware_sim/executor.py) behind the iterative loop."""

import dataclasses
import math

import numpy as np
import pytest

from hardware_sim.pinch.executor import StationExecutor
from hardware_sim.pinch.hand_motion import (
    minimum_jerk_hand_motion,
    plan_from_hand_motion,
    velocity_pulse_hand_motion,
)
from hardware_sim.pinch.models import exact_arm3r
from hardware_sim.pinch.scenario import load_scenario
from hardware_sim.pinch.station import build_station
from planning.pinch.executor import ExecutionResult, RegraspExecutor
from planning.pinch.plan import check_joint_limits

# Every test here simulates the MultibodyPlant station (see conftest.py).
pytestmark = pytest.mark.slow


def _plan(scenario, delta, duration, **kwargs):
    start = np.asarray(kwargs.pop("start", scenario.initial.hand.pose), float)
    motion = minimum_jerk_hand_motion(start=start, delta=delta, duration=duration, **kwargs)
    return plan_from_hand_motion(motion, r_f_B=scenario.initial.grasp.r_f_B, arm=exact_arm3r())


@pytest.fixture
def executor():
    """A fresh station per test: tests that move the world must not change another's
    starting state (a module-scoped executor made the outcomes order-dependent)."""
    return StationExecutor(scenario=load_scenario())


def test_station_executor_is_a_regrasp_executor(executor):
    assert isinstance(executor, RegraspExecutor)
    r = executor.measure_relative_pose()
    # Vision noise is 0.5 mm per axis; the CAF smooths it.
    np.testing.assert_allclose(r[:2], executor.scenario.initial.grasp.r_f_B[:2], atol=2e-3)
    assert abs(r[2] - executor.scenario.initial.grasp.r_f_B[2]) < math.radians(2)


def test_execute_moves_to_the_plan_start_runs_it_and_reports(executor):
    scenario = executor.scenario
    # The plan starts 3 cm away from the current hand pose: the executor approaches first.
    start = scenario.initial.hand.pose + np.array([0.03, -0.02, 0.05])
    plan = _plan(scenario, [0.03, 0.0, 0.05], 0.4, start=start)
    t_before = executor.time
    result = executor.execute(plan)
    assert isinstance(result, ExecutionResult)
    assert result.success, result.reason
    approach = result.approach_duration
    assert approach > 0.1, "no slow approach to the plan's start"
    total = 0.4 + scenario.executor.settle_time
    assert result.sim_time == pytest.approx(approach + total, abs=1e-6)
    assert executor.time == pytest.approx(t_before + result.sim_time, abs=1e-9)
    n = len(result.t)
    assert result.r_f_B_measured.shape == (n, 3) and result.r_f_B_true.shape == (n, 3)
    assert result.t[0] == pytest.approx(0.0, abs=0.003) and result.t[-1] > 0.4
    # Sticking: the truth stays at the initial grasp, the measurement within the noise.
    np.testing.assert_allclose(result.final_r_f_B_true[:2], scenario.initial.grasp.r_f_B[:2],
                               atol=5e-5)
    np.testing.assert_allclose(result.final_r_f_B_measured[:2], result.final_r_f_B_true[:2],
                               atol=2e-3)
    rms = np.sqrt(np.mean((result.r_f_B_measured - result.r_f_B_true) ** 2, axis=0))
    assert np.all(rms[:2] < 1.5e-3), f"measured vs true r_f^B RMS {rms}"
    for stat in (result.hand_tracking_mean_abs, result.hand_tracking_std):
        assert stat.shape == (3,) and np.all(np.isfinite(stat))
    assert np.all(result.hand_tracking_mean_abs[:2] < 1e-3), result.hand_tracking_mean_abs
    assert result.wall_time > 0


def test_the_world_keeps_its_state_between_executions(executor):
    hand_before = executor.station.hand_pose(executor.simulator.get_context())
    scenario = executor.scenario
    # A plan starting where the hand is: no approach.
    plan = _plan(scenario, [-0.01, 0.01, 0.0], 0.2, start=hand_before)
    result = executor.execute(plan)
    assert result.success, result.reason
    assert result.approach_duration < 0.05
    hand_after = executor.station.hand_pose(executor.simulator.get_context())
    np.testing.assert_allclose(hand_after[:2], hand_before[:2] + [-0.01, 0.01], atol=5e-4)


def test_approach_moves_to_the_plan_start_and_execute_then_starts_there(executor):
    scenario = executor.scenario
    start = scenario.initial.hand.pose + np.array([0.03, -0.02, 0.05])
    plan = _plan(scenario, [0.03, 0.0, 0.05], 0.4, start=start)
    t_before = executor.time
    duration = executor.approach(plan)
    assert duration > 0.1
    assert executor.time == pytest.approx(t_before + duration + scenario.executor.settle_time,
                                          abs=1e-9)
    hand = executor.station.hand_pose(executor.simulator.get_context())
    np.testing.assert_allclose(hand[:2], start[:2], atol=5e-4)
    assert executor.approach(plan) == 0.0  # already there
    result = executor.execute(plan)
    assert result.success, result.reason
    assert result.approach_duration == 0.0
    np.testing.assert_allclose(result.final_r_f_B_true[:2], scenario.initial.grasp.r_f_B[:2],
                               atol=5e-5)


def test_approach_refuses_what_execute_refuses(executor):
    scenario = executor.scenario
    plan = _plan(scenario, [0.1, 0.0, 0.0], 0.1)  # beyond Table 4.1, as below
    t_before = executor.time
    with pytest.raises(ValueError, match=r"WAM joint \d .* at t = .* breaks"):
        executor.approach(plan)
    assert executor.time == t_before, "moved for a refused plan"


def test_a_plan_breaking_a_joint_limit_is_refused_before_simulating(executor):
    scenario = executor.scenario
    # 10 cm in 0.1 s needs ~58 m/s^2 at the hand: beyond Table 4.1.
    plan = _plan(scenario, [0.1, 0.0, 0.0], 0.1)
    t_before = executor.time
    with pytest.raises(ValueError, match=r"WAM joint \d .* at t = .* breaks") as info:
        executor.execute(plan)
    assert "acceleration" in str(info.value) or "velocity" in str(info.value)
    assert executor.time == t_before, "simulated a refused plan"


def test_check_joint_limits_names_position_limits():
    scenario = load_scenario()
    plan = _plan(scenario, [0.02, 0.0, 0.0], 1.0)
    limits = dataclasses.replace(plan.limits, position_max=np.array([2.6, 1.0, 1.6]),
                                 position_min=np.array([-2.6, -0.9, -1.6]))
    with pytest.raises(ValueError, match=r"WAM joint 4 position = .* breaks .* <= 1 rad"):
        check_joint_limits(plan, limits)


def test_a_failed_plan_is_refused(executor):
    scenario = executor.scenario
    plan = dataclasses.replace(_plan(scenario, [0.01, 0, 0], 0.3), success=False,
                               reason="infeasible")
    with pytest.raises(ValueError, match="infeasible"):
        executor.execute(plan)


def test_object_leaving_the_grasp_is_a_failed_experiment_with_its_time():
    # Nearly frictionless pads and the plate's short side along the motion: the hand
    # moves 6 cm and the pad slides off the 9 cm side.
    scenario = load_scenario(scenario_text="{contact: {friction: 0.005}, initial: {grasp: "
                             "{x: 0.0, y: 0.0, theta_deg: 90.0}}}")
    executor = StationExecutor(scenario=scenario)
    angle = math.radians(120.0)
    motion = velocity_pulse_hand_motion(start=scenario.initial.hand.pose,
                                        direction=[math.cos(angle), math.sin(angle)],
                                        peak_speed=0.5, rise_time=0.045, fall_time=0.2,
                                        hold_before=0.02, hold_after=0.05)
    result = executor.execute(plan_from_hand_motion(
        motion, r_f_B=scenario.initial.grasp.r_f_B, arm=exact_arm3r()))
    assert not result.success
    assert "left the grasp" in result.reason
    assert 0.02 < result.failure_time < 0.3, result.failure_time
    assert executor.grasp_lost is not None
    # The next experiment cannot start: it fails at once, naming when the grasp was lost.
    again = executor.execute(plan_from_hand_motion(
        motion, r_f_B=scenario.initial.grasp.r_f_B, arm=exact_arm3r()))
    assert not again.success and "already left" in again.reason
    with pytest.raises(RuntimeError, match="no object in the grasp"):
        executor.measure_relative_pose()


@pytest.mark.parametrize("text, message", [
    ("{initial: {hand: {x: 1.5, y: 0.0, theta_deg: 0.0}}}", "unreachable"),
    ("{initial: {grasp: {x: 0.03, y: 0.02, theta_deg: 180.0}}}", "gamma_max"),
    # Refused when the scenario loads: the pad centre is on the plate edge (issue 12).
    ("{initial: {grasp: {x: 0.0, y: 0.05, theta_deg: 180.0}}}",
     r"initial\.grasp = \[0 m, 0\.05 m\] puts 62 % of the 25\.4 mm pad off the"),
])
def test_an_invalid_initial_placement_is_refused(text, message):
    with pytest.raises(ValueError, match=message):
        build_station(scenario=load_scenario(scenario_text=text))
