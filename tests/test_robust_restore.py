"""The robust solve's restoration (issue 11): a robust solve that stops at its iteration
limit just outside the constraints, with a larger slip margin, is restored to a feasible
plan instead of being discarded.

Checked against the analytic pinch simulator with more friction than planned (the slip
margin's meaning, Theorem 1's a_f > a_o): the restored plan still slides and corrects
part of the error; the plan without restoration (margin at its floor) does not slide.
"""

import numpy as np
import pytest

from drake_slide.pinch_sim import HandMotion, simulate_pinch
from planning.pinch.problems import THESIS_GOAL
from planning.pinch.regrasp_program import PlannerConfig, plan_dynamic_regrasp

# Replan problem 9 of the bench (drake_slide.app.bench.planner.replan_problems(10, seed=0)):
# a 1.5 mm correction whose robust solve, with the default 60 iterations, ends at its
# iteration limit with m = 0.5 and sticking rows outside by ~2e-3 (measured 22 Dec 2026).
# The test gives the robust solve 8 iterations, so that it surely stops at the limit on
# any machine (SNOPT's path differs in the last digits between CPUs); measured: restored
# to m = 0.42 (0.39 on the thesis example), as with the default budget.
R_INIT = np.array([0.0014425060163286902, 0.0005566259534420842, 3.1494706828729164])
SHORT = dict(robust_max_iterations=8)


def _error_with_more_friction(plan, factor):
    t1, t2, _ = plan.phase_times
    hand = HandMotion.from_trajectory(plan.q_hand, breaks=(t1, t1 + t2))
    sim = simulate_pinch(hand, plan.r_init, plan.params, mu=plan.params.mu * factor,
                         settle_time=0.5)
    assert sim.success, sim.reason
    return np.hypot(*(sim.final_r_f_B - THESIS_GOAL)[:2]), sim.slide_intervals()


def test_restored_robust_plan_still_slides_with_more_friction():
    start_error = np.hypot(*(R_INIT - THESIS_GOAL)[:2])
    restored = plan_dynamic_regrasp(R_INIT, THESIS_GOAL, config=PlannerConfig(**SHORT))
    assert restored.success, restored.reason
    assert "restoration" in restored.solver_status
    margin = restored.constraint_residuals["slip_margin"]
    assert margin >= 0.3
    error, slides = _error_with_more_friction(restored, 1.3)
    assert slides and error < 0.9 * start_error

    floor = plan_dynamic_regrasp(R_INIT, THESIS_GOAL,
                                 config=PlannerConfig(robust_restore_iterations=0, **SHORT))
    assert floor.success, floor.reason
    assert floor.constraint_residuals["slip_margin"] == pytest.approx(0.1)
    error, slides = _error_with_more_friction(floor, 1.3)
    assert not slides and error == pytest.approx(start_error, rel=1e-6)


@pytest.mark.parametrize("config, match", [
    (dict(robust_restore_iterations=-1), "robust_restore_iterations = -1"),
    (dict(robust_restore_iterations=2.5), "robust_restore_iterations = 2.5"),
    (dict(robust_max_iterations=-3), "robust_max_iterations = -3"),
    (dict(robust_restore_fraction=1.5), "robust_restore_fraction"),
])
def test_bad_restoration_settings_are_refused(config, match):
    with pytest.raises(ValueError, match=match):
        PlannerConfig(**config)
