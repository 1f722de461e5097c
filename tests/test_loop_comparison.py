"""The loop comparison (issue 14) on the station, run through the shared local engine."""

import math

import numpy as np
import pytest

from drake_slide.app.cli import main
from hardware_sim.pinch.loop_comparison import compare_loops, run_case
from planning.pinch.problems import THESIS_INIT


@pytest.mark.slow
def test_two_workers_run_the_open_and_feedback_first_regrasps_in_case_order():
    # One first regrasp at the default friction, open loop and with slide feedback, in
    # two worker processes (the path `drake-slide loop-compare` takes by default).
    results = compare_loops([0.17], ["open", "feedback"], [("thesis", THESIS_INIT)],
                            iterations=1, workers=2)
    assert [(r["friction"], r["loop"], r["start"]) for r in results] == [
        (0.17, "open", "thesis"), (0.17, "feedback", "thesis")]
    open_loop, feedback = results
    for case in results:
        assert case["completed"], case.get("failure")
        assert len(case["iterations"]) == 1
        assert np.all(np.isfinite(case["iterations"][0]["error_after_mm_mm_deg"]))
    assert open_loop["iterations"][0]["feedback"] is None
    ticks = feedback["iterations"][0]["feedback"]
    assert ticks["ticks_active"] > 50  # the slide window at 500 Hz, closed loop
    assert ticks["ticks_stale"] <= 0.05 * ticks["ticks_active"]

    def size(case):
        e = case["iterations"][0]["error_after_mm_mm_deg"]
        return math.hypot(e[0], e[1])

    # Measured (20 Dec 2026): the feedback removes most of the open loop's undershoot
    # at 0.17 (|xy| 5.9 mm -> 2.3 mm).
    assert size(feedback) < 0.6 * size(open_loop)


@pytest.mark.parametrize("argv, message", [
    (["--loops", "open,closed"], "--loops = 'open,closed'"),
    (["--frictions", "0.17,abc"], "--frictions = '0.17,abc'"),
    (["--workers", "0"], "--workers = 0"),
    (["--iterations", "0"], "--iterations = 0"),
    (["--plan-limit-scale", "1.5"], "--plan-limit-scale = 1.5 breaks '0.1 <= S <= 1'"),
    (["--plan-limit-scale", "nan"], "--plan-limit-scale = nan"),
    (["--plan-friction", "0"], "--plan-friction = 0.0 breaks '0 < mu <= 5'"),
    (["--stick-margin", "0.95"], "--stick-margin = 0.95 breaks '0 <= M <= 0.9'"),
    (["--measure-window", "3"], "--measure-window = 3.0 breaks '0 <= S <= 2'"),
    (["--stop-time", "-1"], "--stop-time = -1.0 breaks '0 <= S <= 2'"),
    (["--plan-torsion-scale", "0"], "--plan-torsion-scale = 0.0 breaks '0.1 <= S <= 10'"),
    (["--stop-ramp-time", "0"], "--stop-ramp-time = 0.0 breaks '0 < S <= 2'"),
    (["--plan-position-margin", "1.5"],
     "--plan-position-margin = 1.5 breaks '0 <= RAD <= 1'"),
])
def test_bad_input_is_refused_before_any_case_runs(argv, message, tmp_path, capsys):
    code = main(["loop-compare", "--out", str(tmp_path / "lc"), *argv])
    assert code != 0
    assert message in capsys.readouterr().err
    assert not (tmp_path / "lc").exists()


@pytest.mark.slow
def test_the_estimate_after_one_station_regrasp_is_within_ten_percent_of_the_physics():
    # One first regrasp on the station ("both": slide feedback, then the friction
    # estimate of its observation), at a true friction below the planner's 0.16 that
    # the estimator never sees. Before the replays' stop speed (25 Dec 2026) every replay
    # of this case stopped at the evaluation budget (stiff) and the prior was kept.
    case = run_case(0.13, "both", THESIS_INIT, seed=0, iterations=1, feedback_law="tvlqr")
    assert case["completed"], case.get("failure")
    estimate = case["iterations"][0]["friction_estimate"]
    assert estimate["identifiable"], estimate["reason"]
    assert "max_replay_evaluations" not in estimate["reason"]
    assert abs(estimate["mu"] - 0.13) < 0.10 * 0.13, estimate
    assert estimate["mu_used"] == estimate["mu"]


def test_the_table_names_the_iterations_the_joint_stop_guard_braked():
    # One line per case; the guard's braked ticks (feedback report) are appended per
    # iteration, and a case without any stays as it was.
    from hardware_sim.pinch.loop_comparison import comparison_table

    def case(counts):
        rows = [{"iteration": k, "error_after_mm_mm_deg": [1.0, -2.0, 0.5],
                 "planning_time_s": 0.5, "friction_estimate": None,
                 "feedback": {"ticks_active": 90, "ticks_saturated": 10, "ticks_stale": 0,
                              "ticks_position_limited": n}} for k, n in enumerate(counts)]
        return {"friction": 0.13, "loop": "both", "start": "thesis", "completed": True,
                "iterations_to_tolerance": 2, "iterations": rows}

    lines = comparison_table([case([0, 25]), case([0, 0])]).splitlines()
    assert lines[2].endswith("joint-stop guard: 25 ticks in iteration 1")
    assert "joint-stop guard" not in lines[3]
    assert lines[2].split("joint-stop")[0].rstrip() == lines[3].rstrip()
