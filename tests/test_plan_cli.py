"""``drake-slide plan`` and ``drake-slide iterate``: JSON output, files, bad input."""

import json
import math

import numpy as np
import pytest

from drake_slide.app.cli import main
from drake_slide.app.commands.iterate import trial_seed, trial_starts
from drake_slide.app.commands.plan import THESIS_PHASE_TIMES, pose_from_cli
from planning.pinch.plan import load_plan
from planning.pinch.problems import THESIS_INIT

PLAN_KEYS = ("success", "reason", "phase_times_s", "thesis_phase_times_s", "solve_time_s",
             "utilisation", "validated_final_error_mm_mm_deg", "residuals",
             "failed_constraints")
PLAN_FIGURES = ("fig4_10_motion.png", "fig4_11_trajectories.png", "fig4_12_joints.png")
ITERATE_FIGURES = ("fig4_15_trial0.png", "fig4_17_repeatability.png",
                   "fig4_18_planning_time.png")


def test_plan_json_files_and_figures(tmp_path, capsys):
    out = tmp_path / "nested" / "plan.npz"
    figures = tmp_path / "figures"
    code = main(["plan", "--json", "--out", str(out), "--plot", str(figures)])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0, summary["reason"]
    for key in PLAN_KEYS:
        assert key in summary, key
    assert summary["success"] and summary["validated"]
    assert summary["solver"] == "snopt" and summary["planning_mu"] == 0.16
    assert summary["thesis_phase_times_s"] == list(THESIS_PHASE_TIMES)
    assert len(summary["phase_times_s"]) == 3 and min(summary["phase_times_s"]) > 0
    err = summary["validated_final_error_mm_mm_deg"]
    assert math.hypot(err[0], err[1]) <= 0.5 and abs(err[2]) <= 0.5
    assert 0 < summary["utilisation"] <= summary["utilisation_limit"]
    assert summary["failed_constraints"] == []
    np.testing.assert_allclose(summary["r_init_m_m_deg"], [-0.011, -0.022, 164.0],
                               err_msg="defaults are the thesis example, in m and deg")
    plan = load_plan(out)
    np.testing.assert_allclose(plan.phase_times, summary["phase_times_s"], rtol=0, atol=0)
    for name in PLAN_FIGURES:
        assert (figures / name).stat().st_size > 10_000, name
    assert not list(tmp_path.rglob("*partial*")), "atomic writes leave no temporary files"


def test_plan_human_report(capsys):
    assert main(["plan"]) == 0
    text = capsys.readouterr().out
    assert "success: True" in text
    assert "thesis: 0.64 / 0.29 / 1.33 s" in text
    assert "validated final error" in text and "mm" in text and "deg" in text


@pytest.mark.parametrize(
    "argv, match",
    [
        pytest.param(["--goal", "0.05", "0", "180"], "gamma_max", id="beyond-gamma-max"),
        pytest.param(["--init", "0", "0", "180", "--goal", "0", "0", "180"],
                     "already at the goal", id="init-equals-goal"),
        pytest.param(["--goal", "nan", "0", "180"], "finite", id="nan"),
        pytest.param(["--mu", "-0.1"], "--mu", id="negative-mu"),
    ],
)
def test_plan_bad_input_exits_2_with_the_reason(argv, match, capsys):
    assert main(["plan", *argv]) == 2
    assert match in capsys.readouterr().err


def test_plan_unknown_solver_lists_the_choices(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["plan", "--solver", "fmincon"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "fmincon" in err and "snopt" in err and "ipopt" in err and "slsqp" in err


def test_plan_warns_about_radian_looking_angles(capsys):
    with pytest.warns(UserWarning, match="looks like radians"):
        code = main(["plan", "--init", "0", "0", "3.1", "--goal", "0", "0", "3.1"])
    assert code == 2  # then refused: the grasp is already at the goal


def test_pose_from_cli_converts_degrees():
    np.testing.assert_allclose(pose_from_cli("init", [-0.011, -0.022, 164.0]), THESIS_INIT,
                               rtol=0, atol=1e-15, err_msg="[m, m, deg] -> [m, m, rad]")


def test_iterate_json_summary_and_figures(tmp_path, capsys):
    out = tmp_path / "iterate"
    code = main(["iterate", "--trials", "1", "--iterations", "1", "--out", str(out),
                 "--json"])
    printed = json.loads(capsys.readouterr().out)
    assert code == 0, printed["trial_results"][0]["stopped_because"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["trials"] == 1 and summary["iterations"] == 1
    assert summary["true_mu"] == 0.17 and summary["planning_mu"] == 0.16
    trial = summary["trial_results"][0]
    np.testing.assert_allclose(trial["r_init_m_m_deg"], [-0.011, -0.022, 164.0],
                               err_msg="trial 0 starts at the thesis r_init")
    assert trial["executor_seed"] == trial_seed(0, 0)
    row = summary["per_iteration"][0]
    assert row["plans_found"] == 1 and row["planning_time_s"]["count"] == 1
    assert row["position_error_after_mm"]["mean"] < 1e3 * math.hypot(0.011, 0.022)
    for name in ITERATE_FIGURES:
        assert (out / name).stat().st_size > 10_000, name
    assert not list(out.glob("*partial*"))


@pytest.mark.parametrize("argv, match", [
    (["--trials", "0"], "--trials"),
    (["--iterations", "0"], "--iterations"),
    (["--true-mu", "0"], "--true-mu"),
])
def test_iterate_bad_arguments_exit_2(argv, match, tmp_path, capsys):
    assert main(["iterate", *argv, "--out", str(tmp_path)]) == 2
    assert match in capsys.readouterr().err


def test_trial_starts_are_seeded():
    a, b = trial_starts(4, seed=5), trial_starts(4, seed=5)
    np.testing.assert_array_equal(np.array(a), np.array(b))
    np.testing.assert_array_equal(a[0], THESIS_INIT)
    assert trial_seed(0, 1) != trial_seed(1, 0)


def test_plan_reports_a_re_timed_slide(capsys):
    # Held-out feasible problem 5 of seed 1 (tests/test_slide_warp.py): planned with the
    # translation leading the rotation by 0.2 (PlannerConfig.slide_leads).
    argv = ["plan", "--init", "-0.017929162", "0.005561152", "132.1969",
            "--goal", "0.025466174", "-0.006690166", "185.4473"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "success: True" in text
    assert "the translation ahead of the rotation by 0.20 of the regrasp" in text
    assert "detoured," not in text


def test_slide_lead_is_only_a_bulge_along_the_regrasp():
    from types import SimpleNamespace

    from planning.pinch.plan import slide_lead

    r_init, r_goal = np.array([0.0, 0.0, 3.0]), np.array([0.01, -0.004, 3.2])
    along = SimpleNamespace(r_init=r_init, r_goal=r_goal, slide_bulge=np.array([-0.002, 0.0008]))
    assert slide_lead(along) == pytest.approx(-0.2, abs=1e-12)
    across = SimpleNamespace(r_init=r_init, r_goal=r_goal, slide_bulge=np.array([0.004, 0.01]))
    assert slide_lead(across) is None
    straight = SimpleNamespace(r_init=r_init, r_goal=r_goal, slide_bulge=np.zeros(2))
    assert slide_lead(straight) is None
