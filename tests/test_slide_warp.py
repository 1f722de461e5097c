"""Re-timed sliding paths (issue 11): the straight path's progress sigma = 3 w^2 - 2 w^3
may run on a warped time w = tau + a tau (1 - tau) (PlannerConfig.slide_warp), and the
translation may lead or lag the rotation (a detour along the regrasp, slide_leads); the
planner tries those when neither the straight path nor a compass detour is within the
rate limits.

Checked against the analytic pinch simulator (the physics, not the planner's
quadrature): the planned hand motion, simulated forward, slides with the warped timing.
"""

import math

import numpy as np
import pytest

from drake_slide.pinch_sim import HandMotion, simulate_pinch
from planning.pinch.plan import load_plan
from planning.pinch.problems import THESIS_GOAL, THESIS_INIT
from planning.pinch.regrasp_program import (
    PlannerConfig,
    _progress_derivatives,
    _slide_path,
    plan_dynamic_regrasp,
)

WARP = 0.5
# Problem 10 of the seed-1 feasible-by-construction set (planning.pinch.feasible_problems,
# generator version 2), copied so the test does not depend on the generator: reached by a
# simulated arm motion within 0.75 x Table 4.1 that slides twice; the planner's straight
# path and its detours need 0.94 x the limits (allowed 0.9), re-timed with a = 0.5 it
# plans within them (measured 25 Dec).
HELD_OUT_INIT = np.array([-0.005519522667933464, -0.026154106412968215, 3.643984561652693])
HELD_OUT_GOAL = np.array([0.006554917439876748, -0.027491347639018143, 3.179774037878782])
# Problem 5 of the same set: 45 mm and 53 deg, 1.02 x the limits straight, 1.12-3.9 x along
# the compass detours, 1.14-8.6 x re-timed; the translation leading by 0.2 plans it.
LEAD = 0.2
LEAD_INIT = np.array([-0.017929162007245286, 0.005561151684452356, 2.3072708968121773])
LEAD_GOAL = np.array([0.02546617380271317, -0.006690165594027422, 3.2366665459009885])


def _simulated(plan):
    """The plan's hand motion simulated forward by the analytic pinch simulator."""
    t1, t12 = plan.sliding_interval
    sim = simulate_pinch(HandMotion.from_trajectory(plan.q_hand, breaks=(t1, t12)),
                         plan.r_init, plan.params, settle_time=0.5)
    assert sim.success, sim.reason
    return sim, t1, t12


def _sigma(tau, warp):
    return _slide_path(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.zeros(3), tau, warp)[0]


@pytest.mark.parametrize("warp", [-0.9, -0.5, 0.0, 0.5, 0.9])
def test_progress_is_rest_to_rest_monotone_and_its_derivatives_are_exact(warp):
    tau = np.linspace(0.0, 1.0, 2001)
    sigma = _sigma(tau, warp)
    d1, d2 = _progress_derivatives(tau, warp)
    assert sigma[0] == 0.0 and sigma[-1] == pytest.approx(1.0, abs=1e-15)
    assert d1[0] == 0.0 and abs(d1[-1]) < 1e-12
    assert np.all(np.diff(sigma) > 0)
    h = 1e-6
    inner = tau[1:-1]
    fd1 = (_sigma(inner + h, warp) - _sigma(inner - h, warp)) / (2 * h)
    fd2 = (_progress_derivatives(inner + h, warp)[0]
           - _progress_derivatives(inner - h, warp)[0]) / (2 * h)
    np.testing.assert_allclose(d1[1:-1], fd1, atol=1e-8)
    np.testing.assert_allclose(d2[1:-1], fd2, atol=1e-6)
    if warp == 0.0:
        np.testing.assert_allclose(sigma, 3 * tau**2 - 2 * tau**3, atol=1e-15)


@pytest.fixture(scope="module")
def warped_plan():
    return plan_dynamic_regrasp(THESIS_INIT, THESIS_GOAL, config=PlannerConfig(
        slide_warp=WARP, max_detours=0, slide_warps=()))


def test_forward_simulation_slides_with_the_warped_timing(warped_plan):
    plan = warped_plan
    assert plan.success, plan.reason
    assert plan.validation.valid, plan.validation.failures
    assert plan.slide_warp == WARP
    sim, t1, t12 = _simulated(plan)
    delta = THESIS_GOAL - THESIS_INIT
    inside = np.nonzero((sim.t > t1) & (sim.t < t12))[0]
    apart = 0.0
    for k in inside[np.linspace(0, inside.size - 1, 9).astype(int)]:
        tau = (sim.t[k] - t1) / (t12 - t1)
        err = sim.r_f_B[k] - (THESIS_INIT + _sigma(np.array([tau]), WARP)[0] * delta)
        err[2] = math.remainder(err[2], 2 * math.pi)
        np.testing.assert_allclose(err[:2], 0.0, atol=1e-6, err_msg=f"tau = {tau:.3f}")
        np.testing.assert_allclose(err[2], 0.0, atol=1e-5, err_msg=f"tau = {tau:.3f}")
        cubic = THESIS_INIT + (3 * tau**2 - 2 * tau**3) * delta
        apart = max(apart, float(np.hypot(*(sim.r_f_B[k] - cubic)[:2])))
    # The timing really differs from the thesis' cubic (by millimetres mid-slide).
    assert apart > 1e-3


def test_slide_warp_survives_save_and_load(warped_plan, tmp_path):
    loaded = load_plan(warped_plan.save(tmp_path / "warped.npz"))
    assert loaded.slide_warp == WARP


def test_a_held_out_problem_the_straight_path_misses_is_planned_re_timed():
    plan = plan_dynamic_regrasp(HELD_OUT_INIT, HELD_OUT_GOAL, config=PlannerConfig(
        max_detours=0, slide_leads=(), slide_warps=(WARP,)))
    assert plan.success, plan.reason
    assert plan.validation.valid, plan.validation.failures
    assert plan.slide_warp == WARP
    assert "slide_warp 0.5" in plan.solver_status
    # The straight path was solved first (and missed), then the warp.
    assert "solve_start1" in plan.stage_times and "warp1_solve_start1" in plan.stage_times


def test_translation_leading_the_rotation_plans_a_held_out_problem_and_slides_so():
    # Default settings: the first lead comes right after the straight path's miss.
    assert PlannerConfig().slide_leads[0] == LEAD and PlannerConfig().leads_before_detours == 1
    plan = plan_dynamic_regrasp(LEAD_INIT, LEAD_GOAL)
    assert plan.success, plan.reason
    assert plan.validation.valid, plan.validation.failures
    delta = LEAD_GOAL - LEAD_INIT
    np.testing.assert_allclose(plan.slide_bulge, LEAD * delta[:2], rtol=1e-12)
    assert "lead 0.2" in plan.solver_status and "detour1_solve_start1" in plan.stage_times
    assert not any(k.startswith("detour2_") for k in plan.stage_times), plan.stage_times
    # The physics: simulated forward, at mid-slide the translation is ahead of the
    # rotation by 4 lambda sigma (1 - sigma) = lambda (sigma = 1/2) of the regrasp.
    sim, t1, t12 = _simulated(plan)
    k = int(np.searchsorted(sim.t, 0.5 * (t1 + t12)))
    moved = sim.r_f_B[k] - LEAD_INIT
    translation = float(moved[:2] @ delta[:2] / (delta[:2] @ delta[:2]))
    rotation = float(moved[2] / delta[2])
    assert rotation == pytest.approx(0.5, abs=0.01)
    assert translation == pytest.approx(0.5 + LEAD, abs=0.01)


@pytest.mark.parametrize("fields, message", [
    (dict(slide_warp=0.95), "slide_warp = 0.95"),
    (dict(slide_warp=math.nan), "slide_warp"),
    (dict(slide_warps=(0.5, -1.2)), r"slide_warps\[1\] = -1.2"),
    (dict(slide_leads=(0.3,)), r"slide_leads\[0\] = 0.3"),
    (dict(leads_before_detours=-1), "leads_before_detours = -1 breaks"),
])
def test_bad_warps_are_refused(fields, message):
    with pytest.raises(ValueError, match=message):
        PlannerConfig(**fields)
