"""Validation of every dynamic regrasp plan (issue 3, part 4).

A plan is valid when, forward-simulated with the analytic pinch simulator at the
planning friction,

* the final r_f^B reaches the goal within 0.5 mm and 0.5 deg;
* the sticking phases really stick: slip starts at T1 (not before) and the object
  sticks again at T1 + T2 and stays stuck;

and its joint motion, evaluated in closed form on a 1 ms grid (not only at the
optimiser's samples), respects the position, velocity and acceleration limits -- and so
does the trajectory the executor runs, ``plan.joint_q`` (a cubic Hermite through the
joint positions and velocities every 2 ms), on the grid, at its knots and at the end of
each segment, the executor's own check (:func:`planning.pinch.plan.check_joint_limits`).
The two differ where the sliding phase's interpolated velocities are not quite the
derivative of its interpolated positions (a fast-turning or detoured slide on too few
Chebyshev nodes): on the station (25 Dec) four validated second-regrasp plans and one of
the 50 feasible-by-construction plans had a joint_q acceleration 4-52 % over the limit
where the closed form was at 0.90 of it, and the executor refused them. Such a plan now
fails validation, and the planner's rate repair and refinement (twice the nodes) take it
from there.
"""

from __future__ import annotations

import math

import numpy as np

from drake_slide.pinch_sim import HandMotion, simulate_pinch
from drake_slide.units import wrap_angle
from planning.pinch.plan import (
    DynamicRegraspPlan,
    PlanValidation,
    joint_check_times,
    joint_limit_margins,
)

__all__ = ["validate_plan", "GOAL_TOLERANCE"]

# Final-error tolerance of the issue: 0.5 mm and 0.5 deg.
GOAL_TOLERANCE = (5e-4, math.radians(0.5))
# Slip may start/stop this close to the planned phase boundaries [s] (the simulator's
# event location and the knot spline of the hand motion resolve them to ~1e-6 s).
EVENT_TOLERANCE = 2e-3
# Tolerances of the slide's integration in the validation (the simulator's defaults are
# 1e-10 / 1e-13, for the model-vs-physics comparisons). Measured on 15 plans of the
# feasible-by-construction set: the final r_f^B moves by at most 1.8e-6 (m, rad) against
# the 5e-4 tolerance, the same valid/invalid verdicts, and the validation takes 0.18
# instead of 0.30 s (median; it was ~15 % of a plan's time). 1e-7 saves little more
# (0.15 s) and moves the final pose by up to 1.7e-5.
VALIDATION_RTOL, VALIDATION_ATOL = 1e-8, 1e-11


def validate_plan(plan: DynamicRegraspPlan, *, joint_margins=None, mu: float | None = None,
                  check_dt: float = 1e-3) -> PlanValidation:
    """Forward-simulate ``plan`` and check goal, sticking and joint limits (see module doc).

    ``joint_margins(t) -> dict`` gives the exact joint-limit margins at times ``t`` on the
    plan's clock (the planner passes its closed-form motion); without it the margins come
    from sampling ``plan.joint_q`` (:func:`planning.pinch.plan.joint_limit_margins`).
    """
    plan.require_success()
    failures = []
    t1, t2, _ = plan.phase_times
    hand = HandMotion.from_trajectory(plan.q_hand, breaks=(t1, t1 + t2))
    sim = simulate_pinch(hand, plan.r_init, plan.params, mu=mu, settle_time=0.5,
                         rtol=VALIDATION_RTOL, atol=VALIDATION_ATOL)
    if not sim.success:
        failures.append(f"forward simulation failed: {sim.reason}")
    error = sim.final_r_f_B - plan.r_goal
    error[2] = wrap_angle(error[2])
    if np.hypot(error[0], error[1]) > GOAL_TOLERANCE[0] or abs(error[2]) > GOAL_TOLERANCE[1]:
        failures.append(
            f"final r_f^B misses the goal by [{error[0] * 1e3:.3f} mm, {error[1] * 1e3:.3f} mm, "
            f"{math.degrees(error[2]):.3f} deg] (tolerance 0.5 mm, 0.5 deg)"
        )
    slides = sim.slide_intervals()
    sticking_held = True
    if not slides:
        sticking_held = False
        failures.append("the object never slid")
    else:
        first_start = slides[0][0]
        last_end = slides[-1][1]
        if first_start < t1 - EVENT_TOLERANCE:
            sticking_held = False
            failures.append(f"slip started at {first_start:.4f} s, before T1 = {t1:.4f} s")
        if last_end > t1 + t2 + EVENT_TOLERANCE or len(slides) > 1:
            sticking_held = False
            failures.append(
                f"sliding intervals {[(round(a, 4), round(b, 4)) for a, b in slides]} extend "
                f"past T1 + T2 = {t1 + t2:.4f} s"
            )
    # Joint limits: plan.joint_q (what the executor runs) where the executor checks it,
    # and, when given, the closed-form motion on a 1 ms grid; per kind the worse of them.
    start = plan.joint_q.start_time()
    t_exec = joint_check_times(plan.joint_q, check_dt) - start
    checks = {kind: (t_exec, values, "") for kind, values in
              joint_limit_margins(plan.joint_q, plan.limits, start + t_exec).items()}
    if joint_margins is not None:
        t = np.arange(0.0, plan.total_time, check_dt)
        t = np.unique(np.concatenate([t, [t1, t1 + t2, plan.total_time]]))
        for kind, values in joint_margins(t).items():
            if np.min(checks[kind][1]) < np.min(values):
                checks[kind] = (*checks[kind][:2], " in plan.joint_q (the executed trajectory)")
            else:
                checks[kind] = (t, values, "")
    margins = {}
    for kind, (times, values, source) in checks.items():
        worst = float(-np.min(values))
        margins[kind] = worst
        if worst > 0:
            idx = np.unravel_index(np.argmin(values), values.shape)
            joint = ("1", "4", "6")[idx[1] % 3]
            failures.append(f"{kind} limit of WAM joint {joint} exceeded by {worst:.3g}"
                            f"{source} at t = {times[idx[0]]:.3f} s")
    return PlanValidation(
        valid=not failures, failures=failures, final_error=error,
        joint_limit_margin=margins, sticking_held=sticking_held,
    )
