"""``drake-slide fcmap``: JSON summary, figures and the infeasible-goal refusal."""

import json

import numpy as np

from drake_slide.app.cli import main


def test_fcmap_command_writes_summary_and_figures(tmp_path, capsys):
    out = tmp_path / "fcmap"
    code = main(["fcmap", "--out", str(out), "--json", "--grid-size", "40"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    for key in ("goal_feasible", "feasible_fraction", "arc_length_on_xi_star_m",
                "peak_sliding_speed_m_per_s", "simulated_final_errors_m"):
        assert key in summary, key
    assert summary["goal_feasible"] and summary["planned"]
    assert 0.1 < summary["feasible_fraction"] < 0.5
    assert np.all(np.array(summary["simulated_final_errors_m"]) < 1e-6)
    for name in ("fcmap.png", "snapshots.png", "trajectories.png", "plan.npz", "summary.json"):
        assert (out / name).stat().st_size > 0, name
    assert not list(out.glob("*.partial*")), "atomic writes leave no temporary files"
    with np.load(out / "plan.npz") as plan:
        assert plan["anchors"].shape == (plan["t"].size, 2, 2)


def test_fcmap_command_refuses_an_infeasible_goal(tmp_path, capsys):
    out = tmp_path / "bad"
    code = main(["fcmap", "--out", str(out), "--json", "--grid-size", "30",
                 "--config-text", "goal: [0.03, 0.12]"])
    assert code == 1
    summary = json.loads(capsys.readouterr().out)
    assert summary["goal_feasible"] is False and summary["planned"] is False
    assert "pull" in summary["goal_reason"]
    assert (out / "fcmap.png").exists() and not (out / "plan.npz").exists()


def test_fcmap_command_reports_bad_configuration(tmp_path, capsys):
    code = main(["fcmap", "--out", str(tmp_path), "--config-text", "table_friction: 0"])
    assert code == 2
    assert "table_friction" in capsys.readouterr().err
