"""Analytic (model-based) simulator of the planar pinch regrasp (Secs. 4.4, 4.6).

Given a hand motion (pose, velocity and acceleration of the finger contact frame) and
the initial grasp r_f^B, integrate the object with stick/slip mode switching:

* **stick** while the frictional wrench required by the sticking dynamics (Eq. 4.13)
  is inside the grasp limit surface of the pinch (Eq. 4.12); the object then moves
  rigidly with the hand and no integration is needed;
* **slide** otherwise, integrating the sliding dynamics (Eqs. 4.10, 4.16) with the
  pad limit surfaces A1, A2 re-evaluated at the current finger position; slip starts
  along the consistent direction (the relative acceleration is parallel to the normal
  of the limit surface at the friction wrench, i.e. the friction is the projection of
  the required wrench onto the limit surface in the metric of G^T M^-1 G);
* **re-stick** when the relative velocity vanishes with the required wrench inside.

The grasp is reported lost (a failed result, not an exception) when the finger
centre's distance from the CM exceeds gamma_max (Eq. B.12) or it leaves the plate.
After the hand motion ends the hand is held still until the object sticks.
"""

from __future__ import annotations

import bisect
import dataclasses
import enum
import math
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from drake_slide.checks import as_float_array, check_positive
from drake_slide.limit_surface import inverse_wrench_map
from drake_slide.params import PinchGraspParams
from drake_slide.pinch import PinchGrasp
from drake_slide.planar_dynamics import relative_pose_body, sticking_object_motion, sticking_wrench

__all__ = ["HandMotion", "Mode", "PinchSimResult", "SimulationBudgetExceeded", "budgeted",
           "simulate_pinch", "sliding_acceleration"]


# At a break, a relative speed below this multiple of stop_speed counts as stopped (the
# slide's stop event may have located the stop a hair before the break).
_BREAK_STICK_FACTOR = 10.0
# A stop event this close before a break [s] is taken at the break (the event locates
# the stop to ~stop_speed / a ~ 1e-8 s).
_BREAK_SNAP = 1e-6
# A slip that "continues (reversal)" at a stop, again and again at the same instant
# (the restarted slide's speed starts below stop_speed, so the stop event fires at once):
# after this many restarts within _ZENO_DT the next restart holds its direction until
# the relative speed reaches _BREAK_STICK_FACTOR * stop_speed. Without it the exact model
# could repeat the restart thousands of times to the end of the run (seen with the thesis
# plan at mu 0.17 on an AVX-512 machine, 20 Dec 2026: the grasp never re-stuck).
_ZENO_REPEATS = 3
_ZENO_DT = 1e-9


class Mode(enum.IntEnum):
    STICK = 0
    SLIDE = 1


@dataclasses.dataclass
class HandMotion:
    """A finger-frame motion: ``evaluate(t) -> (q, q_dot, q_ddot)`` for t (N,) -> (N, 3) each.

    ``breaks`` are times where the acceleration may jump (phase boundaries); the
    simulator restarts its integrator there. Outside [start, end] the hand is at rest
    at its end poses.
    """

    evaluate_inside: Callable
    start: float
    end: float
    breaks: tuple = ()

    @classmethod
    def from_trajectory(cls, trajectory, *, breaks=()) -> HandMotion:
        """Wrap a 3-row ``PiecewisePolynomial`` of [x, y, theta] (e.g. ``plan.q_hand``).

        The segment polynomials are copied once into a coefficient array and evaluated
        with numpy (Horner-free power sums, vectorised over t); this equals
        ``trajectory.value`` and its derivatives (right-continuous at breaks, like Drake)
        at a fraction of the per-sample Python cost.
        """
        if trajectory.rows() != 3 or trajectory.cols() != 1:
            raise ValueError(
                f"trajectory has shape ({trajectory.rows()}, {trajectory.cols()}), expected "
                "(3, 1) rows [x, y, theta]"
            )
        knots = np.asarray(trajectory.get_segment_times(), dtype=float)
        n_seg = trajectory.get_number_of_segments()
        degree = max(trajectory.getSegmentPolynomialDegree(s) for s in range(n_seg))
        order = max(degree, 2) + 1
        coeffs = np.zeros((n_seg, 3, order))  # ascending powers of tau = t - knots[s]
        for seg in range(n_seg):
            for row in range(3):
                c = np.asarray(trajectory.getPolynomial(seg, row, 0).GetCoefficients())
                coeffs[seg, row, : c.size] = c
        k = np.arange(order, dtype=float)
        d1 = np.zeros_like(coeffs)
        d1[..., :-1] = coeffs[..., 1:] * k[1:]
        d2 = np.zeros_like(coeffs)
        d2[..., :-1] = d1[..., 1:] * k[1:]
        stacked = np.stack([coeffs, d1, d2], axis=1)  # (n_seg, 3 derivatives, 3 rows, order)

        knot_list = knots.tolist()

        def evaluate(t):
            if t.size == 1:  # one sample (the integrator's right-hand side): no einsum
                seg = min(max(bisect.bisect_right(knot_list, float(t[0])) - 1, 0), n_seg - 1)
                tau = float(t[0]) - knot_list[seg]
                values = np.dot(stacked[seg], tau ** k)[:, None, :]
            else:
                seg = np.minimum(np.maximum(np.searchsorted(knots, t, side="right") - 1, 0),
                                 n_seg - 1)
                powers = (t - knots[seg])[:, None] ** k
                values = np.einsum("ndrk,nk->dnr", stacked[seg], powers)
            return values[0], values[1], values[2]

        return cls(evaluate, trajectory.start_time(), trajectory.end_time(), tuple(breaks))

    def __call__(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if t.size == 1:  # scalar fast path: Python comparisons instead of array ops
            ti = float(t[0])
            q, qd, qdd = self.evaluate_inside(np.array([min(max(ti, self.start), self.end)]))
            if self.start <= ti <= self.end:
                return q, qd, qdd
            return q, np.zeros_like(qd), np.zeros_like(qdd)
        inside = np.minimum(np.maximum(t, self.start), self.end)  # np.clip costs ~5 us more
        q, qd, qdd = self.evaluate_inside(inside)
        outside = (t < self.start) | (t > self.end)
        qd = np.where(outside[:, None], 0.0, qd)
        qdd = np.where(outside[:, None], 0.0, qdd)
        return q, qd, qdd


def sliding_acceleration(pinch: PinchGrasp, params: PinchGraspParams, r_f, v,
                         mass: np.ndarray) -> np.ndarray:
    """Object CM acceleration while the pinch slides (Eqs. 4.10, 4.16): the pads'
    friction wrench for the finger at r_f = q_f - q_o (world axes) moving at v relative
    to the object, moved to the CM, plus gravity, over ``mass`` = [m, m, I]."""
    f = pinch.friction_wrench(r_f[:2], v)
    wrench = np.array([f[0], f[1], f[2] - r_f[1] * f[0] + r_f[0] * f[1]])
    return (wrench + params.gravity_wrench) / mass


class SimulationBudgetExceeded(RuntimeError):
    """Raised by a :func:`budgeted` hand motion: the simulation needed more hand
    evaluations than its budget (a stiff slide: Coulomb friction at a tiny relative speed
    makes the explicit integrator take ~1e-8 s steps)."""


def budgeted(hand: HandMotion, budget: int) -> HandMotion:
    """``hand`` that raises :class:`SimulationBudgetExceeded` after ``budget`` calls of
    its evaluation (each call evaluates a batch of times), to bound the wall time of a
    :func:`simulate_pinch` run."""
    if not budget >= 1:
        raise ValueError(f"budget = {budget} breaks 'budget >= 1'")
    calls = [0]

    def evaluate(t):
        calls[0] += 1
        if calls[0] > budget:
            raise SimulationBudgetExceeded(
                f"the simulation needed more than {budget} hand evaluations (a stiff slide)")
        return hand.evaluate_inside(t)

    return HandMotion(evaluate, hand.start, hand.end, hand.breaks)


@dataclasses.dataclass
class PinchSimResult:
    """Sampled trajectories and the stick/slip events of one simulation."""

    success: bool
    reason: str
    t: np.ndarray
    q_object: np.ndarray
    q_object_dot: np.ndarray
    q_hand: np.ndarray
    r_f_B: np.ndarray
    mode: np.ndarray
    # (time, description) of every mode switch and the end.
    events: list
    final_r_f_B: np.ndarray
    failure_time: float | None = None

    def slide_intervals(self) -> list:
        """[(start, end)] of the sliding intervals, from the events."""
        out, start = [], None
        for time, what in self.events:
            if what.startswith("slip"):
                start = time if start is None else start
            elif what.startswith("stick") and start is not None:
                out.append((start, time))
                start = None
        if start is not None:
            out.append((start, float(self.t[-1])))
        return out


def simulate_pinch(
    hand: HandMotion,
    r_B0,
    params: PinchGraspParams,
    *,
    mu: float | None = None,
    t_final: float | None = None,
    settle_time: float = 1.0,
    sample_dt: float = 1e-3,
    check_dt: float = 2.5e-4,
    rtol: float = 1e-10,
    atol: float = 1e-13,
    stop_speed: float = 1e-7,
    onset_hold_speed: float = 0.0,
) -> PinchSimResult:
    """Simulate the pinch under ``hand`` from the sticking grasp r_f^B(start) = r_B0.

    ``mu`` is the simulated ("true") friction (default: params.mu). Sticking is checked
    on a ``check_dt`` grid plus the hand's breaks and refined by bisection; sliding is
    integrated by an adaptive Dormand-Prince method with events at the stop of the
    relative velocity (|v| scaled by the patch radius below ``stop_speed`` m/s).
    Output is sampled every ``sample_dt`` plus at events.

    ``onset_hold_speed`` > 0 [m/s] keeps the friction along the consistent slip direction
    after each slip onset until the relative speed reaches it. Coulomb friction at a
    relative speed v is stiff (rate ~ a_o / v), and a *smooth* onset (the required wrench
    creeping over the limit surface, e.g. under hand-tracking error) leaves v tiny for
    milliseconds: the explicit integrator then needs ~1e-8 s steps (tens of seconds of
    wall time per onset). Holding the direction below a small speed (1e-5 m/s moves the
    object < 1 um) makes such onsets cheap; the default 0 keeps the exact model.
    """
    r_B0 = as_float_array("r_B0", r_B0, (3,))
    check_positive("sample_dt", sample_dt)
    check_positive("check_dt", check_dt)
    if not onset_hold_speed >= 0.0:
        raise ValueError(f"onset_hold_speed = {onset_hold_speed} breaks 'onset_hold_speed >= 0'")
    pinch = PinchGrasp(params, mu=mu)
    lx, ly = 0.5 * params.object_size
    t0 = hand.start
    t_end = hand.end if t_final is None else float(t_final)
    t_limit = t_end + settle_time
    mass = np.array([params.object_mass, params.object_mass, params.object_inertia])
    ell = params.patch_radius

    def grasp_violation(r_B):
        gamma = float(np.hypot(r_B[0], r_B[1]))
        if gamma > pinch.gamma_max:
            return f"finger at gamma = {gamma:.4f} m beyond gamma_max = {pinch.gamma_max:.4f} m"
        if abs(r_B[0]) > lx or abs(r_B[1]) > ly:
            return f"finger centre [{r_B[0]:.4f}, {r_B[1]:.4f}] m left the plate"
        return None

    problem = grasp_violation(r_B0)
    if problem is not None:
        raise ValueError(f"r_B0 = {r_B0} is not a valid grasp: {problem}")

    samples_t, samples_qo, samples_qod, samples_qf, samples_mode = [], [], [], [], []
    events: list = []

    def record(t, qo, qod, qf, mode):
        samples_t.append(np.atleast_1d(t))
        samples_qo.append(np.atleast_2d(qo))
        samples_qod.append(np.atleast_2d(qod))
        samples_qf.append(np.atleast_2d(qf))
        samples_mode.append(np.full(np.size(t), int(mode)))

    def required_wrench_body(t, r_B):
        """Required sticking wrench rotated into body axes, (N, 3)."""
        qf, qfd, qfdd = hand(t)
        qo, qod, qodd = sticking_object_motion(qf, qfd, qfdd, r_B[None])
        f = sticking_wrench(params, qodd)
        c, s = np.cos(qo[:, 2]), np.sin(qo[:, 2])
        f_body = np.stack([c * f[:, 0] + s * f[:, 1], -s * f[:, 0] + c * f[:, 1], f[:, 2]], 1)
        return f_body, qo, qod, qf

    def find_slip(t_start, r_B):
        """First time in [t_start, t_limit] where sticking fails, or None."""
        gls = pinch.grasp_limit_surface(r_B[:2])
        grid = np.arange(t_start, t_limit, check_dt)
        extra = [b for b in hand.breaks if t_start < b < t_limit]
        grid = np.unique(np.concatenate([grid, extra, [t_limit]]))
        f_body, qo, qod, qf = required_wrench_body(grid, r_B)
        # Newton only where the cheap inner-ellipsoid bound cannot prove sticking.
        gauge = gls.gauge_upper_bound(f_body)
        check = gauge >= 1.0
        if np.any(check):
            gauge[check] = gls.gauge(f_body[check])
        over = np.nonzero(gauge >= 1.0)[0]
        if over.size == 0:
            return None, grid, qo, qod, qf
        k = int(over[0])
        if k == 0:
            return grid[0], grid[:1], qo[:1], qod[:1], qf[:1]
        lo, hi = grid[k - 1], grid[k]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if gls.gauge(required_wrench_body(np.array([mid]), r_B)[0])[0] >= 1.0:
                hi = mid
            else:
                lo = mid
            if hi - lo < 1e-12:
                break
        return hi, grid[:k], qo[:k], qod[:k], qf[:k]

    def slip_direction(t, qo, qod, r_B):
        """Consistent initial relative velocity direction in F+ (world axes), scaled."""
        f_body, _, _, _ = required_wrench_body(np.array([t]), r_B)
        c, s = np.cos(qo[2]), np.sin(qo[2])
        f_req_b = np.array([c * f_body[0, 0] - s * f_body[0, 1],
                            s * f_body[0, 0] + c * f_body[0, 1], f_body[0, 2]])
        p_rel = np.array([c * r_B[0] - s * r_B[1], s * r_B[0] + c * r_B[1]])
        ginv = inverse_wrench_map(p_rel)
        f_req = ginv @ f_req_b  # required wrench in F+
        g = np.linalg.inv(ginv)
        k_mob = g.T @ np.diag(1.0 / mass) @ g  # relative mobility G^T M^-1 G
        d = pinch.grasp_limit_surface(p_rel).solve_gauge(f_req_b).normal[0]
        d = g.T @ d  # body twist at the CM -> relative velocity at the finger (Eq. 4.14)
        for _ in range(100):
            d_new = k_mob @ (f_req - pinch.friction_wrench(p_rel, d))
            d_new /= np.linalg.norm(d_new * [1, 1, ell])
            if np.linalg.norm((d_new - d) * [1, 1, ell]) < 1e-12:
                d = d_new
                break
            d = 0.5 * (d + d_new)
            d /= np.linalg.norm(d * [1, 1, ell])
        return d

    t = t0
    r_B = r_B0.copy()
    mode = Mode.STICK
    success, reason, failure_time = True, "completed", None
    direction = None
    hold = False
    hold_speed = onset_hold_speed
    last_reversal, repeats = -math.inf, 0
    guard = 0
    while t < t_limit - 1e-12:
        guard += 1
        if guard > 10000:
            success, reason, failure_time = False, "too many stick/slip switches", t
            break
        if mode == Mode.STICK:
            t_slip, grid, qo, qod, qf = find_slip(t, r_B)
            record(grid, qo, qod, qf, Mode.STICK)
            if t_slip is None:
                t = t_limit
                break
            if t_slip >= t_end and hand.end <= t_slip:
                # Hand at rest and the grasp cannot hold: nothing will change.
                success, failure_time = False, t_slip
                reason = "object cannot stick with the hand at rest"
                break
            qf_s, qfd_s, qfdd_s = hand(np.array([t_slip]))
            qo_s, qod_s, _ = sticking_object_motion(qf_s, qfd_s, qfdd_s, r_B[None])
            state = np.concatenate([qo_s[0], qod_s[0]])
            direction = slip_direction(t_slip, qo_s[0], qod_s[0], r_B)
            hold, hold_speed = onset_hold_speed > 0.0, onset_hold_speed
            events.append((float(t_slip), "slip starts"))
            t = float(t_slip)
            mode = Mode.SLIDE
            continue

        # ---- SLIDE: integrate the object until the relative velocity stops -----------
        def rhs(time, y, direction=direction, hold=hold):
            qf, qfd, _ = hand(np.array([time]))
            qf, qfd = qf[0], qfd[0]
            r_f = qf - y[:3]
            v = qfd - np.array([y[3] - r_f[1] * y[5], y[4] + r_f[0] * y[5], y[5]])
            speed = np.sqrt(v[0] ** 2 + v[1] ** 2 + (ell * v[2]) ** 2)
            v_use = v if speed > 1e-3 * stop_speed and not hold else direction
            acc = sliding_acceleration(pinch, params, r_f, v_use, mass)
            return np.concatenate([y[3:], acc])

        def stop_event(time, y):
            qf, qfd, _ = hand(np.array([time]))
            r_f = qf[0] - y[:3]
            v = qfd[0] - np.array([y[3] - r_f[1] * y[5], y[4] + r_f[0] * y[5], y[5]])
            return np.sqrt(v[0] ** 2 + v[1] ** 2 + (ell * v[2]) ** 2) - stop_speed

        stop_event.terminal = True
        stop_event.direction = -1

        def lost_event(time, y):
            qf, _, _ = hand(np.array([time]))
            rb = relative_pose_body(y[:3], qf[0])
            return min(pinch.gamma_max - np.hypot(rb[0], rb[1]), lx - abs(rb[0]), ly - abs(rb[1]))

        lost_event.terminal = True
        lost_event.direction = -1

        def hold_event(time, y, hold_speed=hold_speed):
            qf, qfd, _ = hand(np.array([time]))
            r_f = qf[0] - y[:3]
            v = qfd[0] - np.array([y[3] - r_f[1] * y[5], y[4] + r_f[0] * y[5], y[5]])
            return np.sqrt(v[0] ** 2 + v[1] ** 2 + (ell * v[2]) ** 2) - hold_speed

        hold_event.terminal = True
        hold_event.direction = 1
        slide_events = (stop_event, lost_event, hold_event) if hold else (stop_event, lost_event)

        next_breaks = [b for b in hand.breaks if b > t + 1e-12] + [hand.end, t_limit]
        t_stop = min(b for b in next_breaks if b > t + 1e-12)
        sol = solve_ivp(rhs, (t, t_stop), state, method="DOP853", rtol=rtol, atol=atol,
                        events=slide_events, dense_output=True)
        hold = False  # past the onset (hold speed reached, or a break or event)
        if sol.status < 0:
            success, reason, failure_time = False, f"integrator failed: {sol.message}", t
            break
        t_out = np.arange(np.ceil(t / sample_dt) * sample_dt, sol.t[-1], sample_dt)
        t_out = np.concatenate([[t], t_out[t_out > t], [sol.t[-1]]])
        y_out = sol.sol(t_out).T
        qf_out, _, _ = hand(t_out)
        record(t_out, y_out[:, :3], y_out[:, 3:], qf_out, Mode.SLIDE)
        t = float(sol.t[-1])
        state = sol.y[:, -1]
        if sol.t_events[1].size:
            success, reason, failure_time = False, "grasp lost: finger left the valid region", t
            events.append((t, "grasp lost"))
            break
        if sol.t_events[0].size:
            qf_now, _, _ = hand(np.array([t]))
            r_B = relative_pose_body(state[:3], qf_now[0])
            # A stop located within _BREAK_SNAP before a break (a slide planned to end
            # exactly there) is taken at the break, with the hand's new acceleration;
            # judged with the old one it reads as a reversal, and the restarted slide
            # stops again at once, over and over.
            near = [b for b in hand.breaks if t <= b <= t + _BREAK_SNAP]
            t_check = near[0] if near else t
            f_body, _, _, _ = required_wrench_body(np.array([t_check]), r_B)
            if pinch.grasp_limit_surface(r_B[:2]).gauge(f_body)[0] < 1.0:
                t = float(t_check)
                events.append((t, "stick (relative velocity stopped)"))
                mode = Mode.STICK
                continue
            direction = slip_direction(t, state[:3], state[3:], r_B)
            repeats = repeats + 1 if t - last_reversal < _ZENO_DT else 0
            last_reversal = t
            hold, hold_speed = onset_hold_speed > 0.0, onset_hold_speed
            if repeats >= _ZENO_REPEATS:
                hold = True
                hold_speed = max(onset_hold_speed, _BREAK_STICK_FACTOR * stop_speed)
            events.append((t, "slip continues (reversal)"))
        elif t < t_limit - 1e-12:
            # A break was reached. If the relative velocity has (all but) stopped there,
            # e.g. a slide planned to end exactly at the break, stick when the hand's new
            # acceleration allows it: the stop event only fires on a downward crossing
            # of stop_speed, so a slide starting below it would otherwise creep on with
            # ~1e-9 s steps to the end of the simulation.
            qf_now, qfd_now, _ = hand(np.array([t]))
            r_f = qf_now[0] - state[:3]
            v = qfd_now[0] - np.array([state[3] - r_f[1] * state[5],
                                       state[4] + r_f[0] * state[5], state[5]])
            speed = np.sqrt(v[0] ** 2 + v[1] ** 2 + (ell * v[2]) ** 2)
            if speed <= _BREAK_STICK_FACTOR * stop_speed:
                r_B = relative_pose_body(state[:3], qf_now[0])
                f_body, _, _, _ = required_wrench_body(np.array([t]), r_B)
                if pinch.grasp_limit_surface(r_B[:2]).gauge(f_body)[0] < 1.0:
                    events.append((t, "stick (relative velocity stopped)"))
                    mode = Mode.STICK
        # otherwise continue sliding from the new segment
    t_arr = np.concatenate(samples_t)
    order = np.argsort(t_arr, kind="stable")
    _, first = np.unique(t_arr[order], return_index=True)
    order = order[first]
    q_o = np.concatenate(samples_qo)[order]
    q_f = np.concatenate(samples_qf)[order]
    r_f_B = relative_pose_body(q_o, q_f)
    events.append((float(t_arr[order][-1]), "end"))
    return PinchSimResult(
        success=success,
        reason=reason,
        t=t_arr[order],
        q_object=q_o,
        q_object_dot=np.concatenate(samples_qod)[order],
        q_hand=q_f,
        r_f_B=r_f_B,
        mode=np.concatenate(samples_mode)[order],
        events=events,
        final_r_f_B=r_f_B[-1],
        failure_time=failure_time,
    )
