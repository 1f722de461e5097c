"""Hostile input and faults (issue 12): one test per class, each refused before any work.

Classes: unusable output locations and whole output sets; malformed scenario text; runs
without bounds; silently wrong results (identification, plan files, mechanics scale,
CAF); geometry and angles; vision faults (outlier gate, staleness, fault draws).
"""

from __future__ import annotations

import json
import math
import zipfile

import numpy as np
import pytest

from drake_slide.app import cli
from drake_slide.app.outputs import MARKER, OutputSet, check_output_dir, to_json

# --- output locations and output sets -------------------------------------------------


def _run_cli(argv, capsys):
    code = cli.main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _tree(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


@pytest.mark.parametrize("command", [
    ["one-dof"], ["limit-surface"], ["iterate", "--trials", "1", "--iterations", "1"],
    ["fcmap", "--grid-size", "10"], ["soft-catch"], ["trials", "--n", "1"],
    ["regrasp", "--iterations", "1"],
])
@pytest.mark.parametrize("where", ["file", "under_file", "foreign_folder"])
def test_unusable_out_is_refused_before_any_work(tmp_path, capsys, monkeypatch, command,
                                                 where):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a_file").write_text("x")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "thesis.tex").write_text("precious")
    out = {"file": "a_file", "under_file": "a_file/sub", "foreign_folder": "mine"}[where]
    before = _tree(tmp_path)
    code, stdout, err = _run_cli([*command, "--out", out], capsys)
    assert code == 2, (code, err)
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"drake-slide {command[0]}: error: --out"), err
    assert _tree(tmp_path) == before, "something was written"
    assert (tmp_path / "mine" / "thesis.tex").read_text() == "precious"


@pytest.mark.parametrize("argv, option", [
    (["plan", "--out", "{dir}"], "--out"),
    (["plan", "--plot", "{file}"], "--plot"),
    (["identify", "--make-synthetic", "{dir}"], "--make-synthetic"),
])
def test_file_options_are_checked_before_planning(tmp_path, capsys, argv, option):
    (tmp_path / "folder").mkdir()
    (tmp_path / "folder" / "x.txt").write_text("x")
    (tmp_path / "file").write_text("x")
    argv = [a.format(dir=tmp_path / "folder", file=tmp_path / "file") for a in argv]
    before = _tree(tmp_path)
    code, _, err = _run_cli(argv, capsys)
    assert code == 2 and f"error: {option}" in err, err
    assert _tree(tmp_path) == before


class _Boom(RuntimeError):
    pass


@pytest.mark.parametrize("failure", [_Boom, KeyboardInterrupt])
def test_output_set_is_swapped_whole_or_not_at_all(tmp_path, failure):
    target = tmp_path / "deep" / "out"
    with OutputSet(target, command="test") as out:
        out.write_json("summary.json", {"run": 1})
        out.write_text("plan.npz", "first")
    assert sorted(p.name for p in target.iterdir()) == [MARKER, "plan.npz", "summary.json"]
    # A failing second run leaves the first set exactly as it was, and no staging folder.
    with pytest.raises(failure):
        with OutputSet(target, command="test") as out:
            out.write_json("summary.json", {"run": 2})
            raise failure()
    assert json.loads((target / "summary.json").read_text()) == {"run": 1}
    assert (target / "plan.npz").read_text() == "first"
    assert sorted(p.name for p in target.parent.iterdir()) == ["out"], "staging left behind"
    # A successful run that writes fewer files replaces the whole set (no stale plan.npz).
    with OutputSet(target, command="test") as out:
        out.write_json("summary.json", {"run": 3})
    assert sorted(p.name for p in target.iterdir()) == [MARKER, "summary.json"]
    # A failed first run into a new location leaves nothing, not even its parents.
    fresh = tmp_path / "a" / "b" / "c"
    with pytest.raises(_Boom):
        with OutputSet(fresh, command="test"):
            raise _Boom()
    assert not (tmp_path / "a").exists()


@pytest.mark.parametrize("value, expected", [
    ({"a": np.float64(1.5), "b": np.arange(3), "c": np.int64(2)}, {"a": 1.5, "b": [0, 1, 2],
                                                                   "c": 2}),
    ({"nan": math.nan, "inf": [math.inf, -math.inf], "np": np.array([np.nan, 1.0])},
     {"nan": None, "inf": [None, None], "np": [None, 1.0]}),
    ({"t": (1, 2), "bool": np.bool_(True)}, {"t": [1, 2], "bool": True}),
])
def test_one_json_encoder_writes_valid_json(value, expected):
    text = to_json(value)
    assert json.loads(text) == expected
    assert "NaN" not in text and "Infinity" not in text


def test_check_output_dir_refuses_the_current_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / MARKER).write_text("drake-slide test\n")
    with pytest.raises(ValueError, match="not the current folder"):
        check_output_dir(".")


# --- malformed scenario text ----------------------------------------------------------

@pytest.mark.parametrize("text, match", [
    ("{contact: {friction: 0.16}", "scenario_text is not valid YAML at line"),
    ("{contact: 5}", "'contact' = 5 breaks 'a mapping of ContactConfig fields'"),
    ("[1, 2]", "breaks 'a YAML mapping'"),
    ("{contact: {friction: abc}}", "'contact.friction' = 'abc' breaks 'a number'"),
    ("{initial: {elbow: 1.5}}", "'initial.elbow' = 1.5 breaks 'an integer'"),
    ("{controller: {kp: 5}}", "'controller.kp' = 5 breaks 'a list of numbers"),
    ("{vision: {occlusions: 3}}", "'vision.occlusions' = 3 breaks 'a list'"),
    ("{plant_config: {stiction_tolerance: -1}}", "plant_config.stiction_tolerance = -1"),
    ("{contact: {friction: 1e9}}", "contact.friction = 1000000000.0 breaks"),
    ("{contact: {friction: .nan}}", "contact.friction = nan breaks 'finite'"),
    ("{vision: {network_delay_mean: -0.01}}", "vision.network_delay_mean = -0.01 breaks"),
    ("{visualization: {meshcat: 1}}", "'visualization.meshcat' = 1 breaks 'true or false'"),
])
def test_malformed_scenario_text_names_the_field(text, match):
    from hardware_sim.pinch.scenario import load_scenario

    with pytest.raises(ValueError, match=_literal(match)):
        load_scenario(scenario_text=text)


@pytest.mark.parametrize("text, match", [
    ("{throw: 5}", "'throw' = 5 breaks"),
    ("{throw: {release_velocity: [1, 2}", "not valid YAML"),
    ("{simulation_duration: 1e9}", "simulation_duration = 1000000000.0 breaks"),
    ("{plant_config: {penetration_allowance: 0}}", "plant_config.penetration_allowance"),
])
def test_malformed_soft_catch_scenario_text_names_the_field(text, match):
    from hardware_sim.soft_catch.scenario import load_soft_catch_scenario

    with pytest.raises(ValueError, match=_literal(match)):
        load_soft_catch_scenario(scenario_text=text)


def _literal(text: str) -> str:
    import re

    return re.escape(text)


def test_scenario_error_reaches_the_user_as_one_line(capsys):
    code, _, err = _run_cli(["regrasp", "--scenario-text", "{contact: {friction: 0.16}"],
                            capsys)
    assert code == 2
    assert err.strip().count("\n") == 0 and "Traceback" not in err, err
    assert err.startswith("drake-slide regrasp: error: scenario_text is not valid YAML"), err


# --- durations, counts and sizes have upper bounds ------------------------------------

@pytest.mark.parametrize("text, field", [
    ("{executor: {settle_time: 1e9}}", "executor.settle_time"),
    ("{executor: {initial_settle_time: 100}}", "executor.initial_settle_time"),
    ("{simulation_duration: 1e12}", "simulation_duration"),
    ("{vision: {spike_delay_max: 5}}", "vision.spike_delay_max"),
    ("{vision: {occlusions: [{start: 0, end: 1e6}]}}", "vision.occlusions[0].end"),
    ("{filter: {m: 100000, n: 10}}", "filter.m"),
    ("{vision: {dropout_period: 0.1, dropout_duration: 0.2}}", "vision.dropout_duration"),
])
def test_scenario_durations_and_sizes_are_bounded(text, field):
    from hardware_sim.pinch.scenario import load_scenario

    with pytest.raises(ValueError, match=_literal(field)):
        load_scenario(scenario_text=text)


@pytest.mark.parametrize("argv, option", [
    (["limit-surface", "--gammas", "100000"], "--gammas"),
    (["iterate", "--trials", "100000"], "--trials"),
    (["regrasp", "--iterations", "100000"], "--iterations"),
    (["trials", "--n", "100000"], "--n"),
    (["one-dof", "--iterations", "100000000"], "--iterations"),
    (["identify", "--make-synthetic", "{tmp}/x.csv", "--samples", "1000000000"], "--samples"),
])
def test_command_line_counts_are_bounded(tmp_path, capsys, monkeypatch, argv, option):
    monkeypatch.chdir(tmp_path)
    argv = [a.format(tmp=tmp_path) for a in argv]
    code, _, err = _run_cli(argv, capsys)
    assert code == 2 and f"error: {option} = " in err, err
    assert _tree(tmp_path) == [], "something was written"


# --- no silently wrong results --------------------------------------------------------

@pytest.mark.parametrize("noise", ["nan", "-1", "inf"])
def test_synthetic_noise_must_be_finite(tmp_path, capsys, noise):
    code, _, err = _run_cli(["identify", "--make-synthetic", str(tmp_path / "x.csv"),
                             "--noise-mm", noise], capsys)
    assert code == 2 and "--noise-mm" in err, err
    assert not (tmp_path / "x.csv").exists()


@pytest.mark.parametrize("travel", [0.0, 1e-4, 4e-3])
def test_motionless_data_are_not_identifiable(travel):
    from planning.spring.identify import FingertipTrajectory, check_hand_travel

    n = 50
    hand = np.zeros((n, 2))
    hand[:, 1] = -np.linspace(0.0, travel, n)
    trajectory = FingertipTrajectory(t=np.linspace(0, 1, n), hand=hand,
                                     fingertips=np.zeros((n, 2, 2)))
    with pytest.raises(ValueError, match="not identifiable"):
        check_hand_travel(trajectory)


@pytest.mark.parametrize("kind", ["folder", "binary", "missing"])
def test_trajectory_file_errors_name_the_file(tmp_path, kind):
    from planning.spring.identify import read_trajectory_csv

    path = tmp_path / "data.csv"
    if kind == "folder":
        path.mkdir()
    elif kind == "binary":
        path.write_bytes(bytes(range(256)) * 4)
    match = {"folder": "is a folder", "binary": "is not a text CSV", "missing": "does not exist"}
    with pytest.raises(ValueError, match=match[kind]) as info:
        read_trajectory_csv(path)
    assert str(path) in str(info.value)


def _plan_arrays(n: int = 40) -> dict:
    """A well-formed plan file's arrays (no planner involved)."""
    from drake_slide.params import PinchGraspParams, dump_params

    phase_times = np.array([0.6, 0.3, 1.3])
    t = np.linspace(0.0, phase_times.sum(), n)
    s = t / t[-1]
    r = np.column_stack([-0.011 * (1 - s), -0.022 * (1 - s), np.radians(164 + 16 * s)])
    ramp = np.column_stack([0.9 + 0.01 * s, 0.01 * s, -0.8 + 0.1 * s])
    arrays = {"t": t, "phase_times": phase_times, "r_f_B": r, "q_object": ramp,
              "q_hand": ramp + 0.01, "joint_q": ramp - 0.5, "r_init": r[0], "r_goal": r[-1],
              "params_yaml": np.array(dump_params(PinchGraspParams()))}
    for key in ("r_f_B", "q_object", "q_hand", "joint_q"):
        arrays[key + "_dot"] = np.gradient(arrays[key], t, axis=0)
    return arrays


def _corrupt(arrays, kind):
    arrays = dict(arrays)
    if kind == "nan_knot":
        arrays["q_hand"] = arrays["q_hand"].copy()
        arrays["q_hand"][5, 1] = np.nan
    elif kind == "decreasing_t":
        arrays["t"] = arrays["t"].copy()
        arrays["t"][10] = arrays["t"][9]
    elif kind == "phase_times":
        arrays["phase_times"] = np.array([5.0, -1.0, 0.1])
    elif kind == "shape":
        arrays["joint_q"] = arrays["joint_q"][:, :2]
    elif kind == "r_init":
        arrays["r_init"] = arrays["r_init"] + np.array([0.01, 0.0, 0.0])
    return arrays


@pytest.mark.parametrize("kind, match", [
    ("nan_knot", "'q_hand' breaks 'all entries finite'"),
    ("decreasing_t", "'t' breaks 'strictly increasing' at knot 10"),
    ("phase_times", "phase_times = [5.0, -1.0, 0.1] breaks"),
    ("shape", "'joint_q' has shape (40, 2), expected (40, 3)"),
    ("r_init", "r_init = "),
    ("truncated", "is not a readable .npz plan"),
    ("text", "is not a readable .npz plan"),
])
def test_plan_files_are_validated_on_load_with_the_path(tmp_path, kind, match):
    from planning.pinch.plan import load_plan

    path = tmp_path / f"{kind}.npz"
    good = tmp_path / "good.npz"
    np.savez(good, **_plan_arrays())
    load_plan(good)  # the well-formed file loads
    if kind == "truncated":
        path.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    elif kind == "text":
        path.write_text("not a zip file\n")
    else:
        np.savez(path, **_corrupt(_plan_arrays(), kind))
    with pytest.raises(ValueError, match=_literal(match)) as info:
        load_plan(path)
    assert str(path) in str(info.value), info.value
    assert not zipfile.is_zipfile(path) or kind not in ("truncated", "text")


@pytest.mark.parametrize("scale", [1e-12, 1e-6, 1.0, 1e6, 1e12])
def test_check_spd_is_relative_to_the_matrix_scale(scale):
    from drake_slide.checks import check_spd

    check_spd("A", scale * np.diag([1.0, 2.0, 3.0]))  # valid at every scale
    with pytest.raises(ValueError, match="positive definite"):
        check_spd("A", scale * np.diag([1.0, 2.0, 1e-12]))


@pytest.mark.parametrize("scale", [1e-200, 1e-30, 1e30, 1e200])
def test_limit_surface_wrench_is_scale_safe(scale):
    from drake_slide.limit_surface import limit_surface_wrench

    A = np.diag([1 / 0.08**2, 1 / 0.08**2, 1 / (0.63 * 0.0254 * 0.08) ** 2])
    v = np.array([[0.1, -0.2, 3.0], [1.0, 0.0, 0.0]])
    np.testing.assert_allclose(limit_surface_wrench(A, scale * v), limit_surface_wrench(A, v),
                               rtol=1e-12, err_msg=f"velocity scale {scale:g}")


@pytest.mark.filterwarnings("ignore:overflow:RuntimeWarning")
@pytest.mark.parametrize("size", [1e308, 1.7e308])
def test_caf_flags_non_finite_predictions_stale(size):
    from drake_slide.caf import ConstantAccelerationFilter

    caf = ConstantAccelerationFilter(n=3, max_age=1.0)
    for k in range(3):  # finite samples whose least-squares sums overflow
        caf.add(0.01 * k, [size * (1 - 0.2 * k), 0, 0, 0, 0, 0])
    prediction = caf.predict(0.021)
    assert not np.all(np.isfinite(prediction.pose))
    assert prediction.stale, prediction


# --- geometry and angles --------------------------------------------------------------

@pytest.mark.parametrize("x, y, ok", [
    (-0.011, -0.022, True),  # the thesis' r_init: 1.7 % of the pad off the plate
    (0.0, 0.0, True),
    (0.05, 0.0, False),  # a quarter of the pad off the 0.12 m side
    (0.0, 0.035, False),
    (0.04, 0.03, False),
])
def test_pad_must_lie_on_the_plate(x, y, ok):
    from drake_slide.params import PinchGraspParams
    from drake_slide.pinch import check_pad_on_plate, pad_area_off_plate

    params = PinchGraspParams()
    off = pad_area_off_plate(x, y, params.patch_radius, params.object_size)
    # Independent estimate: the share of a fine grid over the disk outside the plate.
    g = np.linspace(-1, 1, 801)
    gx, gy = np.meshgrid(g, g)
    inside = gx**2 + gy**2 <= 1
    px, py = x + params.patch_radius * gx[inside], y + params.patch_radius * gy[inside]
    lx, ly = 0.5 * params.object_size
    grid_off = float(np.mean((np.abs(px) > lx) | (np.abs(py) > ly)))
    assert off == pytest.approx(grid_off, abs=0.01) or off >= grid_off  # an upper bound
    if ok:
        check_pad_on_plate("r", x, y, params.patch_radius, params.object_size)
    else:
        with pytest.raises(ValueError, match="of the 25.4 mm pad off the"):
            check_pad_on_plate("r", x, y, params.patch_radius, params.object_size)


@pytest.mark.parametrize("goal_deg, wrapped_deg", [(540.0, 180.0), (-180.0, 180.0),
                                                   (170.0 - 360.0, 170.0)])
def test_goal_angle_is_taken_nearest_the_start(goal_deg, wrapped_deg):
    from drake_slide.params import PinchGraspParams
    from planning.pinch.arm3r import Arm3R
    from planning.pinch.regrasp_program import PlannerConfig, RegraspProblem

    goal = np.array([0.0, 0.0, math.radians(goal_deg)])
    problem = RegraspProblem(np.array([-0.011, -0.022, math.radians(164.0)]), goal,
                             params=PinchGraspParams(), arm=Arm3R(), config=PlannerConfig())
    assert math.degrees(problem.r_goal[2]) == pytest.approx(wrapped_deg, abs=1e-9)
    assert goal[2] == math.radians(goal_deg), "the caller's array was changed"


@pytest.mark.parametrize("argv, match", [
    (["plan", "--goal", "0", "0", "540"], "--goal theta = 540 deg breaks"),
    (["plan", "--goal", "0", "0.03", "180"], "of the 25.4 mm pad off the"),
    (["plan", "--init", "3", "0", "164"], "--init x = 3 m breaks"),
    (["plan", "--mu", "1e6"], "--mu = 1000000.0 breaks"),
])
def test_plan_refuses_nonsense_poses_before_solving(capsys, argv, match):
    code, _, err = _run_cli(argv, capsys)
    assert code == 2 and match in err, err


def test_radians_looking_angles_warn_in_the_scenario_yaml():
    from hardware_sim.pinch.scenario import load_scenario

    with pytest.warns(UserWarning, match="initial.grasp.theta_deg = 3.1 deg looks like radians"):
        load_scenario(scenario_text="{initial: {grasp: {theta_deg: 3.1}}}")
    with pytest.raises(ValueError, match="initial.grasp.theta_deg = 720"):
        load_scenario(scenario_text="{initial: {grasp: {theta_deg: 720}}}")


# --- vision faults --------------------------------------------------------------------

def _frame(index, t, x):
    from hardware_sim.common.vision import MocapFrame

    return MocapFrame(index, t, t + 1e-4, [[x, 0.0, 0.0, 0.0, 0.0, 0.0]])


def _run_estimator(positions, *, gate: float, feed_until: float | None = None):
    """The real CafEstimator in a diagram, fed one frame per 2 ms tick at the given
    positions (a stationary body with jumps); returns (estimates per tick, rejected)."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder

    from hardware_sim.common.vision import ESTIMATE_LAYOUT, CafEstimator
    from hardware_sim.pinch.scenario import FilterConfig

    builder = DiagramBuilder()
    estimator = builder.AddSystem(CafEstimator(
        body_names=["object"], config=FilterConfig(outlier_gate=gate)))
    builder.ExportInput(estimator.frames_input, "frames")
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    rows = []
    for k, x in enumerate(positions):
        t = 0.002 * k
        frames = () if feed_until is not None and t > feed_until else (_frame(k, t, x),)
        diagram.get_input_port(0).FixValue(context, frames)
        simulator.AdvanceTo(t + 0.0021)
        est = estimator.GetOutputPort("object.estimate").Eval(
            estimator.GetMyContextFromRoot(context))
        rows.append((est[ESTIMATE_LAYOUT["pose"]][0], est[ESTIMATE_LAYOUT["stale"]]))
    rejected = estimator.rejected_samples(estimator.GetMyContextFromRoot(context))["object"]
    return np.array(rows), rejected


@pytest.mark.parametrize("jump_at", [30, 55])
def test_estimator_gate_rejects_a_5_cm_outlier(jump_at):
    positions = np.full(80, 0.1)
    positions[jump_at] += 0.05
    gated, rejected = _run_estimator(positions, gate=0.02)
    ungated, _ = _run_estimator(positions, gate=0.0)
    assert rejected == 1
    np.testing.assert_allclose(gated[20:, 0], 0.1, atol=1e-9,
                               err_msg="the gated estimate moved with the outlier")
    assert np.max(np.abs(ungated[jump_at:, 0] - 0.1)) > 0.01, "the outlier had no effect"


def test_estimator_accepts_a_real_jump_after_the_rejection_limit():
    positions = np.full(80, 0.1)
    positions[40:] += 0.05  # the body really moved: a step
    gated, rejected = _run_estimator(positions, gate=0.02)
    assert rejected == 3  # outlier_max_rejections, then the step is taken as real
    assert abs(gated[-1, 0] - 0.15) < 1e-3, gated[-1]


@pytest.mark.parametrize("gap", [0.05, 0.2])
def test_estimator_flags_stale_during_a_dropout(gap):
    positions = np.full(int((0.1 + gap) / 0.002) + 1, 0.1)
    rows, _ = _run_estimator(positions, gate=0.0, feed_until=0.1)
    times = 0.002 * (np.arange(len(rows)) + 1)  # row k: the estimate of the tick at 2(k+1) ms
    stale = rows[:, 1] > 0.5
    # FilterConfig.max_age = 50 ms after the newest sample (received at 0.1 s + 0.1 ms).
    expected = times > 0.1 + 1e-4 + 0.05 + 1e-9
    np.testing.assert_array_equal(stale[10:], expected[10:], err_msg="stale flag")


def test_fault_draws_leave_the_fault_free_draws_unchanged():
    import dataclasses

    from hardware_sim.common.vision import DelayModel
    from hardware_sim.pinch.scenario import VisionConfig, load_scenario

    clean = DelayModel(VisionConfig(), seed=5, n_bodies=2)
    faulty_config = dataclasses.replace(VisionConfig(), outlier_probability=0.01)
    faulty = DelayModel(faulty_config, seed=5, n_bodies=2)
    frames = range(0, 9000, 7)
    assert [clean.delay(k) for k in frames] == [faulty.delay(k) for k in frames]
    np.testing.assert_array_equal(clean.noise(4100), faulty.noise(4100))
    jumps = [faulty.outlier(k) for k in range(20000)]
    hits = [j for j in jumps if j is not None]
    # 20000 frames x 2 bodies x 1 %: 400 expected; 5 sigma = 100.
    assert 300 < sum(int(np.any(j != 0, axis=1).sum()) for j in hits) < 500
    sizes = np.linalg.norm(np.concatenate(hits), axis=1)
    np.testing.assert_allclose(sizes[sizes > 0], 0.05, rtol=1e-12, err_msg="jump size")
    assert clean.outlier(3) is None
    for name in ("VisionDropout50ms", "VisionDropout200ms", "VisionOutliers",
                 "VisionDelaySpikes"):
        load_scenario(scenario_name=name)  # the fault family loads and validates


def test_debug_keeps_the_traceback(tmp_path, monkeypatch):
    monkeypatch.setenv("DRAKE_SLIDE_DEBUG", "1")
    with pytest.raises(ValueError, match="--gammas"):
        cli.main(["limit-surface", "--gammas", "1", "--out", str(tmp_path / "out")])
    assert list(tmp_path.iterdir()) == []


def test_solver_printouts_never_reach_stdout():
    """C-level writes to fd 1 (SNOPT's printout) go to stderr while a command runs."""
    import subprocess
    import sys

    code = ("import os\nfrom drake_slide.app.cli import _StdoutToStderr\n"
            "with _StdoutToStderr():\n"
            "    os.write(1, b' SNOPT  EXIT   0 -- finished successfully\\n')\n"
            "    print('{\"ok\": 1}')\n"
            "print('after')\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == ['{"ok": 1}', "after"], proc.stdout
    assert "SNOPT  EXIT" in proc.stderr


def test_ctrl_c_gives_one_line_and_no_partial_output(tmp_path, capsys, monkeypatch):
    """Ctrl-C in the middle of the work (injected where the figures are drawn)."""
    from drake_slide.app.commands import one_dof

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(one_dof, "write_outputs", interrupted)
    out = tmp_path / "deep" / "out"
    code, _, err = _run_cli(["one-dof", "--out", str(out)], capsys)
    assert code == 130
    assert err.strip() == "drake-slide one-dof: error: interrupted (Ctrl-C); no output written"
    assert list(tmp_path.iterdir()) == [], "partial output left behind"


def test_loop_refuses_to_replan_from_stale_data():
    """An executor that cannot measure (stale vision) stops the loop with the reason."""
    from planning.pinch.iterate import AnalyticExecutor, MeasurementUnavailable, iterate_regrasp
    from planning.pinch.problems import THESIS_GOAL, THESIS_INIT

    class StaleVision(AnalyticExecutor):
        def measure_relative_pose(self):
            raise MeasurementUnavailable("vision is stale: the newest sample is 0.300 s old")

    report = iterate_regrasp(StaleVision(THESIS_INIT), THESIS_GOAL, iterations=3)
    assert report.records == []
    assert report.stopped_because.startswith(
        "no fresh measurement before iteration 0, not replanning from stale data"), \
        report.stopped_because
    assert "0.300 s old" in report.stopped_because
