"""Time-varying LQR of the planned slide (issue 14): the gains of ``feedback.law: tvlqr``.

The PD of :mod:`hardware_sim.pinch.slide_feedback` assumes Eq. 4.17's one-for-one
response of r_f^B to the hand while sliding. Linearised about the plan, the sliding
dynamics say otherwise (README, "Why the PD winds up"): a deviation of the relative twist
*along* the twist is free, one across it decays in milliseconds (the friction force
turns with the relative velocity and the object follows the hand), the third in tens of
milliseconds. A time-varying LQR on those linearised dynamics knows which corrections
the slide absorbs and which it keeps.

**Model.** State X = [q_o, q_o_dot, q_f, q_f_dot] (object CM and finger frame, world
axes, 12), input u the finger acceleration correction (world axes, 3):

    d/dt [q_o, q_o_dot, q_f, q_f_dot] = [q_o_dot, a_o(X), q_f_dot, q_f_ddot,plan + u],

a_o the sliding object acceleration of Eqs. 4.10 and 4.16 (pinch limit surfaces at the
*planner's* friction, :func:`drake_slide.pinch_sim.sliding_acceleration`), linearised by
central differences along the plan's q_o(t), q_f(t) at the control ticks of the planned
slide [T1, T1 + T2] and discretised exactly (zero-order hold, matrix exponential).
The friction's direction depends on the relative velocity v alone (degree 0), so
d a_o / d v grows as 1 / |v| toward the slide's ends; below ``speed_floor`` it is taken
at v scaled up to that speed (direction kept), and those ticks are marked inactive: the
linearisation says little there, and the slide feedback uses its PD instead (with the
gains designed down to 0.02 m/s, the last ticks commanded hundreds of rad/s^2 on the
station; measured).

**Estimate.** The state comes from a Kalman filter in the slide feedback
(:meth:`~hardware_sim.pinch.slide_feedback.SlideFeedback._lqr_acceleration`) that
predicts with these A_k, B_k: the object's velocity is not differentiated from vision.

**Cost.** sum_k (y_k' W y_k + u_k' R u_k) dt + terminal, y = r_f^B(X) - r_f^B,plan (the
output that matters; the absolute poses are free), W = diag(1, 1, L^2) / s^2 and
R = diag(1, 1, L^2) / a^2 with s = ``error_scale`` [m], a = ``effort`` [m/s^2] (an error
of s is worth an acceleration of a) and L = ``angle_length`` (angles as lengths, like the
PD's fit). At the slide's planned end the grasp sticks again and the error stays, so the
terminal cost is ``terminal_weight`` times W on the relative pose plus W (0.02 s)^2 on its
rate (a slide still moving at the planned stop ends somewhere else).

Own Riccati recursion (a dozen lines of numpy) rather than Drake's
``FiniteHorizonLinearQuadraticRegulator``: that one linearises a Drake ``System`` by
AutoDiff, and the pinch model here is numpy (no scalar conversion); the discrete
recursion on the control ticks is also exactly what the 500 Hz controller applies.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.trajectories import PiecewisePolynomial
from scipy.linalg import expm

from drake_slide.checks import check_positive
from drake_slide.params import PinchGraspParams
from drake_slide.pinch import PinchGrasp
from drake_slide.pinch_sim import sliding_acceleration
from drake_slide.planar_dynamics import relative_velocity

__all__ = ["NominalMotion", "SlideLQR", "design_slide_lqr", "output_jacobians"]

_RATE_TIME = 0.02  # terminal weight on the relative rate: W (0.02 s)^2 [s]


@dataclasses.dataclass
class SlideLQR:
    """Gains u = -K_k (X - X_plan(t)) at the ticks t_k = t0 + k dt of the planned slide
    (plan clock), and the linearisation's diagnostics."""

    t0: float
    dt: float
    gains: np.ndarray  # (N, 3, 12)
    # The discretised linear model of each tick, X_{k+1} - X_plan = A_k (X_k - X_plan) +
    # B_k u_k (the estimator's prediction).
    A: np.ndarray  # (N, 12, 12)
    B: np.ndarray  # (N, 12, 3)
    # Per tick: the decay times of the linearised relative velocity with the hand held
    # (-1 / eigenvalues of -d a_o / d v, ascending; inf for a mode that does not decay,
    # the one along the relative twist) [s], for the report and the tests.
    decay_times: np.ndarray  # (N, 3)
    # Ticks whose planned relative speed is at least the speed floor (elsewhere the
    # linearisation says little: the controller uses the PD there).
    active: np.ndarray  # (N,) bool

    def __post_init__(self):
        # The slide feedback's estimator per tick: z = [object deviation (6), bias (3)]
        # moves by F z + G [hand deviation (6), u (3)] (the bias a constant acceleration
        # over the tick).
        n, dt = len(self.gains), self.dt
        self.estimator_F = np.zeros((n, 9, 9))
        self.estimator_F[:, :6, :6] = self.A[:, :6, :6]
        self.estimator_F[:, 0:3, 6:9] = 0.5 * dt * dt * np.eye(3)
        self.estimator_F[:, 3:6, 6:9] = dt * np.eye(3)
        self.estimator_F[:, 6:9, 6:9] = np.eye(3)
        self.estimator_G = np.concatenate([self.A[:, :6, 6:12], self.B[:, :6, :]], axis=2)

    def index(self, t_plan: float) -> int:
        """The tick at or before plan time ``t_plan``, clamped to the slide."""
        k = int(math.floor((t_plan - self.t0) / self.dt + 1e-9))
        return min(max(k, 0), len(self.gains) - 1)

    def gain(self, t_plan: float) -> np.ndarray:
        """K at plan time ``t_plan``."""
        return self.gains[self.index(t_plan)]


class NominalMotion:
    """The plan's X_plan(t) = [q_o, q_o_dot, q_f, q_f_dot] (plan clock), derivatives built
    once (``PiecewisePolynomial.derivative`` per call costs ~50 us)."""

    def __init__(self, q_object: PiecewisePolynomial, q_hand: PiecewisePolynomial):
        self._parts = (q_object, q_object.derivative(1), q_hand, q_hand.derivative(1))

    def state(self, t: float) -> np.ndarray:
        return np.concatenate([part.value(t)[:, 0] for part in self._parts])

    def object_pose(self, t: float) -> np.ndarray:
        return self._parts[0].value(t)[:, 0]

    def hand_state(self, t: float) -> np.ndarray:
        """[q_f, q_f_dot] at t."""
        return np.concatenate([self._parts[2].value(t)[:, 0], self._parts[3].value(t)[:, 0]])


def _relative_velocity_of(X: np.ndarray) -> np.ndarray:
    return relative_velocity(X[3:6], X[9:12], X[6:9] - X[0:3])


def _speed(v, ell: float) -> float:
    """Size of a relative twist with the angle scaled by the pad radius ell."""
    return math.sqrt(v[0] ** 2 + v[1] ** 2 + (ell * v[2]) ** 2)


def _linearise(pinch, params, mass, X, speed_floor, ell, X_ahead):
    """A_c (12 x 12) of the sliding dynamics at X (B_c is constant), the decay rates
    of the relative velocity with the hand held (eigenvalues of -d a_o / d v) [1/s] and
    the relative speed; ``X_ahead()`` gives the state a little later (the direction the
    slip starts along when the relative velocity at X is zero)."""
    r_f = X[6:9] - X[0:3]
    v = _relative_velocity_of(X)
    speed = _speed(v, ell)
    A = np.zeros((12, 12))
    A[0:3, 3:6] = np.eye(3)
    A[6:9, 9:12] = np.eye(3)
    if speed == 0.0:
        v_start = _relative_velocity_of(X_ahead())
        start_speed = _speed(v_start, ell)
        if start_speed == 0.0:
            # No relative motion planned here at all: no friction direction to linearise
            # about (the tick is inactive; the object's rows are left free).
            return A, np.zeros(3), 0.0
        # At rest relative to the object (the slide's first tick): the friction's
        # direction is the one the slip starts along.
        v_lin = v_start * (speed_floor / start_speed)
    else:
        v_lin = v * (speed_floor / speed) if speed < speed_floor else v

    def acc(r, w):
        return sliding_acceleration(pinch, params, r, w, mass)

    # d a_o / d(r_f, v) by central differences, then the chain through r_f(X), v(X).
    d_r = np.zeros((3, 2))
    for j in range(2):
        h = np.zeros(3)
        h[j] = 1e-7
        d_r[:, j] = (acc(r_f + h, v_lin) - acc(r_f - h, v_lin)) / 2e-7
    scale = max(speed, speed_floor)
    d_v = np.zeros((3, 3))
    for j in range(3):
        h = np.zeros(3)
        h[j] = 1e-6 * scale / (ell if j == 2 else 1.0)
        d_v[:, j] = (acc(r_f, v_lin + h) - acc(r_f, v_lin - h)) / (2.0 * h[j])
    # r_f = q_f - q_o (x, y); v = q_f_dot - [vx_o - r_y w_o, vy_o + r_x w_o, w_o].
    w_o = X[5]
    dr_dX = np.zeros((2, 12))
    dr_dX[:, 0:2] = -np.eye(2)
    dr_dX[:, 6:8] = np.eye(2)
    dv_dX = np.zeros((3, 12))
    dv_dX[:, 9:12] = np.eye(3)
    dv_dX[:, 3:6] = -np.eye(3)
    dv_dX[0, 5] += r_f[1]
    dv_dX[1, 5] -= r_f[0]
    dv_dX[0, :] += w_o * dr_dX[1, :]  # -(-r_y w_o) wrt r_y
    dv_dX[1, :] -= w_o * dr_dX[0, :]
    A[3:6, :] = d_r @ dr_dX + d_v @ dv_dX
    # Relative velocity decay: v_dot = u - a_o, so d v_dot / d v = -d_v (hand fixed).
    return A, np.real(np.linalg.eigvals(-d_v)), speed


def output_jacobians(X: np.ndarray):
    """C = d r_f^B / d X and C_v = d (d r_f^B / dt) / d X at X, in closed form from
    r_f^B = [R(-theta_o)(p_f - p_o), theta_f - theta_o] (Eq. 4.18 inverted)."""
    c, s = math.cos(X[2]), math.sin(X[2])
    dx, dy = X[6] - X[0], X[7] - X[1]
    dvx, dvy = X[9] - X[3], X[10] - X[4]
    w = X[5]
    rx, ry = c * dx + s * dy, -s * dx + c * dy
    C = np.zeros((3, 12))
    C[0, [0, 1, 2, 6, 7]] = [-c, -s, ry, c, s]
    C[1, [0, 1, 2, 6, 7]] = [s, -c, -rx, -s, c]
    C[2, [2, 8]] = [-1.0, 1.0]
    # r_x_dot = c dvx + s dvy + w r_y, r_y_dot = -s dvx + c dvy - w r_x, r_th_dot = w_f - w.
    C_v = np.zeros((3, 12))
    C_v[0, :] = w * C[1, :]
    C_v[0, 2] += -s * dvx + c * dvy
    C_v[0, [3, 4, 5, 9, 10]] += [-c, -s, ry, c, s]
    C_v[1, :] = -w * C[0, :]
    C_v[1, 2] += -c * dvx - s * dvy
    C_v[1, [3, 4, 5, 9, 10]] += [s, -c, -rx, -s, c]
    C_v[2, [5, 11]] = [-1.0, 1.0]
    return C, C_v


def design_slide_lqr(nominal: NominalMotion, params: PinchGraspParams,
                     slide: tuple[float, float], *, dt: float, error_scale: float,
                     effort: float, angle_length: float, terminal_weight: float,
                     speed_floor: float) -> SlideLQR:
    """The slide's TVLQR gains (module docstring) for the plan's object and hand motion
    ``nominal`` (plan clock), its planned slide ``slide`` = (T1, T1 + T2) and the
    controller period ``dt``; ``params.mu`` is the planner's friction."""
    for name, value in (("dt", dt), ("error_scale", error_scale), ("effort", effort),
                        ("angle_length", angle_length), ("speed_floor", speed_floor)):
        check_positive(name, value)
    check_positive("terminal_weight", terminal_weight, allow_zero=True)
    t1, t2 = float(slide[0]), float(slide[1])
    if not t2 > t1:
        raise ValueError(f"slide = {slide} breaks 'end > start' (no sliding phase to control)")
    pinch = PinchGrasp(params)
    mass = np.array([params.object_mass, params.object_mass, params.object_inertia])
    ell = params.patch_radius
    n = max(int(math.ceil((t2 - t1) / dt)), 1)
    times = t1 + dt * np.arange(n + 1)
    times[-1] = min(times[-1], t2)
    L2 = angle_length ** 2
    W = np.diag([1.0, 1.0, L2]) / error_scale ** 2
    R = np.diag([1.0, 1.0, L2]) / effort ** 2 * dt
    B_c = np.zeros((12, 3))
    B_c[9:12, :] = np.eye(3)
    A_d, B_d, Q, rates, speeds = [], [], [], [], []
    for t in times[:-1]:
        X = nominal.state(t)
        A_c, rate, speed = _linearise(pinch, params, mass, X, speed_floor, ell,
                                      lambda t=t: nominal.state(min(t + 0.5 * dt, t2)))
        speeds.append(speed)
        block = np.zeros((15, 15))
        block[:12, :12] = A_c * dt
        block[:12, 12:] = B_c * dt
        phi = expm(block)
        A_d.append(phi[:12, :12])
        B_d.append(phi[:12, 12:])
        C, _ = output_jacobians(X)
        Q.append(C.T @ W @ C * dt)
        rates.append(rate)
    C_end, C_v_end = output_jacobians(nominal.state(times[-1]))
    P = terminal_weight * (C_end.T @ W @ C_end + _RATE_TIME ** 2 * C_v_end.T @ W @ C_v_end)
    gains = np.zeros((n, 3, 12))
    for k in range(n - 1, -1, -1):
        A, B = A_d[k], B_d[k]
        K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        gains[k] = K
        P = Q[k] + A.T @ P @ (A - B @ K)
        P = 0.5 * (P + P.T)
    rates = np.array(rates)
    decay = np.full_like(rates, np.inf)
    decaying = rates < -1e-6
    decay[decaying] = -1.0 / rates[decaying]
    return SlideLQR(t0=t1, dt=float(dt), gains=gains, A=np.array(A_d), B=np.array(B_d),
                    decay_times=np.sort(decay, axis=1),
                    active=np.array(speeds) >= speed_floor)
