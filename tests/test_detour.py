"""Detoured sliding paths (issue 11): the sliding phase's r_f^B may bow off the straight
r_init -> r_goal line by slide_bulge at mid-slide; the planner tries such paths when the
straight one needs more than the rate limits.

Checked against the analytic pinch simulator (the physics, not the planner's
quadrature): the planned hand motion, simulated forward, slides along the detoured path.
"""

import math

import numpy as np
import pytest

from drake_slide.params import PinchGraspParams
from drake_slide.pinch_sim import HandMotion, simulate_pinch
from planning.pinch.arm3r import Arm3R
from planning.pinch.plan import load_plan
from planning.pinch.problems import THESIS_GOAL, THESIS_INIT, random_problems
from planning.pinch.regrasp_program import (
    PlannerConfig,
    RegraspProblem,
    detour_bulges,
    grown_detour,
    plan_dynamic_regrasp,
)

# The same tolerance as the straight path's inverse-dynamics test (measured ~1e-8 there).
PATH_ATOL = (1e-7, 1e-6)
BULGE = (0.004, 0.0)

# Problem 16 of the seed-0 feasible-by-construction set (planning.pinch.feasible_problems,
# generator version 2), copied so the test does not depend on the generator: reached by a
# simulated arm motion within 0.76 x Table 4.1 that slides twice; the planner's straight
# sliding path needs 1.49-1.73 x the limits (measured).
HARD_INIT = np.array([-0.00994856, 0.01174838, 1.91803114])
HARD_GOAL = np.array([-0.00233471, 0.00971481, 1.53685335])


@pytest.fixture(scope="module")
def bulged_plan():
    return plan_dynamic_regrasp(THESIS_INIT, THESIS_GOAL,
                                config=PlannerConfig(slide_bulge=BULGE, max_detours=0))


def test_forward_simulation_slides_along_the_detoured_path(bulged_plan):
    plan = bulged_plan
    assert plan.success, plan.reason
    assert plan.validation.valid, plan.validation.failures
    np.testing.assert_array_equal(plan.slide_bulge, BULGE)
    t1, t12 = plan.sliding_interval
    hand = HandMotion.from_trajectory(plan.q_hand, breaks=(t1, t12))
    sim = simulate_pinch(hand, plan.r_init, plan.params, settle_time=0.5)
    assert sim.success, sim.reason
    delta = THESIS_GOAL - THESIS_INIT
    bulge = np.array([BULGE[0], BULGE[1], 0.0])
    inside = np.nonzero((sim.t > t1) & (sim.t < t12))[0]
    worst_offset = 0.0
    for k in inside[np.linspace(0, inside.size - 1, 9).astype(int)]:
        tau = (sim.t[k] - t1) / (t12 - t1)
        sigma = 3 * tau**2 - 2 * tau**3
        path = THESIS_INIT + sigma * delta + 4 * sigma * (1 - sigma) * bulge
        err = sim.r_f_B[k] - path
        err[2] = math.remainder(err[2], 2 * math.pi)
        np.testing.assert_allclose(err[:2], 0.0, atol=PATH_ATOL[0], err_msg=f"tau = {tau:.3f}")
        np.testing.assert_allclose(err[2], 0.0, atol=PATH_ATOL[1], err_msg=f"tau = {tau:.3f}")
        straight = THESIS_INIT + sigma * delta
        worst_offset = max(worst_offset, float(np.hypot(*(sim.r_f_B[k] - straight)[:2])))
    # It really left the straight line (by up to the 4 mm bulge).
    assert worst_offset > 0.8 * BULGE[0]


def test_slide_bulge_survives_save_and_load(bulged_plan, tmp_path):
    loaded = load_plan(bulged_plan.save(tmp_path / "bulged.npz"))
    np.testing.assert_array_equal(loaded.slide_bulge, BULGE)


def test_planner_detours_where_the_straight_path_cannot_reach():
    plan = plan_dynamic_regrasp(HARD_INIT, HARD_GOAL)
    assert plan.success, plan.reason
    assert plan.validation.valid, plan.validation.failures
    # A detour was needed (the straight path is tried first and only its failure detours).
    assert np.hypot(*plan.slide_bulge) == pytest.approx(PlannerConfig().detour_size)
    assert "detoured slide path" in plan.solver_status
    assert any(k.startswith("detour") for k in plan.stage_times)


def test_detours_start_toward_the_centre_of_mass():
    # Straight path's midpoint at (-10 mm, 0): toward the CM is +x.
    problem = RegraspProblem([-0.012, 0.0, math.pi], [-0.008, 0.0, math.pi],
                             params=PinchGraspParams(), arm=Arm3R(), config=PlannerConfig())
    bulges = detour_bulges(problem)
    assert len(bulges) == 8
    np.testing.assert_allclose(bulges[0], [PlannerConfig().detour_size, 0.0], atol=1e-15)
    angles = sorted(round(math.degrees(math.atan2(b[1], b[0]))) for b in bulges[1:3])
    assert angles == [-45, 45]
    problem.config = PlannerConfig(max_detours=0)
    assert detour_bulges(problem) == []


@pytest.mark.parametrize("config, match", [
    (dict(slide_bulge=(0.04, 0.0)), r"slide_bulge = \[0.04, 0.0\] m breaks"),
    (dict(slide_bulge=(math.nan, 0.0)), "slide_bulge"),
    (dict(detour_size=-1e-3), "detour_size"),
    (dict(max_detours=9), "max_detours = 9 breaks"),
    (dict(max_detours=1.5), "max_detours = 1.5 breaks"),
    (dict(detour_growth=-1.0), "detour_growth = -1.0 breaks"),
    (dict(detour_growth=5.0), "detour_growth = 5.0 breaks"),
])
def test_bad_detour_settings_are_refused(config, match):
    with pytest.raises(ValueError, match=match):
        PlannerConfig(**config)


def test_a_detour_off_the_plate_is_refused_before_any_solve():
    with pytest.raises(ValueError, match=r"slide_bulge = \[0.0 mm, -25.0 mm\] takes the sliding "
                                         r"path off the allowed grasps"):
        RegraspProblem(THESIS_INIT, THESIS_GOAL, params=PinchGraspParams(), arm=Arm3R(),
                       config=PlannerConfig(slide_bulge=(0.0, -0.025)))


def test_coarsely_sampled_plan_is_refined_to_a_valid_plan():
    """At the fewest samples allowed (4 per sticking phase, 8 slide nodes) the thesis plan
    holds its limits at the samples but breaks one between them; the refinement re-solves
    at twice the samples and validates. (Random problem 9 of random_problems(20, seed=0)
    needed the refinement too, at 2x or 4x depending on SNOPT's path, and with another
    CPU's round-off, simulated by OPENBLAS_CORETYPE=Sandybridge and
    NPY_DISABLE_CPU_FEATURES=X86_V3, its rounded input found no plan: too fragile for a
    test. This case refines on both.)"""
    config = PlannerConfig(n_stick_samples=4, n_slide_nodes=8)
    plan = plan_dynamic_regrasp(THESIS_INIT, THESIS_GOAL, config=config)
    assert plan.success, plan.reason
    assert plan.validation.valid, plan.validation.failures
    assert "refined" in plan.reason and "x the samples" in plan.solver_status
    assert any(k.startswith("refine") for k in plan.stage_times)


def test_random_problem_14_plans_along_a_detour():
    # random_problems(20, seed=0)[14]: the straight path converges to 2.51 x Table 4.1, so
    # only a detour can plan it. Which one is SNOPT's path: the best 8 mm detour needed
    # 0.91 x against the allowed 0.9 on 24 Dec and the grown one ([8.5, -8.5] mm) planned;
    # with another CPU's round-off (simulated as above) the 8 mm one at [0, -8] mm plans.
    # Before detour_growth it was the benchmark's one failure, called probably infeasible.
    r_init, r_goal = random_problems(20, seed=0)[14]
    plan = plan_dynamic_regrasp(r_init, r_goal)
    assert plan.success, plan.reason
    assert plan.validation.valid, plan.validation.failures
    assert "detoured slide path" in plan.solver_status
    assert np.hypot(*plan.slide_bulge) >= PlannerConfig().detour_size - 1e-12


def test_grown_detour_only_for_a_near_miss():
    cfg = PlannerConfig(detour_size=8e-3, detour_growth=1.5)
    limit = cfg.give_up_utilisation * cfg.limit_scale
    assert grown_detour(cfg, 0.91, (0.0057, -0.0057)) == pytest.approx((0.00855, -0.00855))
    assert grown_detour(cfg, limit, (0.008, 0.0)) == pytest.approx((0.012, 0.0))
    assert grown_detour(cfg, limit + 1e-6, (0.008, 0.0)) is None   # hopeless miss
    assert grown_detour(cfg, math.inf, None) is None                # no detour tried
    assert grown_detour(PlannerConfig(detour_growth=1.0), 0.91, (0.008, 0.0)) is None  # off


def test_a_detour_that_would_stop_the_relative_motion_is_refused():
    # A pure 4 mm translation bowed 8 mm along itself: path_dir = delta + 4 (1 - 2 sigma) b
    # passes through zero mid-slide (the contact would stick again there).
    with pytest.raises(ValueError, match=r"slide_bulge = \[8.0 mm, 0.0 mm\] nearly stops "
                                         r"the relative motion"):
        RegraspProblem([-0.01, 0.0, math.pi], [-0.006, 0.0, math.pi], params=PinchGraspParams(),
                       arm=Arm3R(), config=PlannerConfig(slide_bulge=(0.008, 0.0)))
    # Across the translation it never slows below the straight path's speed.
    RegraspProblem([-0.01, 0.0, math.pi], [-0.006, 0.0, math.pi], params=PinchGraspParams(),
                   arm=Arm3R(), config=PlannerConfig(slide_bulge=(0.0, 0.008)))


# Problem 10 of the seed-4 feasible-by-construction set (generator version 2), copied:
# reached by a simulated arm motion within 0.76 x Table 4.1. The straight path needs more
# than the limits; along the [0, -8] mm detour the first start converges above 1.3 x and
# the second plans, so a give-up rule inside the detours rejected it (25 Dec).
GIVE_UP_INIT = np.array([-0.0033159718762532375, 0.026368851407458718, 4.171308778046714])
GIVE_UP_GOAL = np.array([-0.0068898710834453605, 0.023474086584132664, 4.060250170752064])


def test_detours_get_all_their_starts_so_a_feasible_problem_is_not_given_up():
    assert PlannerConfig().detour_give_up_utilisation == math.inf
    plan = plan_dynamic_regrasp(GIVE_UP_INIT, GIVE_UP_GOAL)
    assert plan.success, plan.reason
    assert plan.validation.valid, plan.validation.failures
    assert np.any(plan.slide_bulge)


@pytest.mark.parametrize("name", ["give_up_utilisation", "detour_give_up_utilisation"])
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan])
def test_bad_give_up_thresholds_are_refused(name, value):
    with pytest.raises(ValueError, match=f"{name} = .* breaks '> 0'"):
        PlannerConfig(**{name: value})
