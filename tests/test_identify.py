"""Parameter identification from fingertip trajectories, Sec. 5.7.2 (Table 5.1)."""

import numpy as np
import pytest

from drake_slide.params import SpringGraspParams, dump_params
from planning.spring.identify import (
    COLUMNS,
    PARAMETER_NAMES,
    FingertipTrajectory,
    identify_spring_parameters,
    make_synthetic_trajectory,
    read_trajectory_csv,
    stiffness_scale_sensitivity,
    truth_from_metadata,
    write_trajectory_csv,
)

# Recovered values must lie within this many of their own 1-sigma (from the residual
# Jacobian) of the truth, and within the absolute tolerances below.
SIGMA_FACTOR = 4.0
# Reduced problem: 1000 samples, 0.1 mm fingertip noise; 1-sigma ~ 0.003 (mu), ~1 N/m,
# ~0.3 mm, so these absolute bounds are several sigma wide.
ABSOLUTE_TOLERANCE = {"mu": 0.015, "K": 6.0, "p0": 1.5e-3}


@pytest.fixture(scope="module")
def small_experiment():
    return make_synthetic_trajectory(seed=11, samples=1000, fingertip_noise=1e-4,
                                     hand_noise=4e-5)


def _write(tmp_path, header, rows, name="traj.csv"):
    path = tmp_path / name
    lines = ["# a comment", ",".join(header)] + [",".join(str(v) for v in r) for r in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def _rows(n=12):
    t = np.linspace(0, 1, n)
    return [[ti, 0.0, 0.1 - 0.01 * ti, -0.05, 0.19, 0.05, 0.19] for ti in t]


def test_csv_round_trip(tmp_path, small_experiment):
    path = write_trajectory_csv(tmp_path / "exp.csv", small_experiment)
    again = read_trajectory_csv(path)
    np.testing.assert_allclose(again.t, small_experiment.t, rtol=1e-8, err_msg="t")
    np.testing.assert_allclose(again.hand, small_experiment.hand, rtol=1e-8, atol=1e-12,
                               err_msg="hand")
    np.testing.assert_allclose(again.fingertips, small_experiment.fingertips, rtol=1e-8,
                               atol=1e-12, err_msg="fingertips")
    assert dump_params(truth_from_metadata(again.metadata)) == dump_params(SpringGraspParams())
    assert not list(tmp_path.glob("*.partial")), "atomic write leaves no temporary file"


@pytest.mark.parametrize("missing", ["t", "finger2_y", "hand_x"])
def test_missing_column_is_named(tmp_path, missing):
    header = [c for c in COLUMNS if c != missing]
    rows = [[v for c, v in zip(COLUMNS, r, strict=True) if c != missing] for r in _rows()]
    with pytest.raises(ValueError, match=f"lacks columns \\['{missing}'\\]"):
        read_trajectory_csv(_write(tmp_path, header, rows))


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf"])
def test_non_finite_value_names_column_and_row(tmp_path, bad):
    rows = _rows()
    rows[6][4] = bad  # finger1_y of data row 7
    with pytest.raises(ValueError, match="column 'finger1_y' row 7"):
        read_trajectory_csv(_write(tmp_path, COLUMNS, rows))


def test_non_number_names_column_and_row(tmp_path):
    rows = _rows()
    rows[2][1] = "abc"
    with pytest.raises(ValueError, match="column 'hand_x' row 3 .* not a number"):
        read_trajectory_csv(_write(tmp_path, COLUMNS, rows))


@pytest.mark.parametrize("row, value", [(5, 0.1), (9, 0.8)])
def test_non_increasing_time_names_the_row(tmp_path, row, value):
    rows = _rows()
    rows[row - 1][0] = value  # equal to or before the previous row
    rows[row - 2][0] = max(rows[row - 2][0], value)
    with pytest.raises(ValueError, match=f"column 't' row {row} .* strictly increasing"):
        read_trajectory_csv(_write(tmp_path, COLUMNS, rows))


def test_too_few_rows_and_missing_file(tmp_path):
    with pytest.raises(ValueError, match="data rows"):
        read_trajectory_csv(_write(tmp_path, COLUMNS, _rows(3)))
    with pytest.raises(ValueError, match="does not exist"):
        read_trajectory_csv(tmp_path / "nope.csv")


def test_synthetic_experiment_is_seeded():
    a = make_synthetic_trajectory(seed=5, samples=200)
    b = make_synthetic_trajectory(seed=5, samples=200)
    c = make_synthetic_trajectory(seed=6, samples=200)
    np.testing.assert_array_equal(a.fingertips, b.fingertips, err_msg="same seed, same data")
    assert not np.allclose(a.fingertips, c.fingertips)
    np.testing.assert_allclose(a.hand[-1, 1] - a.hand[0, 1], -0.15, atol=2e-3,
                               err_msg="the hand moves 0.15 m in -y (noise 0.2 mm)")
    assert a.t[-1] == 10.0


def test_stiffness_scale_is_unobservable(small_experiment):
    """Scaling both stiffnesses leaves the stationary-object kinematics unchanged."""
    assert stiffness_scale_sensitivity(small_experiment, factor=1.3) < 1e-12


def test_identification_recovers_known_parameters(small_experiment):
    """From Table 5.1's initial guess to its optimal column (the synthetic truth)."""
    result = identify_spring_parameters(small_experiment, stride=5)
    assert result.success, result.reason
    truth = SpringGraspParams()
    summary = result.summary(truth)
    for name in PARAMETER_NAMES:
        error = summary["identified"][name] - summary["truth_in_gauge"][name]
        sigma = summary["std"][name]
        kind = "mu" if name == "mu" else ("K" if name.startswith("K") else "p0")
        assert abs(error) <= SIGMA_FACTOR * sigma, f"{name}: {error:.3g} > 4 sigma {sigma:.3g}"
        assert abs(error) <= ABSOLUTE_TOLERANCE[kind], f"{name}: error {error:.3g}"
    # The fit reaches the noise floor: mean |r| of Gaussian noise is sigma sqrt(2 / pi).
    np.testing.assert_allclose(result.mean_abs_error, 1e-4 * np.sqrt(2 / np.pi), rtol=0.1,
                               err_msg="residuals at the noise level")
    np.testing.assert_allclose(
        np.diag(result.parameters.stiffness_1).sum(), 250.0, rtol=1e-9,
        err_msg="stiffness gauge K_1x + K_1y = the initial guess's sum")
    assert "initial guess" in result.table(truth)


def test_identification_rejects_bad_settings(small_experiment):
    with pytest.raises(ValueError, match="method"):
        identify_spring_parameters(small_experiment, method="newton")
    with pytest.raises(ValueError, match="diagonal"):
        identify_spring_parameters(
            small_experiment,
            initial_guess=SpringGraspParams(stiffness_1=np.array([[150.0, 5.0], [5.0, 100.0]])))
    with pytest.raises(ValueError, match="mu"):
        SpringGraspParams(mu=0.0)


def test_trajectory_shapes_are_checked():
    with pytest.raises(ValueError, match="shapes"):
        FingertipTrajectory(t=np.zeros(3), hand=np.zeros((3, 2)), fingertips=np.zeros((3, 4)))
