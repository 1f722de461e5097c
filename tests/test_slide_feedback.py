"""Tests of the slide feedback system (hardware_sim/pinch/slide_feedback.py)."""

import math

import numpy as np
import pytest

from drake_slide.params import ArmLimits
from hardware_sim.common.controller import PLANAR_JOINT_INDICES, hold_trajectory
from hardware_sim.common.models import planar_wam_positions
from hardware_sim.common.vision import ESTIMATE_LAYOUT, ESTIMATE_SIZE
from hardware_sim.pinch.models import exact_arm3r
from hardware_sim.pinch.scenario import SlideFeedbackConfig
from hardware_sim.pinch.slide_feedback import FEEDBACK_STATE, SlideFeedback
from planning.pinch.plan import hermite

STATE_SIZE = max(v.stop if isinstance(v, slice) else v + 1 for v in FEEDBACK_STATE.values())
PERIOD = 0.002
Q146 = np.array([0.3, 1.6, -0.4])  # a mid-workspace configuration of joints 1, 4, 6
R_PLAN = np.array([-0.005, -0.01, math.radians(170.0)])
SLIDE = (0.1, 0.3)  # planned sliding interval (plan clock = station clock here) [s]


def _system(**config):
    arm = exact_arm3r()
    q0 = planar_wam_positions(Q146)
    system = SlideFeedback(arm=arm, config=SlideFeedbackConfig(enabled=True, **config),
                           period=PERIOD, q0=q0)
    t = np.array([0.0, 1.0])
    r_plan = hermite(t, np.tile(R_PLAN, (2, 1)), np.zeros((2, 3)))
    system.set_plan(hold_trajectory(q0), r_f_B=r_plan, t_plan0=0.0, slide=SLIDE)
    return system, arm


def _inputs(arm, t, r_est, *, stale=False, raw_age=0.001):
    """Encoders at Q146 at rest, and an estimate vector putting the object so that the
    measured r_f^B is ``r_est`` (CAF and raw parts alike)."""
    wam = np.zeros(14)
    wam[list(PLANAR_JOINT_INDICES)] = Q146
    hand = np.asarray(arm.forward_kinematics(Q146), float)
    theta_o = hand[2] - r_est[2]
    c, s = math.cos(theta_o), math.sin(theta_o)
    p_o = hand[:2] - np.array([c * r_est[0] - s * r_est[1], s * r_est[0] + c * r_est[1]])
    pose = [p_o[0], p_o[1], 0.0, 0.0, 0.0, theta_o]
    estimate = np.zeros(ESTIMATE_SIZE)
    estimate[ESTIMATE_LAYOUT["t_query"]] = t
    estimate[ESTIMATE_LAYOUT["pose"]] = pose
    estimate[ESTIMATE_LAYOUT["stale"]] = 1.0 if stale else 0.0
    estimate[ESTIMATE_LAYOUT["age"]] = 0.06 if stale else 0.001
    estimate[ESTIMATE_LAYOUT["samples"]] = 10
    estimate[ESTIMATE_LAYOUT["raw_t_arrival"]] = t - raw_age + 0.3e-3
    estimate[ESTIMATE_LAYOUT["raw_t_sample"]] = t - raw_age
    estimate[ESTIMATE_LAYOUT["raw_pose"]] = pose
    return wam, estimate


@pytest.mark.parametrize("use_raw_vision", [True, False])
def test_no_error_no_correction(use_raw_vision):
    system, arm = _system(use_raw_vision=use_raw_vision)
    x = np.zeros(STATE_SIZE)
    for k in range(int(0.2 / PERIOD)):
        t = 0.05 + k * PERIOD
        x = system.step(t, x, *_inputs(arm, t, R_PLAN))
    np.testing.assert_allclose(x[FEEDBACK_STATE["dq"]], 0.0, atol=1e-9,
                               err_msg="an estimate on the plan must not move the hand")
    assert x[FEEDBACK_STATE["ticks_active"]] > 0.5 * 0.2 / PERIOD
    assert x[FEEDBACK_STATE["ticks_stale"]] == 0


def test_correction_moves_the_hand_toward_the_plan_and_is_saturated_at_table_4_1():
    system, arm = _system()
    limits = ArmLimits()
    x = np.zeros(STATE_SIZE)
    # Object measured 3 mm short of the plan along body y throughout the slide.
    r_est = R_PLAN - np.array([0.0, 0.003, 0.0])
    t = SLIDE[0] + 0.01
    x = system.step(t, x, *_inputs(arm, t, r_est))
    u = x[FEEDBACK_STATE["u"]]
    jac = arm.jacobian(Q146)
    hand_acc = jac @ u
    # The wanted hand acceleration is R(theta_o) [0, +w^2 3 mm] (more relative +y).
    theta_o = float(arm.forward_kinematics(Q146)[2]) - R_PLAN[2]
    wanted = 25.0 ** 2 * 0.003 * np.array([-math.sin(theta_o), math.cos(theta_o)])
    np.testing.assert_allclose(hand_acc[:2], wanted, rtol=1e-6, atol=1e-9,
                               err_msg="PD law a^B = w^2 e, rotated to world axes")
    # A huge error: the correction is scaled down to the acceleration limits, counted.
    r_far = R_PLAN - np.array([0.0, 0.5, 0.0])
    x = system.step(t + PERIOD, np.zeros(STATE_SIZE), *_inputs(arm, t + PERIOD, r_far))
    u = x[FEEDBACK_STATE["u"]]
    assert x[FEEDBACK_STATE["ticks_saturated"]] == 1
    assert np.all(u <= limits.acceleration_max + 1e-9) and np.all(
        u >= limits.acceleration_min - 1e-9), u
    assert np.any(np.isclose(np.abs(u), limits.acceleration_max)), \
        f"{u} should reach a Table 4.1 limit"
    # Its direction is kept (scaled, not clipped per joint): parallel to J^-1 a_wanted.
    unsaturated = u
    direction = np.linalg.solve(jac, np.array([-math.sin(theta_o), math.cos(theta_o), 0.0]))
    cosine = float(unsaturated @ direction / np.linalg.norm(unsaturated)
                   / np.linalg.norm(direction))
    assert cosine == pytest.approx(1.0, abs=1e-6), cosine


@pytest.mark.parametrize("path", ["active set", "lsq_linear fallback"])
def test_task_saturation_is_the_weighted_least_squares_optimum_inside_the_limits(
        path, monkeypatch):
    """feedback.saturation: task. Checked by the optimum's own conditions (KKT), not by
    the solver that made it: at the returned u the gradient of |W^1/2 J (u - u_req)|^2
    vanishes on the joints strictly inside their bounds and points out of the box on
    those at a bound; the result is never farther from the request than the common
    scale's, and a request inside the limits is returned unchanged and not counted.
    Both solvers: the plain-float active-set steps and scipy's fallback."""
    import hardware_sim.pinch.slide_feedback as feedback
    from hardware_sim.pinch.slide_feedback import _bounds, _saturated, _saturated_task

    if path != "active set":
        monkeypatch.setattr(feedback, "_active_set_guess", lambda *args: None)
    rng = np.random.default_rng(3)
    arm = exact_arm3r()
    limits = ArmLimits()
    lists = tuple(np.asarray(v, float).tolist() for v in (
        limits.acceleration_min, limits.acceleration_max, limits.velocity_min,
        limits.velocity_max))
    weights = (1.0, 1.0, 0.12 ** 2)
    better = 0
    for _ in range(200):
        q = Q146 + rng.normal(scale=0.3, size=3)
        jac = arm.jacobian(q)
        a_ref = (rng.uniform(-0.95, 0.95, 3) * limits.acceleration_max).tolist()
        v_ref = (rng.uniform(-0.9, 0.9, 3) * limits.velocity_max).tolist()
        dqd = [0.0, 0.0, 0.0]
        u_req = (rng.normal(size=3) * np.array([20.0, 80.0, 150.0])
                 * rng.choice([1.0, 10.0])).tolist()
        x = np.zeros(STATE_SIZE)
        u = np.array(_saturated_task(u_req, a_ref, v_ref, dqd, PERIOD, lists, x,
                                     jac.tolist(), weights))
        lows, highs = (np.array(b) for b in _bounds(a_ref, v_ref, dqd, PERIOD, lists))
        assert np.all(u >= lows - 1e-9) and np.all(u <= highs + 1e-9)
        h = jac.T @ np.diag(weights) @ jac
        grad = h @ (u - np.array(u_req))
        scale_g = np.abs(h).max() * (1.0 + np.abs(u_req).max())
        for j in range(3):
            if lows[j] + 1e-9 < u[j] < highs[j] - 1e-9:
                assert abs(grad[j]) <= 1e-7 * scale_g, (j, grad, u, lows, highs)
            elif abs(u[j] - lows[j]) <= 1e-9:
                assert grad[j] >= -1e-7 * scale_g, (j, grad)
            else:
                assert grad[j] <= 1e-7 * scale_g, (j, grad)
        inside = bool(np.all(np.array(u_req) >= lows) and np.all(np.array(u_req) <= highs))
        assert x[FEEDBACK_STATE["ticks_saturated"]] == (0 if inside else 1)
        if inside:
            np.testing.assert_array_equal(u, u_req)
        scaled = np.array(_saturated(u_req, a_ref, v_ref, dqd, PERIOD, lists, np.zeros(
            STATE_SIZE)))
        cost = float((u - u_req) @ h @ (u - u_req))
        cost_scaled = float((scaled - u_req) @ h @ (scaled - u_req))
        assert cost <= cost_scaled * (1 + 1e-9) + 1e-12
        better += cost < 0.99 * cost_scaled
    assert better > 50, f"the task saturation beat the common scale in only {better} of 200"


def test_saturation_refuses_an_unknown_mode():
    with pytest.raises(ValueError, match="feedback.saturation = 'clip' breaks"):
        SlideFeedbackConfig(saturation="clip").validate("feedback")
    with pytest.raises(ValueError, match="feedback.saturation_length"):
        SlideFeedbackConfig(saturation_length=0.0).validate("feedback")


@pytest.mark.parametrize("use_raw_vision", [True, False])
def test_stale_estimate_falls_back_to_the_open_loop_plan(use_raw_vision):
    system, arm = _system(use_raw_vision=use_raw_vision)
    x = np.zeros(STATE_SIZE)
    r_est = R_PLAN - np.array([0.0, 0.003, 0.0])
    t = SLIDE[0] + 0.01
    for k in range(5):  # closed loop builds a correction
        x = system.step(t + k * PERIOD, x, *_inputs(arm, t + k * PERIOD, r_est))
    assert x[FEEDBACK_STATE["closed"]] == 1.0
    dq, dqd = x[FEEDBACK_STATE["dq"]].copy(), x[FEEDBACK_STATE["dqd"]].copy()
    t_stale = t + 5 * PERIOD
    x = system.step(t_stale, x, *_inputs(arm, t_stale, r_est, stale=True, raw_age=0.05))
    assert x[FEEDBACK_STATE["ticks_stale"]] == 1
    assert x[FEEDBACK_STATE["fallbacks"]] == 1
    assert x[FEEDBACK_STATE["closed"]] == 0.0
    # Open loop: the correction decays toward the plan (critically damped at 6 rad/s).
    expected = -36.0 * dq - 12.0 * dqd
    np.testing.assert_allclose(x[FEEDBACK_STATE["u"]], expected, rtol=1e-9, atol=1e-12,
                               err_msg="stale: decay law, not the PD")
    # Outside the window nothing is counted, and the correction is brought to rest where
    # it is (its rate damped at 2 x 6 /s, its offset kept): returning the hand to the plan
    # after the slide turned the sticking object with it (issue 14, measured).
    t_after = SLIDE[1] + 1.0
    x2 = system.step(t_after, x, *_inputs(arm, t_after, r_est))
    assert x2[FEEDBACK_STATE["ticks_stale"]] == 1 and x2[FEEDBACK_STATE["ticks_active"]] == 5
    np.testing.assert_allclose(x2[FEEDBACK_STATE["u"]], -12.0 * x[FEEDBACK_STATE["dqd"]],
                               rtol=1e-9, atol=1e-12, err_msg="after the window: rate only")
    for k in range(1, 1500):  # 3 s: the rate dies out, the offset stays
        x2 = system.step(t_after + k * PERIOD, x2,
                         *_inputs(arm, t_after + k * PERIOD, r_est))
    assert np.abs(x2[FEEDBACK_STATE["dqd"]]).max() < 1e-9
    assert np.abs(x2[FEEDBACK_STATE["dq"]]).max() > 1e-6
    assert np.all(np.abs(x2[FEEDBACK_STATE["dq"]] - x[FEEDBACK_STATE["dq"]])
                  <= np.abs(x[FEEDBACK_STATE["dqd"]]) / 12.0 + 1e-12)


def test_ramp_stop_brakes_the_correction_at_a_constant_deceleration_by_its_time():
    # feedback.stop_profile: ramp. After the window (slide end + stop_time) the
    # correction's rate falls linearly to zero over 1 / decay_frequency (at most to the
    # plan's end + stop_ramp_after_end): the exponential's stopping distance at half its
    # peak deceleration, 2 decay_frequency |rate| at once (which slipped the sticking
    # grasp, issue 14).
    r_est = R_PLAN - np.array([0.0, 0.003, 0.0])
    plan_end, after = 0.45, 0.08
    runs = {}
    for profile, ramp_time in (("exponential", None), ("ramp", None), ("long ramp", 1.0)):
        arm = exact_arm3r()
        q0 = planar_wam_positions(Q146)
        system = SlideFeedback(arm=arm, config=SlideFeedbackConfig(
            enabled=True, stop_profile=profile.removeprefix("long "),
            stop_ramp_after_end=after, stop_ramp_time=ramp_time), period=PERIOD, q0=q0)
        t_plan = np.array([0.0, 1.0])
        system.set_plan(hold_trajectory(q0), r_f_B=hermite(
            t_plan, np.tile(R_PLAN, (2, 1)), np.zeros((2, 3))), t_plan0=0.0, slide=SLIDE,
            end=plan_end)
        x = np.zeros(STATE_SIZE)
        rows = []
        for k in range(int(0.45 / PERIOD)):
            t = SLIDE[0] + 0.01 + k * PERIOD
            x = system.step(t, x, *_inputs(arm, t, r_est))
            rows.append((t, *x[FEEDBACK_STATE["dqd"]], *x[FEEDBACK_STATE["u"]]))
        runs[profile] = np.array(rows)
    window_end = SLIDE[1] + SlideFeedbackConfig().stop_time
    t_rest = min(window_end + 1.0 / 6.0, plan_end + after)  # decay_frequency 6 rad/s
    assert t_rest < plan_end + after  # the distance cap acts here (the plan's end later)
    for profile, rows in runs.items():
        t, dqd, u = rows[:, 0], rows[:, 1:4], rows[:, 4:7]
        first = int(np.argmax(t > window_end + 1e-12))
        rate0 = dqd[first - 1]
        assert np.abs(rate0).max() > 1e-3, "the slide built no correction rate"
        after_window = slice(first, None)
        peak = np.abs(u[after_window]).max(axis=0)
        if profile == "exponential":
            np.testing.assert_allclose(u[first], -12.0 * rate0, rtol=1e-9)
            exp_peak = peak
            continue
        if profile == "long ramp":  # stop_ramp_time 1 s: capped at the plan's end + after
            end = plan_end + after
            np.testing.assert_allclose(u[first], -rate0 / (end - t[first]), rtol=1e-6)
            np.testing.assert_allclose(dqd[t >= end - 1e-12], 0.0, atol=1e-12)
            continue
        # The ramp: u = -rate0 / (t_rest - t_first) on every tick until t_rest.
        braking = (t > window_end + 1e-12) & (t < t_rest - PERIOD - 1e-12)
        expected = -rate0 / (t_rest - t[first])
        np.testing.assert_allclose(u[braking], np.tile(expected, (braking.sum(), 1)),
                                   rtol=1e-6, atol=1e-12)
        # the rate is zero from t_rest on, and the peak is the constant one
        np.testing.assert_allclose(dqd[t >= t_rest - 1e-12], 0.0, atol=1e-12)
        np.testing.assert_allclose(peak, np.abs(expected), rtol=1e-6)
        np.testing.assert_allclose(exp_peak / peak, 12.0 * (t_rest - t[first]), rtol=1e-6)
        assert np.all(peak < 0.55 * exp_peak), (peak, exp_peak)
        # the same stopping distance as the exponential's, rate0 / 12 (to the tick)
        dq_added = np.sum(dqd[first:], axis=0) * PERIOD
        np.testing.assert_allclose(dq_added, rate0 / 12.0, rtol=0.03)
    # the ramp is refused past the executor's settle time (the result is measured then)
    from hardware_sim.pinch.scenario import load_scenario

    with pytest.raises(ValueError, match="feedback.stop_ramp_after_end = 0.2 s breaks "
                                         "'< executor.settle_time = 0.1 s'"):
        load_scenario(scenario_text="{feedback: {stop_profile: ramp, "
                                    "stop_ramp_after_end: 0.2}}")
    with pytest.raises(ValueError, match="feedback.stop_profile = 'linear' breaks"):
        SlideFeedbackConfig(stop_profile="linear").validate("feedback")


@pytest.mark.parametrize("profile", ["exponential", "ramp"])
def test_the_correction_is_braked_short_of_a_joint_stop(profile):
    # After a slide the correction's offset is kept, so it adds to wherever the plan ends:
    # a rate toward joint 6's stop (-1.6 rad) with a plan ending 0.1 rad from it must be
    # braked (counted) so the joint stays _POSITION_MARGIN inside; far from the stops the
    # same state is braked exactly as the profile says, and nothing is counted.
    from hardware_sim.pinch.slide_feedback import _POSITION_MARGIN

    limits = ArmLimits()
    results = {}
    for q6, guard in ((-1.50, True), (0.0, True), (-1.50, False)):
        arm = exact_arm3r()
        q146 = np.array([Q146[0], Q146[1], q6])
        q0 = planar_wam_positions(q146)
        system = SlideFeedback(arm=arm, config=SlideFeedbackConfig(
            enabled=True, stop_profile=profile, joint_stop_guard=guard), period=PERIOD,
            q0=q0)
        t_plan = np.array([0.0, 1.0])
        system.set_plan(hold_trajectory(q0), r_f_B=hermite(
            t_plan, np.tile(R_PLAN, (2, 1)), np.zeros((2, 3))), t_plan0=0.0, slide=SLIDE,
            end=0.6)
        x = np.zeros(STATE_SIZE)
        x[FEEDBACK_STATE["dqd"]] = [0.0, 0.0, -1.0]  # toward the stop, after the window
        x[FEEDBACK_STATE["plan_id"]] = system._plan_id
        total, us = [], []
        t0 = SLIDE[1] + 0.1
        for k in range(int(0.5 / PERIOD)):
            t = t0 + k * PERIOD
            x = system.step(t, x, *_inputs(arm, t, R_PLAN))
            total.append(q6 + x[FEEDBACK_STATE["dq"]][2])
            us.append(x[FEEDBACK_STATE["u"]][2])
        results[q6, guard] = (np.array(total), np.array(us),
                              int(x[FEEDBACK_STATE["ticks_position_limited"]]))
    total, us, count = results[-1.50, True]
    assert count > 0
    assert total.min() >= limits.position_min[2] + _POSITION_MARGIN - 1e-3, total.min()
    assert np.abs(us).max() <= limits.acceleration_max[2] + 1e-9  # at most Table 4.1
    off_total, _, off_count = results[-1.50, False]  # joint_stop_guard: false
    assert off_count == 0 and off_total.min() < limits.position_min[2] + _POSITION_MARGIN
    far_total, far_us, far_count = results[0.0, True]
    assert far_count == 0
    # unguarded the same rate travels farther than the 0.05 rad of room (ramp 0.058 rad)
    assert far_total.min() < -0.055
    if profile == "exponential":
        assert far_us[0] == pytest.approx(12.0)  # -2 decay_frequency x the rate


def test_bad_config_is_refused():
    with pytest.raises(ValueError, match="natural_frequency"):
        SlideFeedbackConfig(natural_frequency=-1.0).validate("feedback")


@pytest.mark.slow
def test_station_feedback_runs_at_500_hz_and_falls_back_during_a_vision_dropout():
    import dataclasses

    from hardware_sim.pinch.executor import StationExecutor
    from hardware_sim.pinch.hand_motion import minimum_jerk_hand_motion, plan_from_hand_motion
    from hardware_sim.pinch.scenario import load_scenario

    # Markers occluded for 60 ms inside the feedback window (the plan starts after the
    # executor's 50 ms initial settle; its "slide" is [0.1, 0.2] s on the plan's clock).
    scenario = load_scenario(scenario_text="{feedback: {enabled: true}, vision: {occlusions: "
                                           "[{start: 0.2, end: 0.26}]}}")
    executor = StationExecutor(scenario=scenario)
    assert executor.station.feedback is not None
    motion = minimum_jerk_hand_motion(start=scenario.initial.hand.pose,
                                      delta=[0.01, 0.005, 0.0], duration=0.3)
    plan = plan_from_hand_motion(motion, r_f_B=scenario.initial.grasp.r_f_B, arm=exact_arm3r())
    plan = dataclasses.replace(plan, phase_times=np.array([0.1, 0.1, 0.1]))
    result = executor.execute(plan)
    assert result.success, result.reason
    report = result.feedback
    assert report is not None and report.rate_hz == pytest.approx(500.0)
    window = 0.1 + scenario.feedback.lead_time + scenario.feedback.stop_time
    ticks = report.ticks_active + report.ticks_stale
    # Every 2 ms tick of the window is either closed loop or a counted fallback tick
    # (+-1 tick: the window's ends fall on ticks, the "before the slide" ticks only average).
    lead_ticks = round(scenario.feedback.lead_time / 0.002)
    assert abs(ticks + lead_ticks - window / 0.002) <= 2 + lead_ticks, (ticks, window)
    assert report.fell_back and report.fallbacks >= 1, report
    # 60 ms dropout minus the 20 ms age limit: about 20 stale ticks.
    assert 10 <= report.ticks_stale <= 35, report
    assert report.ticks_saturated == 0, report
    # The grasp sticks under this gentle motion; the feedback must not disturb it.
    r = result.trace.r_f_B
    assert np.linalg.norm(r[-1, :2] - r[0, :2]) < 3e-4, (r[0], r[-1])


def test_float_kinematics_match_the_arm_model():
    from hardware_sim.pinch.slide_feedback import _kinematics

    arm = exact_arm3r()
    rng = np.random.default_rng(5)
    for _ in range(5):
        q, qd = rng.uniform(-1.0, 1.0, 3), rng.uniform(-2.0, 2.0, 3)
        pose, jac, jac_dot = _kinematics(arm, q, qd)
        np.testing.assert_allclose(pose, arm.forward_kinematics(q), atol=1e-12,
                                   err_msg="hand pose")
        np.testing.assert_allclose(jac, arm.jacobian(q), atol=1e-12, err_msg="Jacobian")
        np.testing.assert_allclose(jac_dot, arm.jacobian_dot(q, qd), atol=1e-12,
                                   err_msg="Jacobian rate")


def test_float_solve_matches_numpy_and_refuses_a_singular_jacobian():
    from hardware_sim.pinch.slide_feedback import _solve3

    arm = exact_arm3r()
    rng = np.random.default_rng(6)
    for _ in range(200):
        # Jacobians over the arm's range (last row 1 1 1) and general matrices, every
        # pivot order.
        m = arm.jacobian(rng.uniform(-2.5, 2.5, 3)) if rng.random() < 0.5 else \
            rng.normal(size=(3, 3))
        b = rng.normal(size=3)
        np.testing.assert_allclose(_solve3(m.tolist(), b.tolist()), np.linalg.solve(m, b),
                                   rtol=1e-9, atol=1e-12)
    with pytest.raises(np.linalg.LinAlgError):
        _solve3([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [1.0, 1.0, 1.0]], [1.0, 2.0, 3.0])


def test_a_new_plan_starts_without_the_old_correction():
    # The executor starts the next reference from the command in force (the old
    # reference plus the correction), so the feedback must not add that correction a
    # second time: counted twice it was a reference step of centimetres at the start of
    # the next approach (second regrasps with feedback ended 10-16 mm off; measured).
    system, arm = _system()
    context = system.CreateDefaultContext()
    r_est = R_PLAN - np.array([0.0, 0.003, 0.0])
    x = np.zeros(STATE_SIZE)
    for k in range(40):  # build a correction during the slide
        t = SLIDE[0] + 0.01 + k * PERIOD
        x = system.step(t, x, *_inputs(arm, t, r_est))
    assert np.linalg.norm(x[FEEDBACK_STATE["dq"]]) > 1e-4
    context.SetDiscreteState(x)
    context.SetTime(t)
    moved = planar_wam_positions(Q146) + system.correction(context)
    np.testing.assert_allclose(system.correction(context)[list(PLANAR_JOINT_INDICES)],
                               x[FEEDBACK_STATE["dq"]])
    t_plan = np.array([0.0, 1.0])
    system.set_plan(hold_trajectory(moved), r_f_B=hermite(
        t_plan, np.tile(R_PLAN, (2, 1)), np.zeros((2, 3))), t_plan0=t + 0.5, slide=SLIDE)
    wam, estimate = _inputs(arm, t, R_PLAN)
    system.wam_state_input.FixValue(context, wam)
    system.estimate_input.FixValue(context, estimate)
    out = system.GetOutputPort("state_desired").Eval(context)
    np.testing.assert_allclose(out[:7], moved, atol=1e-12,
                               err_msg="the old correction is added again")
    np.testing.assert_allclose(system.correction(context), 0.0)
    x_new = system.step(t + PERIOD, x, wam, estimate)  # first tick of the new plan
    np.testing.assert_allclose(x_new[FEEDBACK_STATE["dq"]], 0.0, atol=1e-12)
    assert x_new[FEEDBACK_STATE["max_correction_xy"]] == 0.0  # extremes are per plan


def test_frame_counter_stamps_raw_samples_at_their_capture_time():
    # Frames captured at k / 360 s (camera clock 0.7 s behind the host clock) arrive
    # after a delay of 0.1-3 ms (jitter) or 20 ms (a spike): stamped by arrival minus the
    # mean delay the stamp is off by up to the jitter; the frame clock fits the offset to
    # the fastest arrivals and stamps every frame within the smallest delay.
    system, arm = _system(use_raw_vision=True, vision_stamp="frame_counter")
    arrival_only, _ = _system(use_raw_vision=True)
    rng = np.random.default_rng(4)
    x = np.zeros(STATE_SIZE)
    rate, offset = 360.0, 0.7
    errors, errors_arrival = [], []
    for k in range(400):
        delay = 20e-3 if k % 97 == 13 else rng.uniform(0.1e-3, 3e-3)
        capture = k / rate
        t = capture + offset + delay  # the tick that sees the frame first
        _, estimate = _inputs(arm, t, R_PLAN)
        estimate[ESTIMATE_LAYOUT["raw_t_arrival"]] = capture + offset + delay
        estimate[ESTIMATE_LAYOUT["raw_index"]] = k
        x = system.step(t, x, np.zeros(14), estimate)
        if k >= 50:  # after the offset has seen some fast frames
            errors.append(system._measurement(t, x, estimate, np.zeros(3), np.zeros(3))[0]
                          - (capture + offset))
            errors_arrival.append(arrival_only._measurement(
                t, x, estimate, np.zeros(3), np.zeros(3))[0] - (capture + offset))
    errors, errors_arrival = np.abs(errors), np.abs(errors_arrival)
    # The stamp is late by the smallest delay seen so far (>= 0.1 ms here), which falls
    # toward 0.1 ms as frames come in.
    assert errors.max() < 0.5e-3 and errors[-1] < 0.12e-3, (errors.max(), errors[-1])
    assert np.percentile(errors_arrival, 90) > 2e-3 and errors_arrival.max() > 19e-3
    with pytest.raises(ValueError, match="vision_stamp"):
        SlideFeedbackConfig(vision_stamp="capture").validate("feedback")
