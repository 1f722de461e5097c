"""Tests of the repeatability trials (hardware_sim/trials.py, commands_trials.py)."""

import json

import pytest

from drake_slide.app.cli import main
from hardware_sim.pinch.trials import run_trial, run_trials, trial_seed, trials_summary
from planning.pinch.problems import trial_initial_grasps

FAST = "{executor: {approach_max_velocity: 2.0, approach_max_acceleration: 6.0}}"
SEED = 3

pytestmark = pytest.mark.slow


def _errors(trial):
    return [(row["error_before_mm_mm_deg"], row["error_after_mm_mm_deg"])
            for row in trial["iterations"]]


@pytest.fixture(scope="module")
def in_process():
    return run_trials(2, iterations=1, workers=1, seed=SEED, scenario_text=FAST)


def test_trials_complete_and_move_toward_the_goal(in_process):
    assert [t["trial"] for t in in_process] == [0, 1]
    for trial in in_process:
        assert trial["completed"], trial["failure"]
        assert trial["random_seed"] == trial_seed(SEED, trial["trial"])
        (before, after), = _errors(trial)
        assert abs(after[1]) < abs(before[1]) and abs(after[2]) < abs(before[2])
    stats = trials_summary(in_process, iterations=1)
    assert stats["completed"] == 2
    assert stats["per_iteration"][0]["planning_time_s"]["count"] == 2


def test_same_seed_same_numbers(in_process):
    r_init = trial_initial_grasps(2, seed=SEED)[1]
    again = run_trial(1, r_init, seed=SEED, iterations=1, scenario_text=FAST)
    assert _errors(again) == _errors(in_process[1])
    assert again["r_init_mm_mm_deg"] == in_process[1]["r_init_mm_mm_deg"]


def test_trials_cli_with_worker_processes_gives_the_same_numbers(in_process, tmp_path, capsys):
    out = tmp_path / "trials"
    code = main(["trials", "--n", "2", "--iterations", "1", "--workers", "2", "--seed",
                 str(SEED), "--out", str(out), "--scenario-text", FAST, "--json"])
    assert code == 0
    json.loads(capsys.readouterr().out)  # --json prints parseable JSON, nothing else
    summary = json.loads((out / "summary.json").read_text())
    assert summary["workers"] == 2
    assert len(summary["trials"]) == len(in_process) == 2
    for ours, theirs in zip(summary["trials"], in_process, strict=True):
        assert _errors(ours) == _errors(theirs), "worker processes changed the numbers"
    for name in summary["files"]:
        assert (out / name).stat().st_size > 0, name


@pytest.mark.parametrize("argv, message", [
    (["--workers", "0"], "--workers = 0 breaks '>= 1'"),
    (["--n", "0"], "--n = 0 breaks '>= 1'"),
    (["--seed", "-1"], "--seed = -1 breaks '>= 0'"),
])
def test_trials_cli_bad_input_names_the_argument(tmp_path, capsys, argv, message):
    assert main(["trials", "--out", str(tmp_path), *argv]) == 2
    assert message in capsys.readouterr().err
