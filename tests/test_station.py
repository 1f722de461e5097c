"""Tests of the station diagram and its physics (hardware_sim/station.py, Sec. 4.6-4.7)."""

import math

import numpy as np
import pytest

from hardware_sim.pinch.executor import StationExecutor
from hardware_sim.pinch.hand_motion import (
    minimum_jerk_hand_motion,
    plan_from_hand_motion,
    velocity_pulse_hand_motion,
)
from hardware_sim.pinch.measurements import coulomb_slip
from hardware_sim.pinch.models import exact_arm3r
from hardware_sim.pinch.scenario import load_scenario, scenario_names
from hardware_sim.pinch.station import build_station, run

# Every test here simulates the MultibodyPlant station (see conftest.py).
pytestmark = pytest.mark.slow


@pytest.mark.parametrize("name", scenario_names())
def test_every_named_scenario_builds_and_runs_a_short_horizon(name):
    scenario = load_scenario(scenario_name=name, scenario_text="{simulation_duration: 0.05}")
    station, simulator = run(scenario=scenario)
    context = simulator.get_context()
    assert context.get_time() == pytest.approx(0.05)
    r = station.diagram.GetOutputPort("grasp.r_f_B_true").Eval(context)
    np.testing.assert_allclose(r[:2], scenario.initial.grasp.r_f_B[:2], atol=1e-5,
                               err_msg=f"{name}: the object moved while holding still")
    assert math.remainder(r[2] - scenario.initial.grasp.r_f_B[2], 2 * math.pi) == \
        pytest.approx(0.0, abs=1e-4)


def test_exported_ports_are_named_model_dot_signal():
    station = build_station(scenario=load_scenario(
        scenario_text="{filter: {estimate_hand: true}}"))
    diagram = station.diagram
    outputs = {diagram.get_output_port(i).get_name() for i in range(diagram.num_output_ports())}
    expected = {"wam.state_measured", "wam.state_desired", "wam.torque_commanded",
                "object.pose_estimated", "object.pose_measured", "object.estimate",
                "object.stale", "hand.pose_estimated", "hand.pose_measured",
                "hand.estimate", "hand.stale", "mocap.frames_captured", "object.pose_true",
                "hand.pose_true", "grasp.r_f_B_true", "plant.state", "plant.contact_results",
                "plant.body_poses", "query_object"}
    assert expected <= outputs, f"missing ports: {expected - outputs}"
    for name in outputs:
        assert name == "query_object" or "." in name, f"port {name!r} is not <model>.<signal>"


def test_hold_pads_press_with_the_appendix_b_forces():
    scenario = load_scenario()
    station, simulator = run(scenario=scenario)
    results = station.diagram.GetOutputPort("plant.contact_results").Eval(
        simulator.get_context())
    forces = sorted(results.hydroelastic_contact_info(i).F_Ac_W().translational()[2]
                    for i in range(results.num_hydroelastic_contacts()))
    assert len(forces) == 2, "both pads must touch the plate"
    f_n1 = 0.05 * 7.0 / 0.17  # L_S |S| / L (Eq. B.1)
    weight = 0.049 * 9.81
    # Hydroelastic patch forces in steady state: within 0.5 % of the App. B statics.
    assert abs(forces[1]) == pytest.approx(f_n1, rel=5e-3)
    assert abs(forces[0]) == pytest.approx(f_n1 + weight, rel=5e-3)


def test_replay_html_is_written_and_self_contained(tmp_path):
    path = tmp_path / "out" / "replay.html"
    scenario = load_scenario(scenario_text="{simulation_duration: 0.05, visualization: "
                             f"{{replay_html: '{path}'}}}}")
    run(scenario=scenario)
    text = path.read_text()
    assert text.lstrip().lower().startswith("<!doctype html") or "<html" in text[:2000]
    assert len(text) > 100_000, "the replay does not embed meshcat"
    assert not list(path.parent.glob("*.partial")), "a partial file was left behind"


def test_object_sticks_under_a_gentle_hand_motion():
    executor = StationExecutor(scenario=load_scenario())
    scenario = executor.scenario
    # 2.2 cm in 1 s: peak acceleration 0.13 m/s^2, 0.7 % of the friction limit.
    motion = minimum_jerk_hand_motion(start=scenario.initial.hand.pose,
                                      delta=[0.02, 0.01, 0.0], duration=1.0)
    result = executor.execute(plan_from_hand_motion(
        motion, r_f_B=scenario.initial.grasp.r_f_B, arm=exact_arm3r()))
    assert result.success, result.reason
    r = result.trace.r_f_B
    t = result.trace.t
    creep = np.linalg.norm(r[-1, :2] - r[0, :2]) / (t[-1] - t[0])
    assert creep < 1e-6, f"creep {creep * 1e6:.3f} um/s breaks '< 1 um/s'"
    assert abs(r[-1, 2] - r[0, 2]) < 1e-5, "the object turned in the grasp"
    # The Fig. 4.14 analog: tracking errors far below the thesis' millimetres.
    assert np.all(result.hand_tracking_mean_abs[:2] < 2e-4), result.hand_tracking_mean_abs


def test_object_slides_under_a_sharp_motion_as_the_coulomb_estimate_predicts():
    # Friction lowered to 0.1 so a within-limits motion (peak 21 m/s^2 rising, 4.7 m/s^2
    # falling) slides the object by several millimetres, one way only.
    scenario = load_scenario(scenario_name="Centered",
                             scenario_text="{contact: {friction: 0.1}}")
    executor = StationExecutor(scenario=scenario)
    angle = math.radians(120.0)
    motion = velocity_pulse_hand_motion(start=scenario.initial.hand.pose,
                                        direction=[math.cos(angle), math.sin(angle)],
                                        peak_speed=0.5, rise_time=0.045, fall_time=0.2,
                                        hold_before=0.05, hold_after=0.1)
    result = executor.execute(plan_from_hand_motion(
        motion, r_f_B=scenario.initial.grasp.r_f_B, arm=exact_arm3r()))
    assert result.success, result.reason
    t = result.trace.t
    hand = result.trace.q_hand[:, :2]
    obj = result.trace.q_object[:, :2]
    slip = (hand[-1] - obj[-1]) - (hand[0] - obj[0])
    # Normal forces of App. B: f_N1 = L_S |S| / L on the top pad, f_N1 + m g below.
    normal = 2 * 0.05 * 7.0 / 0.17 + 0.049 * 9.81
    a_f = scenario.contact.friction * normal / 0.049
    predicted = coulomb_slip(t, hand, obj[0], a_f)
    assert np.linalg.norm(predicted) > 3e-3, "the motion should slide the object mm"
    error = np.linalg.norm(slip - predicted) / np.linalg.norm(predicted)
    assert error < 0.05, (f"slip {slip * 1e3} mm vs Coulomb {predicted * 1e3} mm "
                          f"({100 * error:.1f} % off)")
