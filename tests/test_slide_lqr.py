"""Tests of the slide's time-varying LQR (hardware_sim/pinch/slide_lqr.py) against the
analytic sliding model it linearises, integrated here independently (fine explicit
steps of Eqs. 4.10/4.16), and of its wiring into the slide feedback."""

import math

import numpy as np
import pytest

from drake_slide.pinch import PinchGrasp
from drake_slide.pinch_sim import sliding_acceleration
from drake_slide.planar_dynamics import relative_pose_body, relative_velocity
from hardware_sim.pinch.scenario import SlideFeedbackConfig
from hardware_sim.pinch.slide_lqr import NominalMotion, design_slide_lqr, output_jacobians

DT = 0.002


@pytest.fixture(scope="module")
def thesis_plan():
    from planning.pinch.problems import THESIS_GOAL, THESIS_INIT
    from planning.pinch.regrasp_program import plan_dynamic_regrasp

    plan = plan_dynamic_regrasp(THESIS_INIT, THESIS_GOAL, validate=False, refine=False)
    assert plan.success, plan.reason
    return plan


def _design(plan, **kw):
    args = dict(dt=DT, error_scale=1e-3, effort=1.0, angle_length=0.03, terminal_weight=20.0,
                speed_floor=0.02)
    args.update(kw)
    return design_slide_lqr(NominalMotion(plan.q_object, plan.q_hand), plan.params,
                            plan.sliding_interval, **args)


def _euler(plan, pinch, X, t, u, steps, h):
    """``steps`` explicit Euler steps of h from (X, t) of the sliding model (Eqs. 4.10,
    4.16) under the plan's finger acceleration plus u; returns (X, t)."""
    params = plan.params
    mass = np.array([params.object_mass, params.object_mass, params.object_inertia])
    hand_acc = plan.q_hand.derivative(2)
    for _ in range(steps):
        r_f = X[6:9] - X[:3]
        a_o = sliding_acceleration(pinch, params, r_f, relative_velocity(X[3:6], X[9:12], r_f),
                                   mass)
        X = X + h * np.concatenate([X[3:6], a_o, X[9:12], hand_acc.value(t)[:, 0] + u])
        t += h
    return X, t


def _slide(plan, mu, lqr=None, perturbation=None, substeps=20):
    """Integrate the slide [T1, T1 + T2] of ``plan`` with friction ``mu`` (hand = plan +
    the LQR's correction from the true state, zero-order hold at DT); returns the relative
    pose error at the planned stop [mm, mm, deg] and the largest |correction| [m/s^2]."""
    nominal = NominalMotion(plan.q_object, plan.q_hand)
    pinch = PinchGrasp(plan.params, mu=mu)
    t1, t2 = plan.sliding_interval
    # From one 500 Hz tick into the slide: at T1 the planned relative twist is zero (to
    # round-off, exactly zero with another CPU's), which gives no slip direction.
    t = t1 + DT
    X = nominal.state(t) + (0.0 if perturbation is None else perturbation)
    peak = 0.0
    while t < t2 - 1e-12:
        u = np.zeros(3) if lqr is None else -lqr.gain(t) @ (X - nominal.state(t))
        peak = max(peak, float(np.abs(u[:2]).max()))
        X, t = _euler(plan, pinch, X, t, u, substeps, DT / substeps)
    end = nominal.state(t2)
    e = relative_pose_body(X[:3], X[6:9]) - relative_pose_body(end[:3], end[6:9])
    return np.array([1e3 * e[0], 1e3 * e[1], math.degrees(e[2])]), peak


def test_output_jacobians_match_finite_differences():
    rng = np.random.default_rng(3)

    def r_of(Y):
        return relative_pose_body(Y[:3], Y[6:9])

    def r_dot_of(Y, h=1e-6):
        ahead, behind = Y.copy(), Y.copy()
        for Z, sign in ((ahead, 1.0), (behind, -1.0)):
            Z[:3] += sign * h * Y[3:6]
            Z[6:9] += sign * h * Y[9:12]
        return (r_of(ahead) - r_of(behind)) / (2 * h)

    for _ in range(3):
        X = rng.normal(size=12) * 0.3
        C, C_v = output_jacobians(X)
        eye = np.eye(12)
        C_fd = np.array([(r_of(X + 1e-6 * e) - r_of(X - 1e-6 * e)) / 2e-6 for e in eye]).T
        C_v_fd = np.array([(r_dot_of(X + 1e-5 * e) - r_dot_of(X - 1e-5 * e)) / 2e-5
                           for e in eye]).T
        np.testing.assert_allclose(C, C_fd, atol=1e-8)
        np.testing.assert_allclose(C_v, C_v_fd, atol=1e-5)


def test_discrete_model_predicts_the_sliding_model(thesis_plan):
    lqr = _design(thesis_plan)
    nominal = NominalMotion(thesis_plan.q_object, thesis_plan.q_hand)
    pinch = PinchGrasp(thesis_plan.params)
    rng = np.random.default_rng(0)
    for k in (5, len(lqr.gains) // 2):
        t = lqr.t0 + k * DT
        delta = rng.normal(size=12) * np.array([1e-4] * 3 + [1e-3] * 3 + [1e-4] * 3 + [1e-3] * 3)
        u = np.array([0.5, -0.3, 2.0])

        base, _ = _euler(thesis_plan, pinch, nominal.state(t), t, np.zeros(3), 200, DT / 200)
        moved, _ = _euler(thesis_plan, pinch, nominal.state(t) + delta, t, u, 200, DT / 200)
        predicted = lqr.A[k] @ delta + lqr.B[k] @ u
        # The object's velocity deviation is what the model is for (the rest is kinematics).
        np.testing.assert_allclose((moved - base)[3:6], predicted[3:6],
                                   atol=0.05 * np.abs(predicted[3:6]).max() + 1e-6)


def test_decay_times_one_free_mode_and_fast_modes_across_the_slide(thesis_plan):
    lqr = _design(thesis_plan)
    middle = lqr.decay_times[len(lqr.decay_times) // 2]
    # Along the relative twist the friction does not change (degree 0 in v): no decay;
    # across it the friction turns with v and the object follows the hand in ms.
    assert math.isinf(middle[2])
    assert 1e-3 < middle[0] < 0.03 and middle[0] < middle[1] < 0.5, middle


@pytest.mark.parametrize("mu", [0.14, 0.17, 0.19])
def test_tvlqr_closes_the_slide_on_the_analytic_model(thesis_plan, mu):
    """With the true friction off the planner's 0.16 the open-loop slide ends millimetres
    off; the LQR on the true state brings it to a fraction of a millimetre."""
    lqr = _design(thesis_plan)
    open_error, _ = _slide(thesis_plan, mu)
    closed_error, peak = _slide(thesis_plan, mu, lqr)
    assert np.abs(open_error[:2]).max() > 3.0, open_error
    assert np.abs(closed_error[:2]).max() < 0.1 * np.abs(open_error[:2]).max(), closed_error
    assert np.abs(closed_error[:2]).max() < 0.5 and abs(closed_error[2]) < 0.5, closed_error
    assert peak < 15.0, peak


def test_tvlqr_config_and_inputs_are_checked(thesis_plan):
    with pytest.raises(ValueError, match="feedback.law"):
        SlideFeedbackConfig(law="lqr").validate("feedback")
    with pytest.raises(ValueError, match="feedback.lqr_effort"):
        SlideFeedbackConfig(lqr_effort=0.0).validate("feedback")
    with pytest.raises(ValueError, match="slide"):
        design_slide_lqr(NominalMotion(thesis_plan.q_object, thesis_plan.q_hand),
                         thesis_plan.params, (0.2, 0.2), dt=DT, error_scale=1e-3, effort=1.0,
                         angle_length=0.03, terminal_weight=1.0, speed_floor=0.1)

    from hardware_sim.common.controller import hold_trajectory
    from hardware_sim.common.models import planar_wam_positions
    from hardware_sim.pinch.models import exact_arm3r
    from hardware_sim.pinch.slide_feedback import SlideFeedback

    q0 = planar_wam_positions(np.array([0.3, 1.6, -0.4]))
    system = SlideFeedback(arm=exact_arm3r(), config=SlideFeedbackConfig(
        enabled=True, law="tvlqr"), period=DT, q0=q0)
    with pytest.raises(ValueError, match="q_hand"):
        system.set_plan(hold_trajectory(q0), r_f_B=thesis_plan.r_f_B,
                        q_object=thesis_plan.q_object, slide=thesis_plan.sliding_interval)


@pytest.mark.slow
def test_station_first_regrasp_with_the_tvlqr_law():
    """The thesis regrasp on the simulated station (MultibodyPlant, vision, CAF) at true
    friction 0.15 against the planner's 0.16, law tvlqr: the LQR and its estimator run at
    500 Hz through the slide and the regrasp ends near the goal (measured 22 Dec: +1.0 mm,
    +1.2 mm, +1.2 deg), where the open loop overshoots by centimetres (README: +5.0 mm,
    +36.3 mm, +76.1 deg) and the PD ends at -0.5, +2.9, +2.2."""
    from hardware_sim.pinch.loop_comparison import run_case
    from planning.pinch.problems import THESIS_INIT

    case = run_case(0.15, "feedback", THESIS_INIT, seed=0, iterations=1, label="thesis",
                    feedback_law="tvlqr")
    assert case["completed"], case["failure"]
    assert case["feedback_law"] == "tvlqr"
    row = case["iterations"][0]
    feedback = row["feedback"]
    assert feedback["law"] == "tvlqr"
    assert feedback["ticks_active"] > 50 and feedback["ticks_stale"] == 0, feedback
    error = np.asarray(row["error_after_mm_mm_deg"])
    assert np.abs(error[:2]).max() < 4.0 and abs(error[2]) < 4.0, error


def test_tvlqr_ticks_use_the_estimator_and_a_dropout_restarts_it(thesis_plan):
    """SlideFeedback.step with law tvlqr in the middle of the thesis plan's slide, on
    synthetic measurements: the estimator starts, a stale estimate falls back to the
    open-loop decay (counted) and restarts the estimator."""
    from drake_slide.app.bench.feedback import _feedback_system
    from hardware_sim.common.vision import ESTIMATE_LAYOUT
    from hardware_sim.pinch.slide_feedback import FEEDBACK_STATE

    system, context, _, estimate, wam, (t_low, _) = _feedback_system("tvlqr")
    x = context.get_discrete_state(0).CopyToVector()
    t = t_low
    for k in range(5):
        t = t_low + k * DT
        estimate[ESTIMATE_LAYOUT["t_query"]] = t
        estimate[ESTIMATE_LAYOUT["raw_t_arrival"]] = t - 1e-3
        x = system.step(t, x, wam, estimate)
    assert x[FEEDBACK_STATE["kf_on"]] == 1.0 and x[FEEDBACK_STATE["ticks_active"]] == 5
    P = x[FEEDBACK_STATE["kf_P"]].reshape(9, 9)
    assert np.allclose(P, P.T) and np.all(np.linalg.eigvalsh(P) > -1e-12)
    dq, dqd = x[FEEDBACK_STATE["dq"]].copy(), x[FEEDBACK_STATE["dqd"]].copy()
    t += DT
    estimate[ESTIMATE_LAYOUT["t_query"]] = t
    estimate[ESTIMATE_LAYOUT["raw_t_arrival"]] = t - 0.05  # older than max_estimate_age
    estimate[ESTIMATE_LAYOUT["stale"]] = 1.0
    x = system.step(t, x, wam, estimate)
    assert x[FEEDBACK_STATE["ticks_stale"]] == 1 and x[FEEDBACK_STATE["fallbacks"]] == 1
    assert x[FEEDBACK_STATE["kf_on"]] == 0.0
    np.testing.assert_allclose(x[FEEDBACK_STATE["u"]], -36.0 * dq - 12.0 * dqd,
                               rtol=1e-9, atol=1e-12)


def test_a_plan_without_relative_motion_gives_no_active_ticks():
    """A 'slide' in which nothing moves relative to the hand (a plan that only carries
    the object): nothing to linearise, every tick inactive (the feedback keeps its PD)."""
    from drake_slide.params import PinchGraspParams
    from planning.pinch.plan import hermite

    t = np.array([0.0, 0.5])
    q_o = np.array([[0.5, 0.2, 0.1], [0.55, 0.2, 0.1]])
    rate = (q_o[1] - q_o[0]) / 0.5
    q_object = hermite(t, q_o, np.tile(rate, (2, 1)))
    q_hand = hermite(t, q_o + [0.01, 0.0, np.pi], np.tile(rate, (2, 1)))
    lqr = design_slide_lqr(NominalMotion(q_object, q_hand), PinchGraspParams(), (0.1, 0.3),
                           dt=DT, error_scale=1e-3, effort=1.0, angle_length=0.03,
                           terminal_weight=20.0, speed_floor=0.1)
    assert not lqr.active.any() and np.all(np.isfinite(lqr.gains))
