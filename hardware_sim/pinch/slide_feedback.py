"""Feedback of r_f^B during the slide (thesis ch. 4 open topic 5): :class:`SlideFeedback`.

The thesis executes each regrasp open loop and corrects only between regrasps
(Sec. 4.7.2). This Drake ``LeafSystem`` sits between the joint reference and the WAM
controller (it *is* the controller's reference, ``reference_input=True``) and, during
the planned sliding phase and ``stop_time`` after it, corrects the hand motion from the
500 Hz estimate of r_f^B toward the planned r_f^B(t).

**Law.** While the object slides, its acceleration is the friction's (Eqs. 4.10, 4.16),
fixed in magnitude and along the relative velocity; a friction k = mu / mu_plan times
the planner's gives k q_o_ddot,plan(t), so the hand must do q_f_ddot,plan +
(k - 1) q_o_ddot,plan for r_f^B to follow the plan (Eq. 4.17: the relative acceleration
follows the hand's one for one while sliding). The law has two parts, in world axes:

* **friction-scale feed-forward** delta_hat q_o_ddot,plan(t), with delta_hat the
  least-squares fit (shrunk toward 0 with prior std ``friction_scale_prior_std``) of
  e_w(t) - e_w(T1) + C(t) = delta D(t), where e_w is the r_f^B error in world axes, C the
  hand correction applied so far (J dq) and D(t) = q_o,plan(t) - q_o,plan(T1) -
  qdot_o,plan(T1) (t - T1) the planned object motion's double integral (the object's
  deviation from the plan is delta D while sliding); the angle enters scaled by
  ``angle_length``;
* a **PD** on the body-frame error e = r_f^B,plan(t) - r_f^B,est(t) for the rest,
  a^B = w^2 e + 2 zeta w de/dt (de/dt a first-order filtered finite difference),
  dq_f_ddot = [R(theta_o) a^B_xy, a^B_theta] (Eqs. 4.18-4.20).

The feed-forward acts in [T1, T1 + T2] (the planned slide), the PD until ``stop_time``
after it; the sum is mapped to WAM joints 1, 4, 6 by the 3R Jacobian,
u = J(q)^-1 (dq_f_ddot - Jdot dq_dot), and integrated into a joint correction
(dq, dq_dot) added to the plan's reference (q_d, v_d, qdd_d) -- the computed-torque
controller feeds qdd_d forward. Whenever the estimate is stale inside the window, the
correction decays back to the open-loop plan (critically damped at ``decay_frequency``).
After the window the correction is brought to rest where it is (its rate damped at
2 ``decay_frequency``, its offset kept; the next plan starts from the command in force):
returning the hand to the plan after the slide turned the now sticking object with it
(measured at true mu 0.17 from a seeded start: +22.9 deg after the first regrasp with the
return, +13.5 deg without; no case of six got worse by more than 0.1 mm / 0.1 deg).
With ``stop_profile: ramp`` the rate is instead braked at a constant deceleration over
1 / ``decay_frequency`` (the exponential's stopping distance, so the same offset; at most
until ``stop_ramp_after_end`` past the plan's end): half the exponential's peak, which
comes at once (2 ``decay_frequency`` = 12/s times a rate of up to 0.6 m/s after a TVLQR
slide, 7 m/s^2 on top of the plan's own stop) and slipped the sticking grasp in the stop
phase (traced at true mu 0.13: +17 deg). A longer ramp (``stop_ramp_time``, at most to
``stop_ramp_after_end`` past the plan's end) lowers the peak more but grows the offset
with it: before the joint-stop guard below, after one TVLQR slide at 0.13 it drove joint 6
1.2 rad past the plan, into its stop at -1.6 rad, and flung the object (traced).

**Limits.** The correction acceleration u is scaled down (its direction kept, so the
hand correction keeps its task-space direction) until the *total* joint acceleration
(plan + correction) is within the Table 4.1 limits and the total velocity at the next
tick within the velocity limits; when the plan alone is beyond a limit the offending
joints are clipped. With ``saturation: task`` the correction is instead the one within
those per-joint bounds whose hand acceleration is nearest the requested one (a 3-joint
bounded least squares, :func:`_saturated_task`): on the station joint 1 (12 rad/s^2,
2 rad/s) is the joint at its limit in the first regrasps' slides (the plan already uses
0.84-0.92 of it there), and the common scale then cut the whole correction to ~5 %.
Every tick that scales or clips is counted.

**Joint stops** (``joint_stop_guard``, on by default). Then, per joint, a correction rate
toward the joint's mechanical stop is cut to sqrt(2 a d), d the room between the stop
(less 0.05 rad) and the reference's extreme over the rest of the reference plus the
offset, a half the Table 4.1 acceleration (:func:`_position_guarded`); each tick that cuts
is counted (``ticks_position_limited``). The correction's offset stays after the slide and
adds to wherever the plan ends: with plans 0.05 rad from the stops the second regrasps'
plans of the issue-14 grid ended at joint 6's +-1.6 rad less that, and the correction
reached the stop -- mostly late in the stop phase, but one first regrasp (seed 1, start
seeded0, true mu 0.13) hit it mid-stop and ended 21 mm / 21 deg off. The guard alone cuts in
12 of 100 executions and its braking slips the grasp there too (mean after two 1.49 ->
1.70 mm); so with the feedback on the station plans keep 0.25 rad from the stops
(``planning.position_margin``, FEEDBACK_POSITION_MARGIN), which left the guard idle in
200 executions (README, issue 14, "The correction after the slide, and the joint stops").

**Rate and latency.** One periodic discrete update at ``controller.period`` (500 Hz).
At tick t_k it reads the CAF estimate (computed at t_{k-1} for t_{k-1}; Drake updates
all systems from the same pre-update state) with the hand pose from the encoders at
t_{k-1} (kept in the state, so both are at the same time), and stores the correction
valid at t_{k+1}; the controller samples it at t_{k+1} and the plant applies the torque
from the next plant step. Budget: 2 ms (estimate tick) + 2 ms (this tick) + 1 ms (plant
step) = 5 ms from the estimate's time to the torque, on top of the CAF's prediction
error and the vision transport delay (0.3 ms mean) it compensates. Cost per tick:
``drake-slide bench --only slide_feedback.tick``.

**Stale estimate.** When the filter flags the estimate stale, or it is older than
``max_estimate_age``, or not finite, the tick does not use it: inside the window the
correction decays toward the open-loop plan, the tick is counted as stale and
``fallbacks`` counts the switches from closed to open loop; the executor reports them.

**Law tvlqr** (``feedback.law``). In the planned slide, where the planned relative speed
is at least ``lqr_speed_floor``, the PD is replaced by u = -K(t) [z_hat, h]: the gains of
a time-varying LQR on the sliding dynamics linearised about the plan
(:mod:`hardware_sim.pinch.slide_lqr`, designed in :meth:`SlideFeedback.set_plan`), h the
hand's deviation from the plan (encoders), z_hat a Kalman estimate of the object's
deviation and of a bias on its acceleration (:meth:`SlideFeedback._lqr_acceleration`).
The feed-forward, the stop window's PD, the limits and the stale fallback are as above;
a stale tick also restarts the estimator.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.trajectories import PiecewisePolynomial
from scipy.optimize import lsq_linear

from drake_slide.params import ArmLimits, PinchGraspParams
from hardware_sim.common.controller import PLANAR_JOINT_INDICES, hold_trajectory
from hardware_sim.common.vision import ESTIMATE_LAYOUT, ESTIMATE_SIZE
from hardware_sim.pinch.scenario import SlideFeedbackConfig
from hardware_sim.pinch.slide_lqr import NominalMotion, design_slide_lqr
from planning.pinch.arm3r import Arm3R

__all__ = ["FEEDBACK_STATE", "SlideFeedback"]

# Layout of the discrete state vector.
FEEDBACK_STATE = {
    "dq": slice(0, 3),  # joint correction (joints 1, 4, 6) valid at the next tick [rad]
    "dqd": slice(3, 6),  # its rate [rad/s]
    "u": slice(6, 9),  # correction acceleration of the last tick [rad/s^2]
    "hand_prev": slice(9, 12),  # hand pose from the encoders at the last tick [m, m, rad]
    "e_prev": slice(12, 15),  # r_f^B error at the last used estimate [m, m, rad]
    "edot": slice(15, 18),  # filtered error rate [m/s, m/s, rad/s]
    "have_prev": 18,  # 1 when hand_prev / e_prev are valid
    "closed": 19,  # 1 when the last tick used the estimate (closed loop)
    "ticks_active": 20,  # ticks that used the estimate
    "ticks_saturated": 21,  # ticks whose correction a rate limit clipped
    "ticks_stale": 22,  # ticks in the window without a usable estimate
    "fallbacks": 23,  # switches from closed loop to open loop inside the window
    "max_error_xy": 24,  # largest |e_xy| used [m]
    "max_correction_xy": 25,  # largest |hand correction| (dq mapped by J) [m]
    "e0": slice(26, 29),  # mean world-axes error before the slide (the fit's offset)
    "n0": 29,  # samples in that mean
    "fit_num": 30,  # sum of (e_w - e0 + C) . D
    "fit_den": 31,  # sum of D . D
    "delta": 32,  # delta_hat, the friction scale error of the feed-forward [-]
    "t_last": 33,  # time of the last measurement used [s]
    "r_ema": slice(34, 37),  # low-passed r_f^B estimate (time constant 10 ms)
    "r_hold": slice(37, 40),  # r_f^B held in the sticking phases
    "phase": 40,  # 0 before the slide, 1 slide window, 2 after it (r_hold latched)
    "plan_id": 41,  # the plan the per-plan entries (_PER_PLAN) belong to
    "n_hold": 42,  # samples averaged into r_hold before the slide
    "clock_offset": 43,  # min over frames of (arrival - frame number / rate) [s]
    "have_offset": 44,  # 1 once clock_offset holds a frame
    # law tvlqr: the Kalman filter of the object's deviation from the plan,
    # z = [q_o - q_o,plan, q_o_dot - q_o_dot,plan, acceleration bias] (9, world axes)
    "kf_on": 45,  # 1 once the filter is initialised for this plan's slide
    "kf_h": slice(46, 52),  # the hand's deviation from the plan at the last tick
    "kf_u": slice(52, 55),  # the hand acceleration correction in force (world axes)
    "kf_hu": slice(46, 55),  # both (the estimator's input)
    "kf_z": slice(55, 64),
    "kf_P": slice(64, 145),  # its covariance, 9 x 9 row-major
    "ticks_position_limited": 145,  # ticks whose correction a joint's stop ahead braked
}
_STATE_SIZE = 146
# The TVLQR's estimator (law tvlqr): process noise of the object acceleration [m/s^2
# per sqrt(Hz)] and of its bias (the friction's mismatch, a random walk) [m/s^3 per
# sqrt(Hz)] and the bias' initial std [m/s^2]. Tuned on the analytic model with 1-2 mm
# vision noise (final error < 1.5 mm at mu 0.14-0.19, no rate limits).
_KF_ACCELERATION_NOISE = 0.2
_KF_BIAS_NOISE = 5.0
_KF_BIAS_STD = 0.5
_HOLD_SAMPLES = 10  # r_hold before the slide: the mean of the first samples
# Reset when a plan starts (set_plan): the fit, the phase, the extremes reported per
# plan, and the correction itself (the executor moves what is left of it into the new
# reference, see set_plan).
_PER_PLAN = ("e0", "n0", "fit_num", "fit_den", "delta", "phase", "n_hold", "closed",
             "dq", "dqd", "u", "max_error_xy", "max_correction_xy", "kf_on", "kf_u")
_EMA_TIME = 0.01
# The shortest braking of the correction with stop_profile "ramp" (a window ending at or
# after the plan's end still brakes over this long) [s].
_MIN_RAMP_TIME = 0.05
_COUNTERS = ("ticks_active", "ticks_saturated", "ticks_stale", "fallbacks",
             "ticks_position_limited")
# The correction keeps each joint this far inside its mechanical stop (ArmLimits.position_*)
# beyond the reference's own extreme over the rest of the reference [rad].
_POSITION_MARGIN = 0.05
# ... braking its rate toward the stop at no more than this share of the joint's Table 4.1
# acceleration limit (v <= sqrt(2 a d) with d the room left) [-].
_POSITION_BRAKE_SHARE = 0.5


def _wrap(angle: float) -> float:
    return math.remainder(angle, 2.0 * math.pi)


# The tick works on 3-vectors as Python floats: numpy's per-call overhead (1-20 us a call,
# ~150 calls a tick) was most of the tick's cost, the arithmetic itself being a few hundred
# flops. The TVLQR's 9-state estimator keeps numpy (9 x 9 products). Measured against the
# numpy version (24 Dec, same run, the whole tick through Drake): PD 169 -> 91 us, TVLQR
# 253 -> 184 us; the same to round-off (states within 2e-13 relative over 400 ticks, the
# station's first regrasps at mu 0.13 / 0.17 / 0.21 within 1e-11 mm, both laws), not
# bit for bit (numpy's small products and LAPACK's solve round differently).
def _mv(m, v) -> list:
    """m v for a 3 x 3 m (rows of floats) and a 3-vector v, as a list."""
    v0, v1, v2 = v
    return [r[0] * v0 + r[1] * v1 + r[2] * v2 for r in m]


def _solve3(m, b) -> list:
    """x with m x = b for a 3 x 3 m (rows of floats): Gaussian elimination with partial
    pivoting, unrolled in floats (~2 us; ``numpy.linalg.solve`` ~20 us of call overhead).
    Raises numpy's LinAlgError for a singular m, as that did."""
    r0, r1, r2 = (list(m[0]) + [b[0]], list(m[1]) + [b[1]], list(m[2]) + [b[2]])
    # column 0
    if abs(r1[0]) > abs(r0[0]) and abs(r1[0]) >= abs(r2[0]):
        r0, r1 = r1, r0
    elif abs(r2[0]) > abs(r0[0]):
        r0, r2 = r2, r0
    if r0[0] == 0.0:
        raise np.linalg.LinAlgError("singular 3 x 3 matrix")
    f1, f2 = r1[0] / r0[0], r2[0] / r0[0]
    r1 = [0.0, r1[1] - f1 * r0[1], r1[2] - f1 * r0[2], r1[3] - f1 * r0[3]]
    r2 = [0.0, r2[1] - f2 * r0[1], r2[2] - f2 * r0[2], r2[3] - f2 * r0[3]]
    # column 1
    if abs(r2[1]) > abs(r1[1]):
        r1, r2 = r2, r1
    if r1[1] == 0.0:
        raise np.linalg.LinAlgError("singular 3 x 3 matrix")
    f2 = r2[1] / r1[1]
    d2, b2 = r2[2] - f2 * r1[2], r2[3] - f2 * r1[3]
    if d2 == 0.0:
        raise np.linalg.LinAlgError("singular 3 x 3 matrix")
    x2 = b2 / d2
    x1 = (r1[3] - r1[2] * x2) / r1[1]
    x0 = (r0[3] - r0[1] * x1 - r0[2] * x2) / r0[0]
    return [x0, x1, x2]


def _inverse3(m) -> np.ndarray:
    """The inverse of a 3 x 3 matrix by its adjugate, in Python floats: ~5 us where
    ``numpy.linalg.inv`` costs ~20 us of call overhead (the estimator's update)."""
    (a, b, c), (d, e, f), (g, h, i) = m.tolist()
    co = (e * i - f * h, f * g - d * i, d * h - e * g)
    det = a * co[0] + b * co[1] + c * co[2]
    if det == 0.0:
        raise np.linalg.LinAlgError("singular 3 x 3 matrix")
    return np.array([[co[0], c * h - b * i, b * f - c * e],
                     [co[1], a * i - c * g, c * d - a * f],
                     [co[2], b * g - a * h, a * e - b * d]]) / det


def _saturated(u, a_ref, v_ref, dqd, dt, limits, x) -> list:
    """The correction u scaled (and, where the plan itself is beyond a limit, clipped) so
    that the total acceleration and next tick's total velocity keep the Table 4.1 limits
    (``limits`` = (a_min, a_max, v_min, v_max) as lists; u, a_ref, v_ref, dqd 3-sequences
    of floats); a changed u counts a saturated tick in x. Returns a list."""
    lows, highs = _bounds(a_ref, v_ref, dqd, dt, limits)
    # Largest scale in [0, 1] keeping low <= scale u <= high (0 is inside unless the plan
    # itself is beyond a limit, then those joints are clipped).
    scale = 1.0
    values = list(u)
    for ui, lo_i, hi_i in zip(values, lows, highs):
        if ui > hi_i and hi_i >= 0.0:
            scale = min(scale, hi_i / ui)
        elif ui < lo_i and lo_i <= 0.0:
            scale = min(scale, lo_i / ui)
    clipped = [min(max(scale * ui, lo), hi) for ui, lo, hi in zip(values, lows, highs)]
    if any(abs(c - ui) > 1e-12 for c, ui in zip(clipped, values)):
        x[FEEDBACK_STATE["ticks_saturated"]] += 1
    return clipped


def _position_guarded(u, dq, dqd, dt, ref_lo, ref_hi, stops, x) -> list:
    """The correction u with each joint's correction rate braked where it would carry the
    joint into its mechanical stop: the offset at the next tick (dq + dqd dt + u dt^2 / 2)
    plus the reference's extreme from then on (``ref_lo``, ``ref_hi``) leaves a room d to
    the stop less ``_POSITION_MARGIN`` (``stops`` = (q_min + margin, q_max - margin,
    a_brake) as lists), and a rate toward the stop above sqrt(2 a_brake d) is cut to it
    (zero when d <= 0), decelerating at most 2 a_brake (the Table 4.1 limit) per tick.
    Applied after the Table 4.1 saturation: a stop is harder than a rate limit. A changed
    u counts a position-limited tick in x. Returns a list.

    Why: the correction's offset stays after the window (it is braked where it is), so it
    adds to wherever the plan ends; after a TVLQR slide at true mu 0.21 the plan ended with
    joint 6 at -1.33 rad and the correction's -0.27 rad took it into its stop at -1.6 rad,
    which flung the object 20 mm (traced; the plans are checked against the stops, the
    correction was not)."""
    q_low, q_high, brake = stops
    out = list(u)
    acted = False
    half = 0.5 * dt * dt
    for j in range(3):
        v = dqd[j] + u[j] * dt
        if v == 0.0:
            continue
        offset = dq[j] + dqd[j] * dt + half * u[j]
        room = (q_high[j] - ref_hi[j] - offset) if v > 0.0 else (ref_lo[j] + offset - q_low[j])
        allowed = math.sqrt(2.0 * brake[j] * room) if room > 0.0 else 0.0
        if abs(v) > allowed:
            # ... at no more than the full Table 4.1 limit (2 a_brake) in one tick: entered
            # abruptly, the margin takes the overshoot.
            wanted = (math.copysign(allowed, v) - dqd[j]) / dt
            out[j] = min(max(wanted, -2.0 * brake[j]), 2.0 * brake[j])
            acted = True
    if acted:
        x[FEEDBACK_STATE["ticks_position_limited"]] += 1
    return out


def _bounds(a_ref, v_ref, dqd, dt, limits) -> tuple:
    """Per joint, the interval of correction accelerations that keeps the total
    acceleration (plan + correction) within the Table 4.1 limits and the next tick's
    total velocity within the velocity limits (``limits`` = (a_min, a_max, v_min, v_max));
    where the two conflict (the velocity already beyond its limit), the acceleration
    limit's end that brakes hardest. Two lists of floats."""
    a_min, a_max, v_min, v_max = limits
    lows, highs = [], []
    for j, (ar, vr, vd) in enumerate(zip(a_ref, v_ref, dqd)):
        a_low, a_high = a_min[j] - ar, a_max[j] - ar
        low = max(a_low, (v_min[j] - vr - vd) / dt)
        high = min(a_high, (v_max[j] - vr - vd) / dt)
        if low > high:
            low = min(max(low, a_low), a_high)
            high = low
        lows.append(low)
        highs.append(high)
    return lows, highs


def _saturated_task(u, a_ref, v_ref, dqd, dt, limits, x, jac, weights) -> list:
    """The joint correction within the per-joint bounds of :func:`_bounds` whose hand
    acceleration J u is closest to the requested one J u_req in the weighted norm
    ``weights`` (x, y, theta of the hand; world axes): the box-constrained least squares
    min |W^1/2 J (u - u_req)|^2. Solved by a few active-set steps in plain floats
    (:func:`_active_set_guess`, 13 us a call, exact at its stop by the optimality
    conditions), with scipy's ``lsq_linear`` (method "bvls", 74 us a call measured on the
    same problem, too slow to be the 500 Hz tick's default path) as the fallback when
    those steps do not settle. Unlike
    :func:`_saturated`'s common scale, a joint at its limit (on the station: joint 1,
    12 rad/s^2 and 2 rad/s, already at 0.84-0.92 of them in the plans' slides) no longer
    stops the other two from correcting what they can. A changed u counts a saturated
    tick in x. Returns a list."""
    lows, highs = _bounds(a_ref, v_ref, dqd, dt, limits)
    values = [float(v) for v in u]
    if all(lo <= ui <= hi for ui, lo, hi in zip(values, lows, highs)):
        return values
    x[FEEDBACK_STATE["ticks_saturated"]] += 1
    quick = _active_set_guess(values, lows, highs, jac, weights)
    if quick is not None:
        return quick
    a = np.sqrt(np.asarray(weights, float))[:, None] * np.asarray(jac, float)
    # bvls needs low < high: a joint pinned at one value (conflicting limits) is fixed.
    pinned = [lo == hi for lo, hi in zip(lows, highs)]
    free = [j for j in range(3) if not pinned[j]]
    if not free:
        return list(lows)
    target = a @ np.asarray(values) - a[:, [j for j in range(3) if pinned[j]]] @ np.asarray(
        [lows[j] for j in range(3) if pinned[j]])
    solved = lsq_linear(a[:, free], target, bounds=([lows[j] for j in free],
                                                    [highs[j] for j in free]),
                        method="bvls").x
    out = list(lows)
    for j, v in zip(free, solved.tolist()):
        out[j] = min(max(v, lows[j]), highs[j])
    return out


def _active_set_guess(values, lows, highs, jac, weights):
    """The optimum of :func:`_saturated_task`'s least squares by a few active-set steps
    in plain floats: clamp the joints beyond their bounds, solve for the others; clamp a
    free joint the solve pushes out, release the clamped joint whose gradient points into
    the box most; stop when the optimality conditions hold (every free joint inside,
    every clamped joint's gradient pointing out). None after 8 steps without that (then
    ``lsq_linear`` solves it). Bench: ``slide_feedback.tick_tvlqr_task``."""
    w = weights
    h = [[sum(jac[r][i] * w[r] * jac[r][j] for r in range(3)) for j in range(3)]
         for i in range(3)]
    clamp = [lo if v < lo else (hi if v > hi else None)
             for v, lo, hi in zip(values, lows, highs)]
    for _ in range(8):
        free = [j for j in range(3) if clamp[j] is None]
        d = [0.0 if clamp[j] is None else clamp[j] - values[j] for j in range(3)]
        # Free joints: H_FF d_F = -H_FC d_C.
        if len(free) == 1:
            i = free[0]
            if h[i][i] <= 0.0:
                return None
            d[i] = -sum(h[i][j] * d[j] for j in range(3) if j != i) / h[i][i]
        elif len(free) == 2:
            i, k = free
            c = 3 - i - k
            r0, r1 = -h[i][c] * d[c], -h[k][c] * d[c]
            det = h[i][i] * h[k][k] - h[i][k] * h[k][i]
            if det <= 0.0:
                return None
            d[i] = (r0 * h[k][k] - h[i][k] * r1) / det
            d[k] = (h[i][i] * r1 - h[k][i] * r0) / det
        elif len(free) == 3:
            return None  # nothing clamped: the request was inside (handled by the caller)
        u = [values[j] + d[j] for j in range(3)]
        out = [j for j in free if not lows[j] <= u[j] <= highs[j]]
        if out:
            for j in out:
                clamp[j] = lows[j] if u[j] < lows[j] else highs[j]
            continue
        # Optimality of the clamped joints: the gradient H d points out of the box.
        worst, release = 1e-12, None
        for j in range(3):
            if clamp[j] is None or lows[j] == highs[j]:
                continue
            g = sum(h[j][k] * d[k] for k in range(3)) / (1.0 + abs(h[j][j]))
            inward = -g if clamp[j] == lows[j] else g
            if inward > worst:
                worst, release = inward, j
        if release is None:
            return u
        clamp[release] = None
    return None


def _arm_constants(arm: Arm3R) -> tuple:
    """The planar 3R arm's numbers as floats, for :func:`_kinematics`."""
    off = [float(v) for v in arm.joint_offsets]
    return (float(arm.base_angle + off[0]), off[1], off[2],
            *(float(v) for v in arm.link_lengths), float(arm.base_xy[0]),
            float(arm.base_xy[1]), float(arm.finger_frame_angle))


def _kinematics(arm: Arm3R, q, qd, constants: tuple | None = None):
    """Hand pose, Jacobian and Jacobian rate of the planar 3R arm in plain floats (the
    same formulas as :meth:`Arm3R.forward_kinematics`, :meth:`Arm3R.jacobian`,
    :meth:`Arm3R.jacobian_dot`; numpy's per-call overhead dominates at 3 x 3): a list
    and two 3 x 3 lists of rows. ``constants`` is :func:`_arm_constants` of the arm."""
    o1, o2, o3, l1, l2, l3, bx, by, finger = constants or _arm_constants(arm)
    p1 = float(q[0]) + o1
    p12 = p1 + float(q[1]) + o2
    p123 = p12 + float(q[2]) + o3
    c1, c12, c123 = math.cos(p1), math.cos(p12), math.cos(p123)
    s1, s12, s123 = math.sin(p1), math.sin(p12), math.sin(p123)
    pose = [bx + l1 * c1 + l2 * c12 + l3 * c123, by + l1 * s1 + l2 * s12 + l3 * s123,
            p123 + finger]
    jac = [[-l1 * s1 - l2 * s12 - l3 * s123, -l2 * s12 - l3 * s123, -l3 * s123],
           [l1 * c1 + l2 * c12 + l3 * c123, l2 * c12 + l3 * c123, l3 * c123],
           [1.0, 1.0, 1.0]]
    w1 = float(qd[0])
    w12 = w1 + float(qd[1])
    w123 = w12 + float(qd[2])
    a1, a12, a123 = l1 * w1, l2 * w12, l3 * w123
    jac_dot = [[-a1 * c1 - a12 * c12 - a123 * c123, -a12 * c12 - a123 * c123, -a123 * c123],
               [-a1 * s1 - a12 * s12 - a123 * s123, -a12 * s12 - a123 * s123, -a123 * s123],
               [0.0, 0.0, 0.0]]
    return pose, jac, jac_dot


class SlideFeedback(LeafSystem):
    """The 500 Hz slide feedback (module docstring); also the controller's reference.

    Inputs ``wam_state`` (q, v of joints 1-7, 14) and ``object_estimate`` (the CAF's
    ``object.estimate``, :data:`~hardware_sim.common.vision.ESTIMATE_LAYOUT`). Outputs
    ``state_desired`` (q_d, v_d, 14) and ``acceleration_desired`` (qdd_d, 7): the joint
    reference plus the correction. :meth:`set_plan` loads a reference and its slide.
    """

    def __init__(self, *, arm: Arm3R, config: SlideFeedbackConfig, period: float, q0,
                 limits: ArmLimits | None = None):
        super().__init__()
        config.validate("feedback")
        if not period > 0:
            raise ValueError(f"period = {period} breaks 'period > 0'")
        self.arm = arm
        self._arm_consts = _arm_constants(arm)
        self.config = config
        self.period = float(period)
        self.limits = ArmLimits() if limits is None else limits
        lim = self.limits
        self._limit_lists = tuple(np.asarray(v, float).tolist() for v in (
            lim.acceleration_min, lim.acceleration_max, lim.velocity_min, lim.velocity_max))
        self._stop_lists = (
            (np.asarray(lim.position_min, float) + _POSITION_MARGIN).tolist(),
            (np.asarray(lim.position_max, float) - _POSITION_MARGIN).tolist(),
            (_POSITION_BRAKE_SHARE * np.minimum(-np.asarray(lim.acceleration_min, float),
                                                np.asarray(lim.acceleration_max, float))
             ).tolist())
        self._task_weights = (1.0, 1.0, config.saturation_length ** 2)
        self._kp = config.natural_frequency ** 2
        self._kd = 2.0 * config.damping_ratio * config.natural_frequency
        self._alpha = self.period / (config.derivative_time_constant + self.period)
        self._decay_kp = config.decay_frequency ** 2
        self._decay_kd = 2.0 * config.decay_frequency
        self._joints = list(PLANAR_JOINT_INDICES)
        self._set_reference(hold_trajectory(q0))
        self._r_plan = None  # planned r_f^B on the station clock, and its window
        self._window = (math.inf, -math.inf)
        self._slide_window = (math.inf, -math.inf)
        self._plan_id = 0
        self._slide = (math.inf, -math.inf)
        self._ramp_rest = -math.inf
        self._object = None
        self._lqr = None  # (SlideLQR, NominalMotion, plan-clock shift) with law tvlqr
        sigma = config.estimate_noise
        self._kf_vision = np.diag([sigma ** 2, sigma ** 2, (sigma / config.angle_length) ** 2])
        self._kf_noise = np.diag([0.0] * 3 + [_KF_ACCELERATION_NOISE ** 2 * self.period] * 3
                                 + [_KF_BIAS_NOISE ** 2 * self.period] * 3)
        self._prior = (config.estimate_noise / config.friction_scale_prior_std) ** 2
        self._weights = (1.0, 1.0, float(config.angle_length))
        self.wam_state_input = self.DeclareVectorInputPort("wam_state", 14)
        self.estimate_input = self.DeclareVectorInputPort("object_estimate", ESTIMATE_SIZE)
        self._state = self.DeclareDiscreteState(BasicVector(np.zeros(_STATE_SIZE)))
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._tick)
        self.DeclareVectorOutputPort("state_desired", 14, self._state_desired,
                                     prerequisites_of_calc={self.time_ticket(),
                                                            self.xd_ticket()})
        self.DeclareVectorOutputPort("acceleration_desired", 7, self._acceleration_desired,
                                     prerequisites_of_calc={self.time_ticket(),
                                                            self.xd_ticket()})

    # ------------------------------------------------------------------ reference
    def _set_reference(self, reference: PiecewisePolynomial) -> None:
        if reference.rows() != 7 or reference.cols() != 1:
            raise ValueError(f"reference has shape ({reference.rows()}, {reference.cols()}), "
                             "expected (7, 1)")
        self.reference = reference
        self._reference_dot = reference.derivative(1)
        self._reference_ddot = reference.derivative(2)
        self._t_end = reference.end_time()
        # The reference's extremes from each tick on (joints 1, 4, 6), for the guard that
        # keeps the correction off the joints' stops (_position_guarded).
        t0 = reference.start_time()
        times = np.append(np.arange(t0, self._t_end, self.period), self._t_end)
        q = reference.vector_values(times)[list(PLANAR_JOINT_INDICES)]
        self._ref_t0 = t0
        self._ref_hi = np.maximum.accumulate(q[:, ::-1], axis=1)[:, ::-1].copy()
        self._ref_lo = np.minimum.accumulate(q[:, ::-1], axis=1)[:, ::-1].copy()

    def set_plan(self, reference: PiecewisePolynomial, *, r_f_B: PiecewisePolynomial | None,
                 q_object: PiecewisePolynomial | None = None, t_plan0: float = 0.0,
                 slide: tuple[float, float] = (0.0, 0.0), end: float | None = None,
                 q_hand: PiecewisePolynomial | None = None,
                 params: PinchGraspParams | None = None) -> None:
        """Track ``reference`` (7 rows, station clock) and correct toward ``r_f_B`` (3 rows,
        the plan's clock starting at ``t_plan0`` on the station clock) during the plan's
        sliding interval ``slide`` = (T1, T1 + T2) [s] (plan clock), widened by the
        configured lead and stop times; ``q_object`` (the plan's object motion) enables
        the friction-scale feed-forward. ``reference`` must start from the command in
        force (the previous reference plus :meth:`correction`, as the executor builds it):
        the correction held so far is dropped at the first tick of the new plan, not
        added a second time. With ``hold_in_sticking`` the feedback also holds
        r_f^B in the sticking phases from the plan's start to ``end`` (plan clock, default
        the slide window's end). ``r_f_B=None``: no feedback (plain reference). With
        ``law: tvlqr`` the gains are designed here from ``q_object``, ``q_hand`` (the plan's
        finger motion) and ``params`` (the planner's model and friction); all three are
        then required."""
        self._set_reference(reference)
        self._plan_id += 1
        self._lqr = None
        if r_f_B is None:
            self._r_plan, self._window = None, (math.inf, -math.inf)
            return
        if r_f_B.rows() != 3 or r_f_B.cols() != 1:
            raise ValueError(f"r_f_B has shape ({r_f_B.rows()}, {r_f_B.cols()}), expected (3, 1)")
        end_time = end
        start, end = float(slide[0]), float(slide[1])
        if not end >= start:
            raise ValueError(f"slide = {slide} breaks 'end >= start'")
        self._r_plan = (r_f_B, float(t_plan0) - r_f_B.start_time())
        self._slide_window = (t_plan0 + start - self.config.lead_time,
                              t_plan0 + end + self.config.stop_time)
        self._window = self._slide_window
        if self.config.hold_in_sticking:
            self._window = (float(t_plan0), max(self._slide_window[1], t_plan0 + (
                end if end_time is None else float(end_time))))
        self._slide = (t_plan0 + start, t_plan0 + end)
        # With stop_profile "ramp" the correction is at rest 1 / decay_frequency after the
        # window (the exponential's stopping distance), at most stop_ramp_after_end past
        # the plan's end (on the station clock; the reference holds on after it).
        plan_end = self._t_end if end_time is None else float(t_plan0) + float(end_time)
        ramp = (1.0 / self.config.decay_frequency if self.config.stop_ramp_time is None
                else self.config.stop_ramp_time)
        self._ramp_rest = max(min(self._window[1] + ramp,
                                  plan_end + self.config.stop_ramp_after_end),
                              self._window[1] + _MIN_RAMP_TIME)
        if q_object is None:
            self._object = None
        else:
            shift = float(t_plan0) - q_object.start_time()
            q_dot = q_object.derivative(1)
            t1 = start + q_object.start_time()
            self._object = (q_object, q_object.derivative(2), shift,
                            q_object.value(t1)[:, 0].tolist(), q_dot.value(t1)[:, 0].tolist(),
                            float(t_plan0 + start))
        if self.config.law == "tvlqr" and end > start:
            if q_object is None or q_hand is None or params is None:
                raise ValueError("feedback.law = 'tvlqr' needs the plan's q_object, q_hand "
                                 "and params in set_plan")
            cfg = self.config
            nominal = NominalMotion(q_object, q_hand)
            plan0 = q_object.start_time()
            gains = design_slide_lqr(
                nominal, params, (plan0 + start, plan0 + end), dt=self.period,
                error_scale=cfg.lqr_error_scale, effort=cfg.lqr_effort,
                angle_length=cfg.angle_length, terminal_weight=cfg.lqr_terminal_weight,
                speed_floor=cfg.lqr_speed_floor)
            self._lqr = (gains, nominal, float(t_plan0) - plan0)

    def _ref(self, trajectory, t: float) -> np.ndarray:
        return trajectory.value(min(t, self._t_end))[:, 0]

    # ------------------------------------------------------------------ outputs
    def _current(self, x) -> bool:
        """True when the state's correction belongs to the loaded plan (False from
        set_plan until the first tick, which drops the old correction)."""
        return x[FEEDBACK_STATE["plan_id"]] == self._plan_id

    def _state_desired(self, context, output) -> None:
        t = context.get_time()
        x = context.get_discrete_state(self._state).value()
        q = self._ref(self.reference, t)
        v = self._ref(self._reference_dot, t) if t < self._t_end else np.zeros(7)
        if self._current(x):
            q[self._joints] += x[FEEDBACK_STATE["dq"]]
            v[self._joints] += x[FEEDBACK_STATE["dqd"]]
        output.SetFromVector(np.concatenate([q, v]))

    def _acceleration_desired(self, context, output) -> None:
        t = context.get_time()
        x = context.get_discrete_state(self._state).value()
        a = self._ref(self._reference_ddot, t) if t < self._t_end else np.zeros(7)
        if self._current(x):
            a[self._joints] += x[FEEDBACK_STATE["u"]]
        output.SetFromVector(a)

    def correction(self, context) -> np.ndarray:
        """The current joint correction, a 7-vector (zeros off joints 1, 4, 6) [rad], from
        the root (diagram) context (zero between set_plan and the first tick)."""
        x = self.GetMyContextFromRoot(context).get_discrete_state(self._state).value()
        out = np.zeros(7)
        if self._current(x):
            out[self._joints] = x[FEEDBACK_STATE["dq"]]
        return out

    def counters(self, context) -> dict:
        """The tick counters and extremes so far (see FEEDBACK_STATE), root context."""
        x = self.GetMyContextFromRoot(context).get_discrete_state(self._state).value()
        out = {k: int(x[FEEDBACK_STATE[k]]) for k in _COUNTERS}
        out["max_error_xy"] = float(x[FEEDBACK_STATE["max_error_xy"]])
        out["max_correction_xy"] = float(x[FEEDBACK_STATE["max_correction_xy"]])
        out["friction_scale_error"] = float(x[FEEDBACK_STATE["delta"]])
        return out

    # ------------------------------------------------------------------ the tick
    def _tick(self, context, discrete_state) -> None:
        x = context.get_discrete_state(self._state).value()
        new = self.step(context.get_time(), x, self.wam_state_input.Eval(context),
                        self.estimate_input.Eval(context))
        discrete_state.get_mutable_vector(self._state).SetFromVector(new)

    def _measurement(self, t, x, estimate, hand_now, hand_rate):
        """(time, object pose [x, y, yaw], hand pose at that time, fresh) of the newest
        usable measurement: the raw motion-capture sample (``use_raw_vision``; its time is
        the arrival time minus the mean transport delay, the hand moved back to it with
        the encoder velocity) or the CAF prediction at its tick (hand at that tick).
        ``estimate`` is a list; poses are lists."""
        cfg = self.config
        if cfg.use_raw_vision:
            if cfg.vision_stamp == "frame_counter" and x[FEEDBACK_STATE["have_offset"]] > 0.5:
                t_meas = (estimate[ESTIMATE_LAYOUT["raw_index"]] / cfg.vision_frame_rate
                          + float(x[FEEDBACK_STATE["clock_offset"]]))
            else:
                t_meas = estimate[ESTIMATE_LAYOUT["raw_t_arrival"]] - cfg.vision_delay
            raw = estimate[ESTIMATE_LAYOUT["raw_pose"]]
            pose = [raw[0], raw[1], raw[5]]
            age = t - t_meas
            hand = [h - r * age for h, r in zip(hand_now, hand_rate)]
            fresh = math.isfinite(age) and 0.0 <= age + cfg.vision_delay and \
                age <= cfg.max_estimate_age
        else:
            t_meas = estimate[ESTIMATE_LAYOUT["t_query"]]
            caf = estimate[ESTIMATE_LAYOUT["pose"]]
            pose = [caf[0], caf[1], caf[5]]
            age = estimate[ESTIMATE_LAYOUT["age"]]
            fresh = (estimate[ESTIMATE_LAYOUT["stale"]] < 0.5 and math.isfinite(age)
                     and age <= cfg.max_estimate_age)
            # Drake runs the filter's (unrestricted) update before this (discrete) one at
            # the same tick, so the estimate is normally for t itself.
            if abs(t_meas - t) < 1e-9:
                hand = hand_now
            elif abs(t_meas - (t - self.period)) < 1e-9 and x[FEEDBACK_STATE["have_prev"]] > 0.5:
                hand = x[FEEDBACK_STATE["hand_prev"]].tolist()
            else:
                hand = None
        fresh = bool(fresh and hand is not None and all(math.isfinite(v) for v in pose))
        return t_meas, pose, hand, fresh

    def _lqr_tick(self, t: float) -> int | None:
        """The TVLQR's tick index at station time t, or None where it does not act (no
        LQR, outside the planned slide, or below the speed floor: the PD acts)."""
        if self._lqr is None or not self._slide[0] <= t <= self._slide[1]:
            return None
        gains, _, shift = self._lqr
        k = gains.index(t - shift)
        return k if gains.active[k] else None

    def _lqr_acceleration(self, x, k, t, t_meas, new_sample, pose, hand_now,
                          hand_rate) -> list:
        """-K_k [z_hat, h] at the TVLQR's tick k, station time t (world axes): h the
        hand's deviation from the plan (encoders, exact enough to be an input), z_hat the
        Kalman estimate of the object's deviation and of a bias on its acceleration (the
        friction's mismatch, a random walk), updated in ``x``. The prediction is the
        LQR's own discretised model; the measurement each new vision sample's object pose
        (noise ``estimate_noise``, angles over ``angle_length``). Differentiating vision
        for the object's velocity, as the PD does, fed millimetre jumps through the LQR's
        velocity gains (tens of m/s^2 on the analytic model with 0.2 mm of noise); the
        filter's velocity comes from the model and the hand instead. It runs on the LQR's
        active ticks, one contiguous run in every plan checked (the first regrasps';
        small corrections have none and keep the PD)."""
        gains, nominal, shift = self._lqr
        planned = nominal.hand_state(t - shift).tolist()
        hand = [a - b for a, b in zip(hand_now + hand_rate, planned)]
        hand[2] = _wrap(hand[2])
        if x[FEEDBACK_STATE["kf_on"]] < 0.5:
            z = np.zeros(9)
            P = np.diag([self.config.estimate_noise ** 2] * 3 + [1e-4] * 3
                        + [_KF_BIAS_STD ** 2] * 3)
            x[FEEDBACK_STATE["kf_on"]] = 1.0
        else:
            z = x[FEEDBACK_STATE["kf_z"]]
            P = x[FEEDBACK_STATE["kf_P"]].reshape(9, 9)
            k_prev = max(k - 1, 0)
            F = gains.estimator_F[k_prev]
            z = F @ z
            z[:6] += gains.estimator_G[k_prev] @ x[FEEDBACK_STATE["kf_hu"]]
            P = F @ P @ F.T + self._kf_noise
        if new_sample:
            o = nominal.object_pose(t_meas - shift).tolist()
            zl = z[:3].tolist()
            innovation = [pose[0] - o[0] - zl[0], pose[1] - o[1] - zl[1],
                          _wrap(pose[2] - o[2] - zl[2])]
            gain = P[:, :3] @ _inverse3(P[:3, :3] + self._kf_vision)
            z = z + gain @ innovation
            P = P - gain @ P[:3, :]
            P = 0.5 * (P + P.T)
        x[FEEDBACK_STATE["kf_z"]] = z
        x[FEEDBACK_STATE["kf_P"]] = P.ravel()
        x[FEEDBACK_STATE["kf_h"]] = hand
        return (-(gains.gains[k] @ np.concatenate([z[:6], hand]))).tolist()

    def step(self, t: float, x: np.ndarray, wam_state: np.ndarray,
             estimate: np.ndarray) -> np.ndarray:
        """One tick at time ``t``: the new state from the state ``x``, the encoders and the
        filter's estimate (a pure function of its arguments; the update calls it)."""
        cfg = self.config
        dt = self.period
        S = FEEDBACK_STATE
        x = np.array(x, dtype=float)
        wam = np.asarray(wam_state, float).tolist()
        estimate = np.asarray(estimate, float).tolist()
        j0, j1, j2 = self._joints
        q146 = [wam[j0], wam[j1], wam[j2]]
        qd146 = [wam[7 + j0], wam[7 + j1], wam[7 + j2]]
        hand_now, jac, jac_dot = _kinematics(self.arm, q146, qd146, self._arm_consts)
        if x[S["plan_id"]] != self._plan_id:
            for key in _PER_PLAN:
                x[S[key]] = 0.0
            x[S["plan_id"]] = self._plan_id
        dq, dqd = x[S["dq"]].tolist(), x[S["dqd"]].tolist()
        if cfg.vision_stamp == "frame_counter":
            # The frame clock: a frame's capture time is frame number / rate + an offset
            # (camera to host clock), and arrival - number / rate = offset + its delay,
            # so the smallest seen is offset + the smallest delay (every tick, also
            # outside the window: the approach supplies thousands of frames).
            index = estimate[ESTIMATE_LAYOUT["raw_index"]]
            arrival = estimate[ESTIMATE_LAYOUT["raw_t_arrival"]]
            if math.isfinite(index) and math.isfinite(arrival):
                offset = arrival - index / cfg.vision_frame_rate
                if x[S["have_offset"]] < 0.5 or offset < x[S["clock_offset"]]:
                    x[S["clock_offset"]] = offset
                    x[S["have_offset"]] = 1.0
        in_window = self._r_plan is not None and self._window[0] <= t <= self._window[1]
        usable = False
        if in_window:
            hand_rate = _mv(jac, qd146)
            t_meas, pose, hand, usable = self._measurement(t, x, estimate, hand_now,
                                                           hand_rate)
        if usable:
            closed = x[S["closed"]] > 0.5
            t_last = float(x[S["t_last"]])
            new_sample = not closed or t_meas != t_last
            c, s = math.cos(pose[2]), math.sin(pose[2])
            in_slide = self._slide_window[0] <= t_meas <= self._slide_window[1]
            phase = x[S["phase"]]
            if not in_slide and t_meas > self._slide_window[1] and phase < 1.5:
                # Leaving the slide window: hold what was reached (a remaining error
                # cannot be removed while the grasp sticks; chasing it winds up).
                x[S["r_hold"]] = x[S["r_ema"]]
                x[S["phase"]] = phase = 2.0
            elif in_slide:
                x[S["phase"]] = phase = 1.0
            if new_sample:
                dx, dy = hand[0] - pose[0], hand[1] - pose[1]
                r_est = [c * dx + s * dy, -s * dx + c * dy, hand[2] - pose[2]]
                if closed:
                    tau = max(t_meas - t_last, 0.0)
                    beta = tau / (_EMA_TIME + tau)
                    r_ema = x[S["r_ema"]].tolist()
                    x[S["r_ema"]] = [r_ema[0] + beta * (r_est[0] - r_ema[0]),
                                     r_ema[1] + beta * (r_est[1] - r_ema[1]),
                                     r_ema[2] + beta * _wrap(r_est[2] - r_ema[2])]
                else:
                    x[S["r_ema"]] = r_est
                n_hold = float(x[S["n_hold"]])
                if phase < 0.5 and n_hold < _HOLD_SAMPLES:
                    held = x[S["r_hold"]].tolist() if n_hold else r_est
                    x[S["r_hold"]] = [(n_hold * h + r) / (n_hold + 1)
                                      for h, r in zip(held, r_est)]
                    x[S["n_hold"]] = n_hold + 1
                traj, shift = self._r_plan
                r_plan = traj.value(t_meas - shift).ravel().tolist()
                e_plan = [r_plan[0] - r_est[0], r_plan[1] - r_est[1],
                          _wrap(r_plan[2] - r_est[2])]
                if in_slide:
                    e = list(e_plan)
                else:
                    r_hold = x[S["r_hold"]].tolist()
                    e = [r_hold[0] - r_est[0], r_hold[1] - r_est[1],
                         _wrap(r_hold[2] - r_est[2])]
                if closed and t_meas > t_last:
                    tau = t_meas - t_last
                    e_prev = x[S["e_prev"]].tolist()
                    edot = x[S["edot"]].tolist()
                    alpha = tau / (cfg.derivative_time_constant + tau)
                    x[S["edot"]] = [d + alpha * ((ei - ep) / tau - d)
                                    for d, ei, ep in zip(edot, e, e_prev)]
                elif not closed:
                    x[S["edot"]] = 0.0
                x[S["e_prev"]] = e
                x[S["t_last"]] = t_meas
                if t_meas < self._slide[0]:
                    # Before the slide: average the plan error's offset (the fit's origin).
                    n0 = float(x[S["n0"]])
                    e_w0 = [c * e_plan[0] - s * e_plan[1], s * e_plan[0] + c * e_plan[1],
                            e_plan[2]]
                    x[S["e0"]] = [(n0 * m + v) / (n0 + 1)
                                  for m, v in zip(x[S["e0"]].tolist(), e_w0)]
                    x[S["n0"]] = n0 + 1
            e = x[S["e_prev"]].tolist()
            edot = x[S["edot"]].tolist()
            e_world = [c * e[0] - s * e[1], s * e[0] + c * e[1], e[2]]
            pre_slide = t_meas < self._slide[0]
            if pre_slide and not cfg.hold_in_sticking:
                a_world = [0.0, 0.0, 0.0]
            else:
                k = self._lqr_tick(t)
                if k is not None:
                    a_world = self._lqr_acceleration(x, k, t, t_meas, new_sample, pose,
                                                     hand_now, hand_rate)
                else:
                    kp, kd = self._kp, self._kd
                    a0, a1, a2 = (kp * ei + kd * di for ei, di in zip(e, edot))
                    a_world = [c * a0 - s * a1, s * a0 + c * a1, a2]
                if (not pre_slide and t_meas <= self._slide[1]
                        and self._object is not None):
                    q_o, q_o_ddot, o_shift, q_o1, v_o1, t1 = self._object
                    if new_sample:
                        since = t_meas - t1
                        d = [qo - a - b * since for qo, a, b in zip(
                            q_o.value(t_meas - o_shift).ravel().tolist(), q_o1, v_o1)]
                        e0 = x[S["e0"]].tolist()
                        z = [ew - e0i + cj for ew, e0i, cj in zip(e_world, e0, _mv(jac, dq))]
                        w = self._weights
                        x[S["fit_num"]] += sum((wi * zi) * (wi * di)
                                               for wi, zi, di in zip(w, z, d))
                        x[S["fit_den"]] += sum((wi * di) ** 2 for wi, di in zip(w, d))
                        bound = cfg.max_friction_scale_error
                        delta = x[S["fit_num"]] / (x[S["fit_den"]] + self._prior)
                        x[S["delta"]] = min(max(delta, -bound), bound)
                    delta = float(x[S["delta"]])
                    ff = q_o_ddot.value(min(t + dt, self._slide[1]) - o_shift).ravel().tolist()
                    a_world = [a + delta * f for a, f in zip(a_world, ff)]
                x[S["ticks_active"]] += 1
                x[S["max_error_xy"]] = max(x[S["max_error_xy"]], math.hypot(e[0], e[1]))
            u = _solve3(jac, [a - b for a, b in zip(a_world, _mv(jac_dot, dqd))])
        else:
            if in_window:
                x[S["ticks_stale"]] += 1
                if x[S["closed"]] > 0.5:
                    x[S["fallbacks"]] += 1
                # The TVLQR's estimator is not predicted through a dropout: it starts
                # afresh (object on the plan, its velocity uncertain) when data returns.
                x[S["kf_on"]] = 0.0
            if in_window:
                # Stale inside the window: fall back to the open-loop plan.
                u = [-self._decay_kp * a - self._decay_kd * b for a, b in zip(dq, dqd)]
            elif (cfg.stop_profile == "ramp" and self._r_plan is not None
                  and t > self._window[1]):
                # After the window, "ramp": time-to-go braking, u = -dqd / (t_rest - t),
                # a constant deceleration until t_rest (undisturbed, the rate falls
                # linearly; after a saturated tick the rest is spread over the time left).
                u = [-b / max(self._ramp_rest - t, dt) for b in dqd]
            else:
                # After the window: bring the correction to rest where it is (returning
                # the hand to the plan would turn the now sticking object with it).
                u = [-self._decay_kd * b for b in dqd]
        # Table 4.1: total acceleration and (next tick's) total velocity within limits.
        t_next = t + dt
        if t_next < self._t_end:
            a7 = self._reference_ddot.value(t_next).ravel().tolist()
            v7 = self._reference_dot.value(t_next).ravel().tolist()
            a_ref, v_ref = [a7[j0], a7[j1], a7[j2]], [v7[j0], v7[j1], v7[j2]]
        else:
            a_ref = v_ref = [0.0, 0.0, 0.0]
        if cfg.saturation == "task":
            u = _saturated_task(u, a_ref, v_ref, dqd, dt, self._limit_lists, x, jac,
                                self._task_weights)
        else:
            u = _saturated(u, a_ref, v_ref, dqd, dt, self._limit_lists, x)
        if cfg.joint_stop_guard:
            k_ref = min(max(int(math.ceil((t_next - self._ref_t0) / dt - 1e-9)), 0),
                        self._ref_hi.shape[1] - 1)
            u = _position_guarded(u, dq, dqd, dt, self._ref_lo[:, k_ref].tolist(),
                                  self._ref_hi[:, k_ref].tolist(), self._stop_lists, x)
        if self._lqr is not None:
            # The hand acceleration correction in force (the estimator's prediction input).
            x[S["kf_u"]] = [a + b for a, b in zip(_mv(jac, u), _mv(jac_dot, dqd))]
        half = 0.5 * dt * dt
        dq = [a + b * dt + half * c for a, b, c in zip(dq, dqd, u)]
        dqd = [b + c * dt for b, c in zip(dqd, u)]
        x[S["dq"]] = dq
        x[S["dqd"]] = dqd
        x[S["u"]] = u
        x[S["hand_prev"]] = hand_now
        x[S["have_prev"]] = 1.0
        x[S["closed"]] = 1.0 if usable else 0.0
        if in_window:
            shift = _mv(jac, dq)
            x[S["max_correction_xy"]] = max(x[S["max_correction_xy"]],
                                            math.hypot(shift[0], shift[1]))
        return x
