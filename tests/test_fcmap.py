"""FCmap (5.40-5.41), most robust curve, robust path (5.42) and the simulated S -> G regrasp."""

import numpy as np
import pytest

from drake_slide.object_mechanics import in_wrench_cone_by_enumeration
from drake_slide.params import SpringGraspParams, dump_params, load_params
from drake_slide.spring_contact import cone_residual
from planning.spring import regrasp as spring_regrasp
from planning.spring.fcmap import (
    ForceBalanceLP,
    SpringRegraspConfig,
    check_goal_feasible,
    compute_fcmap,
    external_wrench_basis,
    grasp_feasibility,
    initial_hand_position,
    linprog_force_balance,
    most_robust_curve,
    regrasp_statics,
)
from planning.spring.regrasp import plan_spring_regrasp, simulate_spring_plan

# The plan is simulated with the model it was made with: only integration error remains
# (RK4 at 10 ms); 1 um is 1e-5 of the travel, far below the thesis' 2 %.
MODEL_ERROR_ATOL = 1e-6
# With Table 5.1's initial-guess fingers in the simulated world the regrasp must still end
# within the thesis' "less than 2% residual errors" (ch. 6) of each finger's travel.
MISMATCH_RELATIVE = 0.02
# LP equality residual (CLP's default tolerances) [N or N m].
LP_ATOL = 1e-7


@pytest.fixture(scope="module")
def config():
    return SpringRegraspConfig()


@pytest.fixture(scope="module")
def fcmap(config):
    return compute_fcmap(config)


@pytest.fixture(scope="module")
def plan(config, fcmap):
    return plan_spring_regrasp(config, fcmap=fcmap)


@pytest.fixture(scope="module")
def simulation(plan):
    return simulate_spring_plan(plan)


def test_lp_agrees_with_brute_force_at_sample_points(config, fcmap):
    """LP (5.41) via CLP against enumerating the basic solutions of W-hat beta = w."""
    rng = np.random.default_rng(0)
    grid = fcmap.grid
    pushing = np.argwhere(fcmap.pushing)
    # Random pushing points plus the points next to the feasible region's boundary.
    edge = np.argwhere(fcmap.pushing & (fcmap.feasible != np.roll(fcmap.feasible, 1, axis=1)))
    picks = np.vstack([pushing[rng.choice(len(pushing), 60, replace=False)], edge[:40]])
    statics = regrasp_statics(grid[picks[:, 0]], grid[picks[:, 1]], config=config)
    feasible_count = 0
    for (i, j), w in zip(picks, statics.required_wrench, strict=True):
        brute, _ = in_wrench_cone_by_enumeration(fcmap.basis, w, tol=1e-9)
        assert fcmap.feasible[i, j] == brute, f"grid point {grid[i], grid[j]}"
        feasible_count += brute
        if brute:
            beta = fcmap.beta[i, j]
            assert np.all(beta >= -1e-9)
            np.testing.assert_allclose(fcmap.basis @ beta, w, atol=LP_ATOL,
                                       err_msg="W-hat beta = -w_c - w_g")
    assert 0 < feasible_count < len(picks), "the sample covers both sides of the boundary"


def test_clp_and_linprog_agree(config, fcmap):
    grid = fcmap.grid[::7]
    statics = regrasp_statics(grid[:, None], grid[None, :], config=config)
    w = statics.required_wrench.reshape(-1, 3)
    ok_clp, beta_clp = ForceBalanceLP(fcmap.basis).solve_many(w)
    ok_lin, beta_lin = linprog_force_balance(fcmap.basis, w)
    np.testing.assert_array_equal(ok_clp, ok_lin, err_msg="feasibility")
    np.testing.assert_allclose(beta_clp[ok_clp].sum(axis=1), beta_lin[ok_lin].sum(axis=1),
                               rtol=1e-6, err_msg="optimal 1^T beta")


@pytest.mark.parametrize("heights", [(0.1684, 0.169), (0.055, 0.035), (0.12, 0.11)])
def test_hand_position_puts_both_forces_on_their_sliding_edges(config, heights):
    """Eq. (5.40): both forces on the cone boundary (5.13), tangential part along -y."""
    statics = regrasp_statics(*heights, config=config)
    obj = config.extruded_object
    for i in range(2):
        force = statics.forces[i]
        n = obj.normal(i + 1, heights[i])
        scale = np.linalg.norm(force)
        np.testing.assert_allclose(cone_residual(force=force, normal=n, mu=config.fingers.mu),
                                   0.0, atol=1e-12 * scale, err_msg=f"finger {i + 1} on cone")
        assert force @ obj.tangent_down(i + 1, heights[i]) > 0, "f_t along the sliding"
        assert statics.normal_forces[i] > 0


def test_start_and_goal_are_feasible_and_the_map_is_a_band(config, fcmap):
    assert check_goal_feasible(config) > 0
    for heights in (config.start, config.goal):
        ok, reason, d = grasp_feasibility(heights, config=config)
        assert ok, reason
    assert 0.1 < fcmap.feasible_fraction < 0.5
    assert fcmap.feasible[0, 0] and not fcmap.feasible[-1, 0], "feasible band off the corner"


def test_most_robust_curve_improves_on_the_grid(config, fcmap):
    curve = most_robust_curve(config, fcmap)
    grid = fcmap.grid
    for y1, d in zip(curve.y1, curve.distance, strict=True):
        i = int(np.argmin(np.abs(grid - y1)))
        best_on_grid = np.max(np.where(fcmap.feasible[i], fcmap.distance[i], -np.inf))
        assert d >= best_on_grid - 1e-12
    assert curve.fit_error < 1e-4, "the polynomial follows the max-d points within 0.1 mm"
    np.testing.assert_allclose(curve.value(curve.y1), curve.y2, atol=1e-4, err_msg="fit")


@pytest.mark.parametrize("goal, why", [
    ((0.03, 0.12), "would pull"),                 # finger 1's spring would have to pull
    ((0.0909, 0.1164), "cannot balance"),         # both push, but the object would tip
])
def test_goal_outside_the_feasible_region_is_refused_before_planning(goal, why, monkeypatch):
    """Sec. 5.7.3.2, first step: test G with (5.41) before any planning."""
    bad = SpringRegraspConfig(goal=np.array(goal))

    def no_planning(*args, **kwargs):
        raise AssertionError("planning started for an infeasible goal")

    monkeypatch.setattr(spring_regrasp, "compute_fcmap", no_planning)
    monkeypatch.setattr(spring_regrasp, "most_robust_curve", no_planning)
    with pytest.raises(ValueError, match=f"goal .* feasible region.*{why}"):
        plan_spring_regrasp(bad)


@pytest.mark.parametrize("field, value, match", [
    ("table_friction", 0.0, "table_friction"),
    ("table_friction", -1.0, "table_friction"),
    ("grid_size", 1, "grid_size"),
    ("start", [0.1, 0.25], "start"),
    ("goal", [0.1684, 0.05], "goal"),
])
def test_bad_configuration_is_rejected(field, value, match):
    with pytest.raises(ValueError, match=match):
        SpringRegraspConfig(**{field: value})


@pytest.mark.parametrize("mu", [0.0, -0.1])
def test_non_positive_finger_friction_is_rejected(mu):
    with pytest.raises(ValueError, match="mu"):
        SpringRegraspConfig(fingers=SpringGraspParams(mu=mu))


def test_configuration_yaml_round_trip():
    config = SpringRegraspConfig(goal=np.array([0.06, 0.04]), kappa=0.7)
    again = load_params(SpringRegraspConfig, data=dump_params(config))
    np.testing.assert_allclose(again.goal, [0.06, 0.04], err_msg="goal")
    assert again.kappa == 0.7 and again.extruded_object == config.extruded_object
    with pytest.raises(RuntimeError, match="no_such_field"):
        load_params(SpringRegraspConfig, data="no_such_field: 1")


def test_plan_respects_the_program_constraints(config, plan):
    """(5.42): sign(xi_dot) = sign(G - S) everywhere, T21 + T22 <= T2, S', G' on xi*."""
    assert plan.success, plan.reason
    t1 = config.sticking_time
    sliding = plan.times > t1
    velocities = np.gradient(plan.planned_heights[:, 0]), np.gradient(plan.planned_heights[:, 1])
    for j in range(2):
        assert np.all(velocities[j][sliding] <= 1e-12), f"finger {j + 1} only slides down"
    np.testing.assert_allclose(plan.piece_times.sum(), config.sliding_time, rtol=1e-12,
                               err_msg="T21 + T22 + T23 = T2")
    assert np.all(plan.piece_times >= config.min_piece_time - 1e-9)
    for point in (plan.s_prime, plan.g_prime):
        np.testing.assert_allclose(plan.curve.value(point[0]), point[1], atol=1e-12,
                                   err_msg="on xi*")
    np.testing.assert_allclose(plan.planned_heights[0], config.start, err_msg="starts at S")
    np.testing.assert_allclose(plan.planned_heights[-1], config.goal, atol=1e-12,
                               err_msg="ends at G")
    assert plan.arc_length > 0.1 and plan.min_path_distance > 0


def test_hand_trajectory_follows_eq_5_40(config, plan):
    sliding = plan.times > config.sticking_time
    heights = plan.planned_heights[sliding][::50]
    hands = regrasp_statics(heights[:, 0], heights[:, 1], config=config).hand
    np.testing.assert_allclose(plan.hand_positions[sliding][::50], hands, atol=1e-12,
                               err_msg="p_h(t) = Eq. (5.40) at xi(t)")
    np.testing.assert_allclose(plan.hand.value(0.0).ravel(),
                               initial_hand_position(config.start, config=config),
                               atol=1e-12, err_msg="starts at the initial grasp")
    velocity = np.gradient(plan.hand_positions, plan.times, axis=0)
    np.testing.assert_allclose(plan.hand_velocities[5:-5], velocity[5:-5], atol=2e-4,
                               err_msg="chain-rule velocities match the positions")


def test_simulated_plan_reaches_the_goal(config, plan, simulation):
    """The thesis' S -> G plan, forward-simulated from its anchor motions (Fig. 5.11)."""
    assert simulation.healthy and simulation.force_balance_ok
    np.testing.assert_allclose(simulation.travel_distances, [0.1142, 0.1363], atol=5e-5,
                               err_msg="travel distances")
    np.testing.assert_allclose(simulation.final_position_errors, 0.0, atol=MODEL_ERROR_ATOL,
                               err_msg="final fingertip errors against G")
    np.testing.assert_allclose(simulation.slide_onset, config.sticking_time, atol=0.05,
                               err_msg="sticking until T1, then sliding")
    assert simulation.max_cone_residual < 1e-7, "sliding forces on the cone (5.13)"
    assert simulation.min_distance > 0 and simulation.min_normal_force > 0


def test_simulated_plan_with_model_mismatch_stays_within_two_percent(plan):
    """Executed on fingers with Table 5.1's initial-guess values instead of the identified."""
    world = simulate_spring_plan(plan, fingers=SpringGraspParams.initial_guess())
    relative = world.final_position_errors / world.travel_distances
    assert np.all(relative < MISMATCH_RELATIVE), f"relative final errors {relative}"
    assert world.force_balance_ok and world.healthy


def test_start_must_lie_in_the_feasible_region():
    with pytest.raises(ValueError, match="start"):
        check_goal_feasible(SpringRegraspConfig(start=np.array([0.19, 0.12])))


def test_external_basis_uses_the_table_friction():
    basis = external_wrench_basis(SpringRegraspConfig(table_friction=0.5))
    np.testing.assert_allclose(np.abs(basis[1] / basis[2]), 0.5, err_msg="mu_e edges")
