"""Tests of the Monte-Carlo sweeps (hardware_sim/pinch/sweep.py, drake-slide sweep)."""

import json

import pytest

from drake_slide.app.cli import main
from hardware_sim.pinch.sweep import (
    Sweep,
    append_rows,
    grid_cells,
    parse_fields,
    random_cells,
    read_table,
    table_columns,
    trial_row,
    write_table,
)
from hardware_sim.pinch.trials import trial_start

FAST = "{executor: {approach_max_velocity: 2.0, approach_max_acceleration: 6.0}}"


def test_grid_is_every_combination_first_field_slowest():
    cells = grid_cells(parse_fields("{contact.friction: [0.15, 0.19], "
                                    "vision.position_noise_std: [0.0, 0.001, 0.002]}"))
    assert len(cells) == 6
    assert cells[0] == {"contact.friction": 0.15, "vision.position_noise_std": 0.0}
    assert cells[3] == {"contact.friction": 0.19, "vision.position_noise_std": 0.0}
    assert grid_cells({}) == [{}], "no fields: one cell, the base scenario"


def test_random_cells_are_seeded_and_inside_the_ranges():
    fields = parse_fields("{contact.friction: {low: 0.13, high: 0.21}, "
                          "trial.grasp_angle_spread_deg: [1.0, 3.0]}")
    cells = random_cells(fields, samples=20, seed=4)
    assert cells == random_cells(fields, samples=20, seed=4)
    assert cells != random_cells(fields, samples=20, seed=5)
    assert all(0.13 <= c["contact.friction"] <= 0.21 for c in cells)
    assert {c["trial.grasp_angle_spread_deg"] for c in cells} == {1.0, 3.0}


def test_the_ith_start_does_not_depend_on_the_set_size():
    from planning.pinch.problems import trial_initial_grasps

    starts = trial_initial_grasps(5, seed=7)
    for i in (0, 4):
        assert list(trial_start(i, seed=7)) == list(starts[i]), f"trial {i}"


def test_cells_reach_the_trials_as_scenario_text_and_spreads():
    sweep = Sweep(n=2, iterations=1, scenario_text=FAST,
                  cells=[{"contact.friction": 0.19, "trial.grasp_position_spread": 0.001}])
    sweep.validate()
    planned = sweep.planned()
    assert [p[2].kwargs["index"] for p in planned] == [0, 1]
    kwargs = planned[0][2].kwargs
    assert kwargs["position_spread"] == 0.001 and kwargs["angle_spread_deg"] == 3.0
    from hardware_sim.pinch.scenario import load_scenario

    scenario = load_scenario(scenario_text=kwargs["scenario_text"])
    assert scenario.contact.friction == 0.19
    assert scenario.executor.approach_max_velocity == 2.0, "the base override was lost"
    ids = {p[2].key for p in planned}
    assert len(ids) == 2
    other = Sweep(n=2, iterations=1, scenario_text=FAST, cells=[{"contact.friction": 0.17}])
    assert not ids & {p[2].key for p in other.planned()}, "different inputs, same task id"


@pytest.mark.parametrize("fields, message", [
    ("{contact.frictio: [0.1]}", "sweep field 'contact.frictio' = 0.1: scenario key "
                                 "'contact.frictio' is not a field of ContactConfig"),
    ("{contact.friction: [0.17, -0.2]}", "sweep field 'contact.friction' = -0.2: "
                                         "contact.friction = -0.2 breaks"),
    ("{vision.spike_probability: [1.5]}", "sweep field 'vision.spike_probability' = 1.5"),
    ("{initial.grasp.x: [0.0]}", "each trial sets 'initial.grasp' itself"),
    ("{random_seed: [1, 2]}", "each trial sets 'random_seed' itself"),
    ("{trial.grasp_angle_spread_deg: [50]}", "breaks 'a number in [0, 30] deg'"),
    ("{trial.spread: [1]}", "'trial.spread' is not a trial field"),
    ("{contact.friction: 0.1}", "breaks 'a non-empty list of values'"),
])
def test_bad_fields_are_refused_before_any_trial(tmp_path, capsys, fields, message):
    out = tmp_path / "sweep"
    assert main(["sweep", "--fields", fields, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert not out.exists(), "a refused sweep must not start"


def _trial(index, final):
    return {"trial": index, "random_seed": index, "r_init_mm_mm_deg": [-10.0, -22.0, 164.0],
            "completed": True, "within_few_mm_few_deg": abs(final[0]) <= 5,
            "failure": None, "iterations": [{
                "iteration": 0, "error_before_mm_mm_deg": [-10.0, -22.0, -16.0],
                "error_after_mm_mm_deg": final, "plan_success": True,
                "planning_time_s": 1.5, "sim_time_s": 1.7}],
            "final_error_true_mm_mm_deg": final, "wall_time_s": 30.0, "cpu_time_s": 10.0}


def test_table_round_trip_drops_a_row_cut_by_an_interrupt(tmp_path):
    sweep = Sweep(n=2, iterations=1, cells=[{"contact.friction": 0.17}])
    planned = sweep.planned()
    rows = [trial_row(planned[0], _trial(0, [1.0, -2.0, 0.5])),
            trial_row(planned[1], _trial(1, [7.0, 0.0, 0.0]))]
    columns = table_columns(sweep.fields, 1)
    path = tmp_path / "results.csv"
    append_rows(path, rows[:1], columns)
    append_rows(path, rows[1:], columns)
    with path.open("a") as f:
        f.write(rows[0]["task_id"] + ",0,1,0")  # a row cut short
    back = read_table(path)
    assert [r["task_id"] for r in back] == [r["task_id"] for r in rows]
    append_rows(path, rows[1:], columns)  # the next row after the cut starts a new line
    assert [r["task_id"] for r in read_table(path)] == [r["task_id"] for r in rows + rows[1:]]
    path.write_text("".join(path.read_text().splitlines(keepends=True)[:3]))
    for ours, theirs in zip(back, rows, strict=True):
        for key in columns:
            assert ours[key] == theirs[key], key
    assert [r["success"] for r in back] == [True, False]
    files = write_table(path, back, columns)
    assert read_table(path) == back
    if len(files) == 2:
        import pyarrow.parquet

        table = pyarrow.parquet.read_table(files[1])
        assert table.column("final_x_mm").to_pylist() == [1.0, 7.0]


@pytest.mark.slow
def test_interrupted_sweep_resumes_without_repeating_finished_trials(tmp_path, capsys):
    out = tmp_path / "sweep"
    argv = ["sweep", "--fields", "{contact.friction: [0.17, 0.19]}", "--n", "1",
            "--iterations", "1", "--scenario-text", FAST, "--workers", "2",
            "--out", str(out), "--json"]
    assert main(argv) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["trials_run_now"] == 2
    table = out / "results.csv"
    rows = read_table(table)
    assert [r["contact.friction"] for r in rows] == [0.17, 0.19]
    # An interrupt: the second trial's row never made it, the last line is cut short.
    lines = table.read_text().splitlines()
    table.write_text("\n".join(lines[:2]) + "\n" + lines[2][:40])
    assert main(argv) == 0
    second = json.loads(capsys.readouterr().out)
    assert (second["trials_run_now"], second["trials_resumed"]) == (1, 1)
    again = read_table(table)
    assert len(again) == 2
    for ours, theirs in zip(again, rows, strict=True):
        for key in ("task_id", "final_x_mm", "final_y_mm", "final_theta_deg", "success"):
            assert ours[key] == theirs[key], f"{key}: the rerun changed the numbers"
    assert ours["wall_time_s"] != theirs["wall_time_s"], "the second trial did not rerun"
    cells = second["statistics"]["cells"]
    assert [c["trials"] for c in cells] == [1, 1]
    for name in second["files"]:
        assert (out / name).stat().st_size > 0, name


def test_unreachable_scheduler_is_a_one_line_error(tmp_path, capsys):
    pytest.importorskip("distributed")
    code = main(["sweep", "--fields", "{contact.friction: [0.17]}", "--n", "1",
                 "--engine", "dask", "--scheduler", "tcp://127.0.0.1:9",
                 "--out", str(tmp_path / "sweep")])
    assert code == 2
    lines = [line for line in capsys.readouterr().err.splitlines()
             if line.startswith("drake-slide sweep: error")]
    assert lines == ["drake-slide sweep: error: scheduler = 'tcp://127.0.0.1:9': no Dask "
                     "scheduler answered within 5 s " + lines[0].split(" 5 s ", 1)[1]], lines
