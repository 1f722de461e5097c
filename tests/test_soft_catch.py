"""Tests of the soft-catch demo on the simulated station (hardware_sim/soft_catch*.py, Sec. 3.4).

The default catch is simulated once (module fixture, ~2 s of wall time) and its numbers
are checked by several tests; the failure cases run short horizons.
"""

import json
import math

import numpy as np
import pytest

from drake_slide.app import cli
from drake_slide.app.figures.soft_catch import catch_figure
from hardware_sim.soft_catch.kinematics import EndPointTarget
from hardware_sim.soft_catch.scenario import (
    dump_soft_catch_scenario,
    load_soft_catch_scenario,
    soft_catch_scenario_names,
)
from hardware_sim.soft_catch.station import build_soft_catch_station, run_soft_catch
from hardware_sim.soft_catch.systems import Phase

# Every test here simulates the MultibodyPlant station (see conftest.py).
pytestmark = pytest.mark.slow

# "Soft": the relative speed of ball and palm at the first contact is below this fraction
# of the ball's speed (measured 1.7 % for the default seed, 2-10 % over seeds 0-7; a ball
# dropped on a still palm hits at 100 % and bounces ~6 cm).
SOFT_FRACTION = 0.15


@pytest.fixture(scope="module")
def default_catch():
    return run_soft_catch(scenario=load_soft_catch_scenario())


def test_default_seeded_catch_succeeds_softly(default_catch):
    r = default_catch
    assert r.success, r.reason
    assert r.reason == "caught"
    assert r.detect_time < r.commit_time < r.planned_contact_time < r.sim_time
    assert math.isfinite(r.contact_time)
    assert r.ball_speed_at_contact > 2.0, "the ball is moving fast at the catch"
    assert r.relative_speed_at_contact < SOFT_FRACTION * r.ball_speed_at_contact
    # No bounce: the ball never lifts off by more than 2 mm after the first contact.
    assert r.max_bounce_height < 2e-3
    # Position matching at the contact: the ball lands within 5 mm of the palm centre.
    assert np.linalg.norm(r.position_error_at_contact) < 5e-3
    # At the end it rests near the centre (the success criteria of the scenario).
    assert r.final_offset < 0.08 and r.final_relative_speed < 0.05
    assert not r.joint_limit_violation


def test_catch_summary_is_json_and_figure_renders(default_catch, tmp_path):
    summary = default_catch.summary()
    text = json.dumps(summary)
    assert json.loads(text)["success"] is True
    for key in ("relative_speed_at_contact", "ball_speed_at_contact", "max_bounce_height",
                "position_error_at_contact_norm", "velocity_error_at_contact_norm",
                "realtime_factor", "refusals"):
        assert key in summary, key
    fig = catch_figure(default_catch)
    path = tmp_path / "fig.png"
    fig.savefig(path)
    assert path.stat().st_size > 10_000


def test_same_seed_gives_the_same_numbers(default_catch):
    again = run_soft_catch(scenario=load_soft_catch_scenario())
    first, second = default_catch.summary(), again.summary()
    for key in ("wall_time", "realtime_factor"):
        first.pop(key), second.pop(key)
    assert first == second


def test_unreachable_throw_is_a_failed_catch_with_its_reason():
    r = run_soft_catch(scenario=load_soft_catch_scenario(scenario_name="Unreachable"))
    assert not r.success
    assert "outside the workspace" in r.reason and "wrist centre" in r.reason, r.reason
    assert math.isfinite(r.failure_time) and not math.isfinite(r.commit_time)
    assert "ball never touched the palm" in r.reason


def test_a_throw_beyond_the_joint_limits_is_refused_with_the_joint():
    # Accelerations of 5 rad/s^2 cannot start a catch in ~0.15 s.
    scenario = load_soft_catch_scenario(scenario_text="{simulation_duration: 0.7, arm: "
                                        "{acceleration_limits: [5, 5, 5, 5, 5, 5, 5]}}")
    r = run_soft_catch(scenario=scenario)
    assert not r.success
    assert "'joint limits' refusal" in r.reason and "WAM joint" in r.reason, r.reason
    assert "acceleration" in r.reason


def test_every_named_scenario_loads_and_round_trips():
    for name in soft_catch_scenario_names():
        scenario = load_soft_catch_scenario(scenario_name=name)
        again = load_soft_catch_scenario(scenario_text=dump_soft_catch_scenario(scenario))
        assert dump_soft_catch_scenario(again) == dump_soft_catch_scenario(scenario), name


@pytest.mark.parametrize("text, message", [
    ("{catch: {d_stop: -0.1}}", "catch.d_stop = -0.1"),
    ("{catch: {stop_mode: sideways}}", "catch.stop_mode = 'sideways'"),
    ("{throw: {release_velocity: [1, 2]}}", "throw.release_velocity has shape"),
    ("{catch: {dstop: 0.3}}", "'catch.dstop' is not a field of CatchConfig"),
    ("{filter: {period: 0.004}}", "filter.period = 0.004 s breaks '= controller.period"),
])
def test_bad_scenario_fields_name_the_field_and_the_limit(text, message):
    with pytest.raises(ValueError, match=message.replace(".", r"\.").replace("[", r"\[")):
        load_soft_catch_scenario(scenario_text=text)


def test_waiting_pose_and_joint_reference_kinematics():
    station = build_soft_catch_station(scenario=load_soft_catch_scenario(), loggers=False)
    planner = station.planner
    kinematics = planner._kin
    q0 = station.initial_wam_positions
    X = kinematics.pose(q0)
    # Drake's InverseKinematics put the end-point at the waiting position, palm level.
    np.testing.assert_allclose(X.translation(), station.scenario.arm.wait_position, atol=1e-5)
    np.testing.assert_allclose(X.rotation().matrix()[:, 2], [0, 0, 1], atol=1e-5)
    # The resolved-acceleration reference follows a 0.5 m/s downward line: forward
    # kinematics residual of the integrated joints (the IK answer) below 0.1 mm.
    integrator = planner._integrator
    q, v, a, h = q0.copy(), np.zeros(7), np.zeros(7), 0.002
    start = X.translation()
    for k in range(100):
        t = (k + 1) * h
        speed = min(t, 0.1) * 5.0  # ramp to 0.5 m/s in 0.1 s
        depth = 2.5 * min(t, 0.1) ** 2 + max(t - 0.1, 0.0) * 0.5
        target = EndPointTarget(start - [0, 0, depth], np.array([0, 0, -speed]),
                                np.array([0, 0, -5.0 if t <= 0.1 else 0.0]), np.eye(3))
        q, v, a, violation = integrator.step(k * h, q, v, a, h, target)
        assert violation is None
    np.testing.assert_allclose(kinematics.pose(q).translation(), target.position, atol=1e-4)
    # An impossible target is limited to the joint bounds, and the violation is named.
    far = EndPointTarget(start, np.zeros(3), np.array([0.0, 0.0, -500.0]), np.eye(3))
    _, _, a, violation = integrator.step(0.0, q0, np.zeros(7), np.zeros(7), h, far)
    low, high = integrator.bounds(q0, np.zeros(7), h)
    assert np.all(a >= low - 1e-9) and np.all(a <= high + 1e-9)
    assert violation is not None and violation.kind == "acceleration"
    assert "WAM joint" in violation.reason and "breaks" in violation.reason


def test_cli_writes_the_outputs_and_exits_1_for_a_failed_catch(tmp_path, capsys):
    out = tmp_path / "catch"
    code = cli.main(["soft-catch", "--scenario", "Unreachable", "--seed", "3", "--out",
                     str(out), "--json"])
    assert code == 1
    summary = json.loads(capsys.readouterr().out)
    assert summary["success"] is False and "workspace" in summary["reason"]
    written = json.loads((out / "summary.json").read_text())
    assert written["scenario_name"] == "Unreachable" and "random_seed: 3" in \
        written["scenario_yaml"]
    assert (out / "soft_catch.png").stat().st_size > 10_000
    assert (out / "replay.html").read_text().lstrip().startswith("<")
    assert not list(out.glob("*.partial*")), "a temporary file was left behind"


def test_cli_rejects_bad_input_with_the_argument(capsys):
    assert cli.main(["soft-catch", "--seed", "-1", "--out", "/nonexistent/x"]) == 2
    assert "--seed = -1" in capsys.readouterr().err
    assert cli.main(["soft-catch", "--scenario", "Nope"]) == 2
    assert "scenario_name = 'Nope'" in capsys.readouterr().err


def test_phase_names_cover_every_phase():
    assert Phase.NAMES[Phase.FAILED] == "failed" and len(Phase.NAMES) == 6
