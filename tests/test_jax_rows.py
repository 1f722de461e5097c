"""The compiled rows (planning/pinch/jax_rows.py) against the dual evaluation they replace.

Both evaluate the program rows of :class:`RegraspProblem` from separate code (jax.numpy
traced by XLA, and numpy forward-mode duals); the gauges from separate Newton loops.
They must agree to round-off in values and Jacobians wherever the solver goes: at the
heuristic guesses, far from them (out of reach, where the inverse kinematics clips), on
a detoured path, in the robust solve's 17 variables, and at the refine's sample counts.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip("jax")

from drake_slide.dual import seed  # noqa: E402
from drake_slide.params import PinchGraspParams  # noqa: E402
from planning.pinch.arm3r import Arm3R  # noqa: E402
from planning.pinch.jax_rows import JaxRows, gauge_rows  # noqa: E402
from planning.pinch.problems import THESIS_GOAL, THESIS_INIT  # noqa: E402
from planning.pinch.regrasp_program import (  # noqa: E402
    CONSTRAINT_NAMES,
    PlannerConfig,
    RegraspProblem,
    _start,
    plan_dynamic_regrasp,
)


def _dual_rows(problem, x):
    rows = problem.program_rows(seed(np.asarray(x, float)))
    return (np.concatenate([rows[n][0].val for n in CONSTRAINT_NAMES]),
            np.concatenate([rows[n][0].grad for n in CONSTRAINT_NAMES]))


def _problem(r_init=THESIS_INIT, r_goal=THESIS_GOAL, **config):
    return RegraspProblem(r_init, r_goal, params=PinchGraspParams(), arm=Arm3R(),
                          config=PlannerConfig(**config))


@pytest.mark.parametrize("config", [
    {},
    {"slide_bulge": (0.0, -0.008)},
    {"n_stick_samples": 16, "n_slide_nodes": 24},
])
def test_rows_and_jacobian_match_the_dual_evaluation(config):
    problem = _problem(**config)
    compiled = JaxRows(problem)
    rng = np.random.default_rng(3)
    x0 = _start(problem, problem.initial_guess())
    points = [x0] + [x0 * (1.0 + 0.3 * rng.normal(size=x0.size)) for _ in range(4)]
    points = [np.concatenate([p[:3].clip(0.03), p[3:]]) for p in points]
    points.append(np.concatenate([x0, [0.3]]))  # the robust solve's [z, s, m]
    for x in points:
        value, jac = compiled.rows_and_jacobian(x)
        dual_value, dual_jac = _dual_rows(problem, x)
        np.testing.assert_allclose(value, dual_value, rtol=0, atol=1e-10)
        np.testing.assert_allclose(jac, dual_jac, rtol=1e-9,
                                   atol=1e-9 * max(1.0, np.max(np.abs(dual_jac))))


def test_out_of_reach_rows_clip_like_the_dual_evaluation():
    # Far outside the reach the inverse kinematics clips the elbow: the joint rows'
    # derivatives through the clipped cosine vanish in both evaluations.
    problem = _problem()
    x = _start(problem, problem.initial_guess())
    x[3:5] += 0.6  # the object 0.85 m away: out of the arm's reach
    value, jac = JaxRows(problem).rows_and_jacobian(x)
    dual_value, dual_jac = _dual_rows(problem, x)
    workspace = slice(*_group_range(problem, x, "workspace"))
    assert np.max(np.abs(dual_value[workspace])) > np.cos(problem.arm.min_elbow_angle)
    np.testing.assert_allclose(value, dual_value, atol=1e-10)
    np.testing.assert_allclose(jac, dual_jac, atol=1e-9 * max(1.0, np.max(np.abs(dual_jac))))


def _group_range(problem, x, name):
    rows = problem.program_rows(seed(np.asarray(x, float)))
    start = 0
    for n in CONSTRAINT_NAMES:
        size = rows[n][0].val.shape[0]
        if n == name:
            return start, start + size
        start += size
    raise KeyError(name)


def test_gauge_rows_match_the_newton_solver_and_vanish_at_zero():
    problem = _problem()
    g = problem.gauge_rows
    rng = np.random.default_rng(4)
    f = rng.normal(size=(g.index.size, 3)) * [3.0, 3.0, 0.1]
    f[2] = 0.0  # a zero wrench: gauge 0
    expected, _ = g.solve(f)
    got = np.asarray(gauge_rows(f, g._bs, g._scale, g._bq_inv))
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-14)
    assert got[2] == 0.0


def test_planner_with_the_compiled_rows_plans_the_thesis_example():
    # A different evaluation order changes SNOPT's path by round-off only: the same
    # plan to the solver's tolerance, validated by the forward simulation. (With
    # robust_stop_at_max the robust solve ends where its path crosses the margin's bound
    # instead of at its optimum: 2.7 ms apart in T1, 160 ms with another CPU's round-off.)
    dual = plan_dynamic_regrasp(THESIS_INIT, THESIS_GOAL)
    jax_plan = plan_dynamic_regrasp(THESIS_INIT, THESIS_GOAL,
                                    config=PlannerConfig(evaluator="jax"))
    assert jax_plan.success and jax_plan.validation.valid, jax_plan.reason
    np.testing.assert_allclose(jax_plan.phase_times, dual.phase_times, atol=2e-3)
    assert jax_plan.constraint_residuals["slip_margin"] == pytest.approx(
        dual.constraint_residuals["slip_margin"], abs=0.01)
    assert jax_plan.evaluations > 0


def test_unknown_evaluator_is_refused():
    with pytest.raises(ValueError, match="evaluator = 'numba' is not one of"):
        dataclasses.replace(PlannerConfig(), evaluator="numba")


def test_guess_scores_match_the_dual_violation():
    problem = _problem()
    candidates = problem.candidate_guesses()
    expected = [problem.violation(z) for z in candidates]
    got = JaxRows(problem).scores(np.array(candidates))
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    # ... and so the heuristic picks the same first guess with either evaluator.
    compiled = _problem(evaluator="jax")
    np.testing.assert_array_equal(compiled.initial_guess(), problem.initial_guess())
