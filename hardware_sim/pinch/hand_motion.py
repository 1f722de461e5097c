"""Hand motions packed as plans, for running the station without the planner.

A :class:`~planning.pinch.plan.DynamicRegraspPlan` made here has the joint trajectory of a
prescribed hand (finger contact frame) motion, solved with the 3R model
(``Arm3R.joint_motion``), and object / relative trajectories that assume the object
sticks (r_f^B constant). The station executes only ``joint_q``; ``q_hand`` is the
reference of the tracking-error statistics. Used by the tests and benchmarks, and to
compare the analytic pinch model with the physics for the same hand motion.
"""

from __future__ import annotations

import math

import numpy as np

from drake_slide.checks import as_float_array, check_positive
from drake_slide.params import ArmLimits, PinchGraspParams
from planning.pinch.arm3r import Arm3R
from planning.pinch.plan import DynamicRegraspPlan, hermite

__all__ = [
    "HandMotion",
    "minimum_jerk_hand_motion",
    "plan_from_hand_motion",
    "velocity_pulse_hand_motion",
]


class HandMotion:
    """Sampled hand poses [x, y, theta] with their first two derivatives, shape (N, 3)."""

    def __init__(self, t, pose, velocity, acceleration):
        self.t = as_float_array("t", t)
        n = self.t.shape[0]
        self.pose = as_float_array("pose", pose, (n, 3))
        self.velocity = as_float_array("velocity", velocity, (n, 3))
        self.acceleration = as_float_array("acceleration", acceleration, (n, 3))
        if n < 2 or np.any(np.diff(self.t) <= 0):
            raise ValueError("t breaks 'at least 2 strictly increasing samples'")


def minimum_jerk_hand_motion(*, start, delta, duration: float, hold_before: float = 0.0,
                             hold_after: float = 0.0, dt: float = 0.002) -> HandMotion:
    """Rest-to-rest minimum-jerk move of the hand from ``start`` by ``delta`` [m, m, rad].

    Peak speed 1.875 |delta| / T and peak acceleration 5.7735 |delta| / T^2. Holds
    ``hold_before`` and ``hold_after`` seconds at the ends.
    """
    start = as_float_array("start", start, (3,))
    delta = as_float_array("delta", delta, (3,))
    check_positive("duration", duration)
    check_positive("dt", dt)
    total = hold_before + duration + hold_after
    n = int(math.ceil(total / dt)) + 1
    t = np.linspace(0.0, total, n)
    s = np.clip((t - hold_before) / duration, 0.0, 1.0)
    shape = s**3 * (10 - 15 * s + 6 * s * s)
    shape_d = 30 * s * s * (1 - s) ** 2 / duration
    shape_dd = 60 * s * (1 - s) * (1 - 2 * s) / duration**2
    return HandMotion(t, start + shape[:, None] * delta, shape_d[:, None] * delta,
                      shape_dd[:, None] * delta)


def _smoothstep(tau):
    """sigma = 10 tau^3 - 15 tau^4 + 6 tau^5, its integral and its two derivatives."""
    tau = np.clip(tau, 0.0, 1.0)
    sigma = tau**3 * (10 - 15 * tau + 6 * tau * tau)
    integral = tau**4 * (2.5 - 3 * tau + tau * tau)
    d1 = 30 * tau * tau * (1 - tau) ** 2
    d2 = 60 * tau * (1 - tau) * (1 - 2 * tau)
    return sigma, integral, d1, d2


def velocity_pulse_hand_motion(*, start, direction, peak_speed: float, rise_time: float,
                               fall_time: float, hold_before: float = 0.0,
                               hold_after: float = 0.0, dt: float = 0.001) -> HandMotion:
    """A straight hand translation whose speed rises smoothly to ``peak_speed`` in
    ``rise_time`` and falls back to rest in ``fall_time`` (minimum-jerk speed profiles).

    Peak accelerations are 1.875 peak_speed / rise_time and 1.875 peak_speed / fall_time:
    a sharp rise and a gentle fall make the object slip one way only (a clean test of the
    1-DOF Coulomb model of Sec. 4.1). The hand angle is constant.
    """
    start = as_float_array("start", start, (3,))
    u = as_float_array("direction", direction, (2,))
    norm = float(np.linalg.norm(u))
    if norm == 0:
        raise ValueError("direction = [0, 0] breaks 'non-zero'")
    u = u / norm
    for name, value in (("peak_speed", peak_speed), ("rise_time", rise_time),
                        ("fall_time", fall_time), ("dt", dt)):
        check_positive(name, value)
    total = hold_before + rise_time + fall_time + hold_after
    t = np.linspace(0.0, total, int(math.ceil(total / dt)) + 1)
    tau_r = (t - hold_before) / rise_time
    tau_f = (t - hold_before - rise_time) / fall_time
    s_r, i_r, d_r, _ = _smoothstep(tau_r)
    s_f, i_f, d_f, _ = _smoothstep(tau_f)
    rising = t < hold_before + rise_time
    speed = np.where(rising, peak_speed * s_r, peak_speed * (1 - s_f))
    accel = np.where(rising, peak_speed * d_r / rise_time, -peak_speed * d_f / fall_time)
    rise_distance = peak_speed * rise_time * i_r
    fall_distance = peak_speed * fall_time * (np.clip(tau_f, 0.0, 1.0) - i_f)
    distance = np.where(rising, rise_distance, peak_speed * rise_time * 0.5 + fall_distance)
    pose = np.tile(start, (t.size, 1))
    pose[:, :2] += distance[:, None] * u
    velocity = np.zeros_like(pose)
    velocity[:, :2] = speed[:, None] * u
    acceleration = np.zeros_like(pose)
    acceleration[:, :2] = accel[:, None] * u
    return HandMotion(t, pose, velocity, acceleration)


def plan_from_hand_motion(motion: HandMotion, *, r_f_B, arm: Arm3R,
                          params: PinchGraspParams | None = None,
                          limits: ArmLimits | None = None,
                          reason: str = "hand motion (not planned)") -> DynamicRegraspPlan:
    """A plan whose joints realise ``motion`` with ``arm``, the object assumed sticking.

    ``phase_times`` is [total, 0, 0] (one sticking phase). Raises ``ValueError`` when a
    pose is out of the arm's reach.
    """
    r = as_float_array("r_f_B", r_f_B, (3,))
    joints = arm.joint_motion(motion.pose, motion.velocity, motion.acceleration)
    joint_q = hermite(motion.t, joints.q, joints.qd)
    q_hand = hermite(motion.t, motion.pose, motion.velocity)
    # Sticking: theta_o = theta_f - theta_r, p_o = p_f - R(theta_o) r_xy (Eq. 4.18).
    theta_o = motion.pose[:, 2] - r[2]
    omega = motion.velocity[:, 2]
    c, s = np.cos(theta_o), np.sin(theta_o)
    r_world = np.stack([c * r[0] - s * r[1], s * r[0] + c * r[1]], axis=1)
    r_world_dot = omega[:, None] * np.stack([-r_world[:, 1], r_world[:, 0]], axis=1)
    q_object = np.column_stack([motion.pose[:, :2] - r_world, theta_o])
    q_object_dot = np.column_stack([motion.velocity[:, :2] - r_world_dot, omega])
    n = motion.t.shape[0]
    return DynamicRegraspPlan(
        success=True,
        reason=reason,
        r_init=r.copy(),
        r_goal=r.copy(),
        phase_times=np.array([motion.t[-1] - motion.t[0], 0.0, 0.0]),
        q_object=hermite(motion.t, q_object, q_object_dot),
        q_hand=q_hand,
        r_f_B=hermite(motion.t, np.tile(r, (n, 1)), np.zeros((n, 3))),
        joint_q=joint_q,
        params=PinchGraspParams() if params is None else params,
        limits=ArmLimits() if limits is None else limits,
        solver="none",
    )
