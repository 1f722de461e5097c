"""Saving and loading dynamic regrasp plans (.npz, the keys of shared/DESIGN.md)."""

import numpy as np
import pytest

from drake_slide.params import ArmLimits, PinchGraspParams, dump_params, load_params
from planning.pinch.plan import DynamicRegraspPlan, load_plan
from planning.pinch.problems import THESIS_GOAL, THESIS_INIT
from planning.pinch.regrasp_program import plan_dynamic_regrasp
from planning.pinch.validation import GOAL_TOLERANCE, validate_plan

TRAJECTORIES = ("q_object", "q_hand", "r_f_B", "joint_q")
# shared/DESIGN.md: t (N,), q_object, q_hand, r_f_B, joint_q (N, 3), phase_times (3,),
# params_yaml.
DESIGN_KEYS = {"t": 1, "q_object": 2, "q_hand": 2, "r_f_B": 2, "joint_q": 2,
               "phase_times": 1, "params_yaml": 0}
# The last knot is evaluated through the last segment's polynomial (a0 + a1 h + ...),
# which rounds: one or two ulps of values of order 10.
LAST_KNOT_ATOL = 1e-14


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    plan = plan_dynamic_regrasp(THESIS_INIT, THESIS_GOAL)
    assert plan.success, plan.reason
    path = tmp_path_factory.mktemp("plan") / "thesis.npz"
    plan.save(path)
    return plan, path


def _knots(traj, t, derivative=0):
    traj = traj if derivative == 0 else traj.derivative(derivative)
    return np.asarray(traj.vector_values(t)).T


def test_npz_has_the_design_keys(saved):
    plan, path = saved
    with np.load(path, allow_pickle=False) as data:
        for key, ndim in DESIGN_KEYS.items():
            assert key in data.files, key
            assert data[key].ndim == ndim, (key, data[key].shape)
        n = data["t"].size
        for key in TRAJECTORIES:
            assert data[key].shape == (n, 3), key
        np.testing.assert_array_equal(data["phase_times"], plan.phase_times,
                                      err_msg="phase_times")
        params = load_params(PinchGraspParams, data=str(data["params_yaml"]))
        assert params.mu == plan.params.mu
        assert np.all(np.diff(data["t"]) > 0) and data["t"][0] == 0.0
        assert data["t"][-1] == pytest.approx(plan.total_time, abs=1e-12)
    assert not list(path.parent.glob("*partial*")), "temporary file left behind"


@pytest.mark.parametrize("derivative", [0, 1])
@pytest.mark.parametrize("name", TRAJECTORIES)
def test_round_trip_is_exact_at_the_knots(saved, name, derivative):
    plan, path = saved
    loaded = load_plan(path)
    t = plan.sample_times()
    np.testing.assert_array_equal(loaded.sample_times(), t, err_msg="knot times")
    original = _knots(getattr(plan, name), t, derivative)
    again = _knots(getattr(loaded, name), t, derivative)
    np.testing.assert_array_equal(again[:-1], original[:-1],
                                  err_msg=f"{name} derivative {derivative} at the knots")
    np.testing.assert_allclose(again[-1], original[-1], rtol=0, atol=LAST_KNOT_ATOL,
                               err_msg=f"{name} derivative {derivative} at the last knot")


def test_loaded_plan_keeps_its_data_and_still_validates(saved):
    plan, path = saved
    loaded = load_plan(path)
    assert loaded.success
    np.testing.assert_array_equal(loaded.phase_times, plan.phase_times)
    np.testing.assert_array_equal(loaded.r_init, plan.r_init)
    np.testing.assert_array_equal(loaded.r_goal, plan.r_goal)
    np.testing.assert_array_equal(loaded.decision_variables, plan.decision_variables)
    assert dump_params(loaded.params) == dump_params(plan.params), "params_yaml round trip"
    np.testing.assert_array_equal(loaded.limits.velocity_max, plan.limits.velocity_max)
    assert loaded.solver == "snopt"
    # Without the problem, validation checks the joint limits on the saved spline.
    check = validate_plan(loaded)
    assert check.valid, check.failures
    assert np.hypot(*check.final_error[:2]) <= GOAL_TOLERANCE[0]


def test_a_failed_plan_cannot_be_saved(tmp_path):
    failed = DynamicRegraspPlan(
        success=False, reason="snopt did not find a feasible plan", r_init=THESIS_INIT,
        r_goal=THESIS_GOAL, phase_times=np.zeros(3), q_object=None, q_hand=None, r_f_B=None,
        joint_q=None, params=PinchGraspParams(), limits=ArmLimits(),
    )
    with pytest.raises(ValueError, match="plan.success = False"):
        failed.save(tmp_path / "failed.npz")
    assert not list(tmp_path.iterdir()), "nothing written for a failed plan"


def test_loading_a_file_without_the_required_keys_names_them(tmp_path):
    path = tmp_path / "partial_keys.npz"
    np.savez(path, t=np.linspace(0, 1, 5), q_object=np.zeros((5, 3)))
    with pytest.raises(ValueError, match="lacks keys"):
        load_plan(path)
