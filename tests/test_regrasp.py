"""Tests of the main job on the station: the iterative loop on physics, the regrasp CLI,
the model-vs-physics comparison and the clearance guard (hardware_sim/regrasp.py,
commands_regrasp.py, model_vs_physics.py, clearance.py)."""

import json
import math

import numpy as np
import pytest

from drake_slide.app.cli import main
from hardware_sim.pinch.executor import StationExecutor
from hardware_sim.pinch.hand_motion import (
    minimum_jerk_hand_motion,
    plan_from_hand_motion,
    velocity_pulse_hand_motion,
)
from hardware_sim.pinch.model_vs_physics import compare_execution
from hardware_sim.pinch.models import exact_arm3r
from hardware_sim.pinch.regrasp import StationPlanner
from hardware_sim.pinch.scenario import load_scenario
from planning.pinch.iterate import iterate_regrasp
from planning.pinch.problems import THESIS_GOAL, THESIS_INIT

# A quick approach to the plan's start (the default 0.3 rad/s takes ~10 s of sim).
FAST = "{executor: {approach_max_velocity: 2.0, approach_max_acceleration: 6.0}}"
SMALL = ("{executor: {approach_max_velocity: 2.0, approach_max_acceleration: 6.0}, "
         "initial: {grasp: {x: -0.004, y: -0.007, theta_deg: 174.0}}}")

pytestmark = pytest.mark.slow


def test_station_executor_plugs_into_the_loop_and_the_error_moves_toward_the_goal():
    executor = StationExecutor(scenario=load_scenario(scenario_text=SMALL))
    report = iterate_regrasp(executor, THESIS_GOAL, iterations=1,
                             planner=StationPlanner.for_executor(executor))
    (record,) = report.records
    assert record.plan_success, record.plan_reason
    assert record.execution.success, record.execution.reason
    before, after = record.error_before(THESIS_GOAL), record.error_after(THESIS_GOAL)
    assert math.hypot(after[0], after[1]) < 0.7 * math.hypot(before[0], before[1]), \
        (before, after)
    assert abs(after[2]) < 0.7 * abs(before[2]), (before, after)
    # The loop replans from the measurement (vision + CAF), which is near the truth.
    np.testing.assert_allclose(record.r_start_measured[:2], record.r_start_true[:2], atol=2e-3)
    assert "min_elbow_angle" in record.plan_reason


def test_station_planner_keeps_the_object_clear_of_the_arm():
    executor = StationExecutor(scenario=load_scenario())
    planner = StationPlanner.for_executor(executor)
    plan = planner(THESIS_INIT, THESIS_GOAL)
    assert plan.success, plan.reason
    assert planner.used == [1.2]
    assert "clearance" in plan.reason


def test_executor_refuses_a_plan_that_sweeps_the_object_into_the_arm():
    # The planner's default elbow band started the thesis regrasp here: the plate is
    # inside the WAM's upper arm.
    executor = StationExecutor(scenario=load_scenario())
    arm = exact_arm3r()
    folded = arm.forward_kinematics(np.array([-0.87, 2.88, 1.23]))
    motion = minimum_jerk_hand_motion(start=folded, delta=[0.0, 0.0, 0.01], duration=0.1)
    plan = plan_from_hand_motion(motion, r_f_B=THESIS_INIT, arm=arm)
    t_before = executor.time
    with pytest.raises(ValueError, match=r"from WAM wam_link\d.*min_clearance = 5 mm"):
        executor.execute(plan)
    assert executor.time == t_before, "the refused plan was simulated"


def test_model_vs_physics_gives_finite_differences_for_a_short_motion():
    # A sharp rise and a gentle fall slide the centred object a few mm one way (the
    # 1-DOF Coulomb setting of the station tests, friction 0.1).
    scenario = load_scenario(scenario_name="Centered", scenario_text="{contact: {friction: 0.1}}")
    executor = StationExecutor(scenario=scenario)
    start = executor.station.hand_pose(executor.simulator.get_context())
    angle = math.radians(120.0)
    motion = velocity_pulse_hand_motion(
        start=start, direction=[math.cos(angle), math.sin(angle)], peak_speed=0.5,
        rise_time=0.045, fall_time=0.2, hold_before=0.02, hold_after=0.1)
    plan = plan_from_hand_motion(motion, r_f_B=scenario.initial.grasp.r_f_B, arm=exact_arm3r())
    result = executor.execute(plan)
    assert result.success, result.reason
    row = compare_execution("pulse", result, mu=scenario.contact.friction, plan=plan)
    assert row.analytic_success, row.analytic_reason
    assert np.all(np.isfinite(row.difference)), row.difference
    slide = math.hypot(*row.physics_change[:2])
    assert slide > 2e-3, f"the sharp pulse should slide the object (moved {slide:.2e} m)"
    # Same motion, same friction: for this centred 1-DOF-like slide the model and the
    # physics agree to about 1 % of the slide (measured).
    assert math.hypot(*row.difference[:2]) < 0.1 * slide, (row.difference, slide)
    data = row.to_dict()
    assert data["difference_analytic_minus_physics_mm_mm_deg"] == pytest.approx(
        [row.difference[0] * 1e3, row.difference[1] * 1e3, math.degrees(row.difference[2])])
    assert data["analytic_planned_motion_final_mm_mm_deg"] is not None


def test_regrasp_cli_runs_one_iteration_and_writes_its_outputs(tmp_path, capsys):
    out = tmp_path / "regrasp"
    code = main(["regrasp", "--iterations", "1", "--out", str(out), "--quiet", "--json",
                 "--scenario-text", FAST])
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    json.loads(capsys.readouterr().out)  # --json prints parseable JSON, nothing else
    assert summary["completed"] and len(summary["iterations"]) == 1
    row = summary["iterations"][0]
    assert row["error_before_mm_mm_deg"] == pytest.approx([-11.0, -22.0, -16.0], abs=0.2)
    for key in ("planning_time_s", "sim_time_s", "wall_time_s"):
        assert row[key] > 0, key
    after = summary["final_error_true_mm_mm_deg"]
    assert math.hypot(after[0], after[1]) < math.hypot(-11.0, -22.0)
    assert summary["friction"] == {"simulated_true": 0.17, "planner": 0.16}
    for name in summary["files"]:
        assert (out / name).stat().st_size > 0, name
    assert {"fig4_13_relative_pose.png", "fig4_14_finger_tracking.png",
            "fig4_15_iterations.png", "replay.html"} <= set(summary["files"])
    assert "<html" in (out / "replay.html").read_text()[:2000].lower()
    assert not list(out.glob("*.partial*")), "temporary files left behind"


@pytest.mark.parametrize("argv, message", [
    (["--iterations", "0"], "--iterations = 0 breaks 'iterations >= 1'"),
    (["--scenario", "Nope"], "scenario_name = 'Nope' is not in"),
    (["--scenario-text", "{contact: {frction: 0.2}}"], "'contact.frction' is not a field"),
    (["--compare-plans", "-1"], "--compare-plans = -1 breaks"),
])
def test_regrasp_cli_bad_input_names_the_argument(tmp_path, capsys, argv, message):
    code = main(["regrasp", "--out", str(tmp_path), "--quiet", *argv])
    assert code == 2
    assert message in capsys.readouterr().err
