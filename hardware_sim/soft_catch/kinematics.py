"""End-point kinematics of the WAM with the palm board, and the joint-reference integrator.

The *end-point* E of the soft catch is the point one ball radius above the palm centre
along the palm normal: where the ball's centre is when it rests on the palm centre, so
Eqs. (3.1)-(3.4) match E to the ball centre. E's frame has the palm's orientation.

:class:`EndPointKinematics` evaluates E's pose, Jacobian (6 x 7, [angular; linear], world
frame) and bias acceleration (Jdot v) on a ``MultibodyPlant`` of the arm (the
controller's control plant). :class:`JointReferenceIntegrator` turns an end-point target
(pose, velocity, acceleration) into the WAM joint reference by *resolved-acceleration*
kinematics with a damped least-squares inverse (chosen over Drake's
``DoDifferentialInverseKinematics`` because the computed-torque controller needs a
consistent joint acceleration feed-forward, which a velocity-level QP does not give, and
because the reference must be integrable ahead of time to check a catch before
committing to it)::

    qdd = J+ (A_d + kd (V_d - J v) + kp e_X - Jdot v) + (I - J+ J) (kp_n (q_nom - q) - kd_n v)

with e_X = [log(R_d R^T); p_d - p], J+ = J^T (J J^T + lambda^2 I)^-1. The reference
(q, v, qdd) is integrated exactly for a constant acceleration per step, and every step
is checked against the joint position, velocity and acceleration limits; a step that
would break one is limited by saturating the offending joints and re-solving the task
with the others (saturation in the null space), and the first such event is reported
(joint, kind, value, limit, time).
"""

from __future__ import annotations

import copy
import dataclasses
import math
from typing import NamedTuple

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable

from drake_slide.checks import as_float_array

__all__ = [
    "EndPointKinematics",
    "EndPointTarget",
    "JointLimits",
    "JointReferenceIntegrator",
    "LimitViolation",
    "rotation_error",
]


def rotation_error(R_desired: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Rotation vector [rad] (world frame) that turns ``R`` into ``R_desired``."""
    angle_axis = RotationMatrix(R_desired @ R.T).ToAngleAxis()
    return angle_axis.angle() * angle_axis.axis()


class EndPointTarget(NamedTuple):
    """The desired end-point motion at one instant (world frame)."""

    position: np.ndarray  # [m]
    velocity: np.ndarray  # [m/s]
    acceleration: np.ndarray  # [m/s^2]
    rotation: np.ndarray  # R_WE (3, 3)


@dataclasses.dataclass(frozen=True)
class LimitViolation:
    """The first joint limit the reference broke."""

    time: float  # [s]
    joint: int  # WAM joint number 1-7
    kind: str  # "position", "velocity" or "acceleration"
    value: float  # [rad], [rad/s] or [rad/s^2]
    low: float
    high: float

    @property
    def reason(self) -> str:
        unit = {"position": "rad", "velocity": "rad/s", "acceleration": "rad/s^2"}[self.kind]
        return (f"WAM joint {self.joint} {self.kind} = {self.value:.4g} {unit} at t = "
                f"{self.time:.3f} s breaks '{self.low:.4g} <= {self.kind} <= {self.high:.4g} "
                f"{unit}'")


@dataclasses.dataclass(frozen=True)
class JointLimits:
    """Joint position [rad], velocity [rad/s] and acceleration [rad/s^2] limits (7 each)."""

    position_min: np.ndarray
    position_max: np.ndarray
    velocity_max: np.ndarray
    acceleration_max: np.ndarray

    def first_violation(self, t: float, q, v, a) -> LimitViolation | None:
        """The first limit that (q, v, a) breaks at time ``t``, or None."""
        checks = (("position", q, self.position_min, self.position_max),
                  ("velocity", v, -self.velocity_max, self.velocity_max),
                  ("acceleration", a, -self.acceleration_max, self.acceleration_max))
        for kind, values, low, high in checks:
            bad = np.nonzero((values < low) | (values > high))[0]
            if bad.size:
                i = int(bad[0])
                return LimitViolation(time=float(t), joint=i + 1, kind=kind,
                                      value=float(values[i]), low=float(low[i]),
                                      high=float(high[i]))
        return None


class EndPointKinematics:
    """Pose, Jacobian and bias acceleration of the end-point E on an arm plant."""

    def __init__(self, *, plant: MultibodyPlant, frame: Frame, X_FE: RigidTransform):
        """``frame``: a frame of ``plant`` fixed to the palm; ``X_FE``: E in it."""
        self.plant = plant
        self._context = plant.CreateDefaultContext()
        self._frame = frame
        self._world = plant.world_frame()
        self._X_FE = X_FE
        self._p_FE = X_FE.translation().reshape(3, 1)
        self._q = None
        self._v = None

    def _set(self, q, v=None) -> None:
        if self._q is None or not np.array_equal(q, self._q):
            self.plant.SetPositions(self._context, q)
            self._q = np.array(q, dtype=float)
            self._v = None
        if v is not None and (self._v is None or not np.array_equal(v, self._v)):
            self.plant.SetVelocities(self._context, v)
            self._v = np.array(v, dtype=float)

    def pose(self, q) -> RigidTransform:
        """X_WE at joint positions ``q``."""
        self._set(q)
        return self._frame.CalcPoseInWorld(self._context) @ self._X_FE

    def frame_pose(self, q, frame: Frame) -> RigidTransform:
        """X_W(frame) at ``q`` (any frame of the plant)."""
        self._set(q)
        return frame.CalcPoseInWorld(self._context)

    def jacobian(self, q) -> np.ndarray:
        """J (6, 7): E's spatial velocity [w; v] in the world = J qdot."""
        self._set(q)
        return self.plant.CalcJacobianSpatialVelocity(
            self._context, JacobianWrtVariable.kV, self._frame, self._p_FE, self._world,
            self._world)

    def bias(self, q, v) -> np.ndarray:
        """Jdot v (6): E's spatial acceleration at zero joint acceleration."""
        self._set(q, v)
        return self.plant.CalcBiasSpatialAcceleration(
            self._context, JacobianWrtVariable.kV, self._frame, self._p_FE, self._world,
            self._world).get_coeffs()

    def velocity(self, q, v) -> np.ndarray:
        """E's spatial velocity [w; v] (6)."""
        return self.jacobian(q) @ np.asarray(v, float)


class JointReferenceIntegrator:
    """Resolved-acceleration joint reference for an end-point target (module docstring)."""

    def __init__(self, *, kinematics: EndPointKinematics, limits: JointLimits,
                 nominal_posture, position_kp: float, position_kd: float, rotation_kp: float,
                 rotation_kd: float, damping: float, posture_kp: float, posture_kd: float):
        self.kinematics = kinematics
        self.limits = limits
        self.nominal = as_float_array("nominal_posture", nominal_posture, (7,))
        self._kp = np.array([rotation_kp] * 3 + [position_kp] * 3)
        self._kd = np.array([rotation_kd] * 3 + [position_kd] * 3)
        self._damping2 = float(damping) ** 2
        self._posture_kp = float(posture_kp)
        self._posture_kd = float(posture_kd)

    def _task(self, q, v, target: EndPointTarget):
        """(J, A, posture): Jacobian, commanded spatial acceleration minus the bias, and the
        null-space posture acceleration."""
        J = self.kinematics.jacobian(q)
        X = self.kinematics.pose(q)
        bias = self.kinematics.bias(q, v)
        V = J @ v
        error = np.concatenate([rotation_error(target.rotation, X.rotation().matrix()),
                                target.position - X.translation()])
        V_d = np.concatenate([np.zeros(3), target.velocity])
        A_d = np.concatenate([np.zeros(3), target.acceleration])
        A = A_d + self._kd * (V_d - V) + self._kp * error - bias
        posture = self._posture_kp * (self.nominal - q) - self._posture_kd * v
        return J, A, posture

    def _solve(self, J, A, posture, free, fixed) -> np.ndarray:
        """Damped least squares for the free joints, the others fixed at ``fixed``."""
        a = fixed.copy()
        Jf = J[:, free]
        rhs = A - J[:, ~free] @ fixed[~free]
        J_pinv = Jf.T @ np.linalg.solve(Jf @ Jf.T + self._damping2 * np.eye(6), np.eye(6))
        a[free] = J_pinv @ rhs + (np.eye(int(free.sum())) - J_pinv @ Jf) @ posture[free]
        return a

    def bounds(self, q, v, h: float) -> tuple[np.ndarray, np.ndarray]:
        """Per-joint acceleration bounds for a step of ``h`` that keeps the acceleration,
        the next velocity and the next position within the limits (a joint already beyond
        one is given the braking acceleration that stops it within the step)."""
        lim = self.limits
        low = np.maximum.reduce([-lim.acceleration_max, (-lim.velocity_max - v) / h,
                                 2.0 * (lim.position_min - q - h * v) / (h * h)])
        high = np.minimum.reduce([lim.acceleration_max, (lim.velocity_max - v) / h,
                                  2.0 * (lim.position_max - q - h * v) / (h * h)])
        empty = low > high
        if np.any(empty):
            brake = np.clip(-v / h, -lim.acceleration_max, lim.acceleration_max)
            low = np.where(empty, brake, low)
            high = np.where(empty, brake, high)
        return low, high

    def acceleration(self, q, v, target: EndPointTarget, h: float | None = None,
                     ) -> tuple[np.ndarray, np.ndarray]:
        """(qdd, qdd_free): the limited and the unlimited resolved acceleration (7 each).

        Limits by saturation in the null space (Flacco et al.'s SNS, simplified): the joint
        that most exceeds its bounds (:meth:`bounds` for a step of ``h``) is fixed at its
        bound and the task is re-solved with the remaining joints, until all fit. Without
        ``h`` the acceleration is not limited.
        """
        J, A, posture = self._task(q, v, target)
        free = np.ones(7, dtype=bool)
        fixed = np.zeros(7)
        a = unlimited = self._solve(J, A, posture, free, fixed)
        if h is None:
            return a, unlimited
        low, high = self.bounds(q, v, h)
        for _ in range(7):
            over = np.maximum(low - a, a - high)
            over[~free] = -np.inf
            worst = int(np.argmax(over))
            if over[worst] <= 1e-12:
                break
            fixed[worst] = np.clip(a[worst], low[worst], high[worst])
            free[worst] = False
            if not np.any(free):
                a = fixed.copy()
                break
            a = self._solve(J, A, posture, free, fixed)
        return np.clip(a, low, high), unlimited

    def step(self, t: float, q, v, a, h: float, target_next: EndPointTarget):
        """Advance (q, v) by ``h`` with the constant acceleration ``a``; return the new
        (q, v, a_next, violation): a_next for ``target_next``, limited for the next step of
        ``h``, and ``violation`` the first limit that the unlimited acceleration (or the new
        state) breaks, or None."""
        q_next = q + h * v + 0.5 * h * h * a
        v_next = v + h * a
        a_next, unlimited = self.acceleration(q_next, v_next, target_next, h)
        violation = self.limits.first_violation(t + h, q_next, v_next, unlimited)
        return q_next, v_next, a_next, violation

    def scaled(self, fraction: float) -> JointReferenceIntegrator:
        """A copy checking ``fraction`` of the velocity and acceleration limits."""
        lim = self.limits
        clone = copy.copy(self)
        clone.limits = JointLimits(position_min=lim.position_min,
                                   position_max=lim.position_max,
                                   velocity_max=fraction * lim.velocity_max,
                                   acceleration_max=fraction * lim.acceleration_max)
        return clone


def level_rotation(yaw: float = 0.0) -> np.ndarray:
    """R_WE of a level palm (normal up) whose flange axis points along world ``yaw``."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
