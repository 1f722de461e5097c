"""WAM joints 1, 4 and 6 as a planar 3R arm (Sec. 4.7, Tables 4.1-4.2).

With WAM joints q2 = q3 = pi/2 and q5 = 0 the axes of joints 1, 4 and 6 are parallel
and vertical, and the arm moves the hand in a horizontal plane (alpha = 0). From the
DH table of the WAM manual (``spec/hardware-facts.md``) the planar geometry is:

* link 1 runs from the joint-1 axis to the joint-4 axis, length sqrt(0.55^2 + 0.045^2)
  = 0.5518 m (Table 4.2: 0.552 m), at angle q1 + atan2(0.045, 0.55);
* link 2 runs to the joint-6 axis, length sqrt(0.30^2 + 0.045^2) = 0.3034 m
  (Table 4.2: 0.303 m), at absolute angle q1 + q4 - atan2(0.045, 0.30);
* link 3 runs along the flange axis (absolute angle q1 + q4 + q6) to the pinch pad
  centre, 0.287 m (Table 4.2; 0.06 m of wrist flange plus 0.227 m of gripper).

So the planar relative joint angles are theta = q + offsets with offsets
(atan2(0.045, 0.55), -atan2(0.045, 0.30) - atan2(0.045, 0.55), atan2(0.045, 0.30)).

The hand pose is the pose of the finger contact frame F, [x, y, theta_f], at the pad
centre. The thesis does not say how F's axes sit on the gripper; we put F's y-axis along
the gripper arm, pointing from the wrist out to the pads, and its x-axis along the hinge
axis of the top finger (y turned by -90 deg, z up), i.e.
theta_f = (link-3 angle) + ``finger_frame_angle`` with finger_frame_angle = -pi/2. The
choice matters: the relative angle r_f^B[2] of a grasp is measured from F's x-axis, so it
fixes how the object sits relative to the arm, and with it which regrasps the WAM can
drive. For the thesis' one-shot example the smallest share of the Table 4.1 rate limits a
plan needs is 0.63 with this convention, 0.78 at pi, 1.29 at 0 and 1.58 at +pi/2: only
the first two fit the thesis' own limits, and we take the one with the most room.

All functions are vectorised over a leading sample axis and written with numpy
ufuncs only, so they work on floats, on AutoDiffXd object arrays and on
:class:`planning.dual.Dual` values.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_slide import dual as dual_mod
from drake_slide.checks import as_float_array, check_in_range
from drake_slide.params import ArmLimits

__all__ = ["Arm3R", "JointTrajectorySamples", "WAM_PLANAR_OFFSETS"]

_D1 = math.atan2(0.045, 0.55)
_D2 = math.atan2(0.045, 0.30)
# Planar relative joint angle = WAM joint angle + offset, for joints (1, 4, 6).
WAM_PLANAR_OFFSETS = (_D1, -_D2 - _D1, _D2)


def _stack(items, axis=-1):
    if any(isinstance(x, dual_mod.Dual) for x in items):
        return dual_mod.stack(items, axis=axis)
    return np.stack([np.asarray(x) for x in items], axis=axis)


def _values(x) -> np.ndarray:
    if isinstance(x, dual_mod.Dual):
        return x.val
    x = np.asarray(x)
    if x.dtype == object:
        return np.vectorize(lambda e: e.value() if hasattr(e, "value") else float(e))(x)
    return x.astype(float)


def _clip(x, low, high):
    if isinstance(x, dual_mod.Dual):
        inside = (x.val > low) & (x.val < high)
        return dual_mod.Dual(np.clip(x.val, low, high), x.grad * inside[..., None])
    if isinstance(x, np.ndarray) and x.dtype == object:
        v = _values(x)
        out = x.copy()
        out[v <= low] = low
        out[v >= high] = high
        return out
    return np.clip(x, low, high)


def _add_constant(x, c):
    """x + c where c is a float array (keeps x's type)."""
    return x + np.asarray(c, dtype=float)


@dataclasses.dataclass(frozen=True)
class JointTrajectorySamples:
    """Joint positions, velocities and accelerations of WAM joints (1, 4, 6), shape (N, 3)."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


@dataclasses.dataclass(frozen=True)
class Arm3R:
    """The planar 3R arm: kinematics, inverse kinematics, Jacobians and limits."""

    # Link lengths L1, L2, L3 [m] (Table 4.2).
    link_lengths: tuple = (0.552, 0.303, 0.287)
    # Position of the joint-1 axis in the world plane W [m].
    base_xy: tuple = (0.0, 0.0)
    # World angle of the arm's zero direction [rad].
    base_angle: float = 0.0
    # Planar relative angle = WAM joint angle + offset, joints (1, 4, 6) [rad].
    joint_offsets: tuple = WAM_PLANAR_OFFSETS
    # Elbow branch: +1 keeps the planar elbow angle theta2 >= 0 (WAM J4 > 0.23 rad).
    elbow: int = 1
    # Angle of the finger frame's x-axis from the link-3 (flange) direction [rad].
    finger_frame_angle: float = -math.pi / 2
    # Smallest planar elbow angle |theta2| allowed (keeps away from the stretched
    # singularity; the "workspace" constraint) [rad].
    min_elbow_angle: float = 0.15
    limits: ArmLimits = dataclasses.field(default_factory=ArmLimits)

    def __post_init__(self):
        lengths = as_float_array("link_lengths", self.link_lengths, (3,))
        if np.any(lengths <= 0):
            raise ValueError(f"link_lengths = {lengths} breaks 'all entries > 0'")
        as_float_array("base_xy", self.base_xy, (2,))
        as_float_array("joint_offsets", self.joint_offsets, (3,))
        if self.elbow not in (1, -1):
            raise ValueError(f"elbow = {self.elbow!r} breaks 'elbow in (+1, -1)'")
        check_in_range("min_elbow_angle", self.min_elbow_angle, 0.0, math.pi / 2)

    # -- forward kinematics -------------------------------------------------------------
    def planar_angles(self, q):
        """Absolute link angles (phi1, phi12, phi123) for WAM joints q = (q1, q4, q6)."""
        off = self.joint_offsets
        phi1 = q[..., 0] + (self.base_angle + off[0])
        phi12 = phi1 + q[..., 1] + off[1]
        phi123 = phi12 + q[..., 2] + off[2]
        return phi1, phi12, phi123

    def forward_kinematics(self, q):
        """Hand pose [x, y, theta_f] for joints q (..., 3)."""
        l1, l2, l3 = self.link_lengths
        phi1, phi12, phi123 = self.planar_angles(q)
        x = self.base_xy[0] + l1 * np.cos(phi1) + l2 * np.cos(phi12) + l3 * np.cos(phi123)
        y = self.base_xy[1] + l1 * np.sin(phi1) + l2 * np.sin(phi12) + l3 * np.sin(phi123)
        return _stack([x, y, phi123 + self.finger_frame_angle])

    def wrist_position(self, q):
        """Position of the joint-6 axis (..., 2)."""
        l1, l2, _ = self.link_lengths
        phi1, phi12, _ = self.planar_angles(q)
        return _stack(
            [
                self.base_xy[0] + l1 * np.cos(phi1) + l2 * np.cos(phi12),
                self.base_xy[1] + l1 * np.sin(phi1) + l2 * np.sin(phi12),
            ]
        )

    def jacobian(self, q) -> np.ndarray:
        """d[x, y, theta_f]/d(q1, q4, q6), shape (..., 3, 3) (floats only)."""
        q = np.asarray(q, dtype=float)
        l1, l2, l3 = self.link_lengths
        phi1, phi12, phi123 = self.planar_angles(q)
        s1, s12, s123 = np.sin(phi1), np.sin(phi12), np.sin(phi123)
        c1, c12, c123 = np.cos(phi1), np.cos(phi12), np.cos(phi123)
        jac = np.zeros(q.shape[:-1] + (3, 3))
        jac[..., 0, 0] = -l1 * s1 - l2 * s12 - l3 * s123
        jac[..., 0, 1] = -l2 * s12 - l3 * s123
        jac[..., 0, 2] = -l3 * s123
        jac[..., 1, 0] = l1 * c1 + l2 * c12 + l3 * c123
        jac[..., 1, 1] = l2 * c12 + l3 * c123
        jac[..., 1, 2] = l3 * c123
        jac[..., 2, :] = 1.0
        return jac

    def jacobian_dot(self, q, qd) -> np.ndarray:
        """Time derivative of :meth:`jacobian` along joint velocity qd (floats only)."""
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        l1, l2, l3 = self.link_lengths
        phi1, phi12, phi123 = self.planar_angles(q)
        w1 = qd[..., 0]
        w12 = w1 + qd[..., 1]
        w123 = w12 + qd[..., 2]
        a1, a12, a123 = l1 * w1, l2 * w12, l3 * w123
        c1, c12, c123 = np.cos(phi1), np.cos(phi12), np.cos(phi123)
        s1, s12, s123 = np.sin(phi1), np.sin(phi12), np.sin(phi123)
        jd = np.zeros(q.shape[:-1] + (3, 3))
        jd[..., 0, 0] = -a1 * c1 - a12 * c12 - a123 * c123
        jd[..., 0, 1] = -a12 * c12 - a123 * c123
        jd[..., 0, 2] = -a123 * c123
        jd[..., 1, 0] = -a1 * s1 - a12 * s12 - a123 * s123
        jd[..., 1, 1] = -a12 * s12 - a123 * s123
        jd[..., 1, 2] = -a123 * s123
        return jd

    # -- inverse kinematics -------------------------------------------------------------
    def link3_angle(self, pose):
        """World angle of link 3 for a finger-frame pose (removes finger_frame_angle)."""
        return pose[..., 2] - self.finger_frame_angle

    def elbow_cosine(self, pose):
        """cos(theta2) needed to reach ``pose``; |value| > 1 means out of reach."""
        l1, l2, l3 = self.link_lengths
        phi = self.link3_angle(pose)
        wx = pose[..., 0] - l3 * np.cos(phi) - self.base_xy[0]
        wy = pose[..., 1] - l3 * np.sin(phi) - self.base_xy[1]
        return (wx * wx + wy * wy - (l1 * l1 + l2 * l2)) / (2.0 * l1 * l2)

    def workspace_margin(self, pose):
        """Reach margin: >= 0 when cos(min_elbow_angle) >= cos(theta2) >= -cos(min_elbow_angle).

        Returns two margins (..., 2): [cos(theta_min) - c2, c2 + cos(theta_min)].
        """
        c2 = self.elbow_cosine(pose)
        cmax = math.cos(self.min_elbow_angle)
        return _stack([cmax - c2, c2 + cmax])

    def inverse_kinematics(self, pose, *, clip: bool = False, continuous: bool = True):
        """WAM joints (q1, q4, q6) that put the finger frame at ``pose`` (..., 3).

        Closed form with the configured elbow branch. ``continuous`` unwraps q1 and q6
        along the leading (time) axis so a trajectory has no 2*pi jumps. With ``clip``
        an unreachable pose is clipped to the reach boundary (for optimisers that need
        finite values); otherwise it raises ``ValueError``.
        """
        l1, l2, l3 = self.link_lengths
        c2 = self.elbow_cosine(pose)
        c2v = _values(c2)
        if not clip and np.any(np.abs(c2v) > 1.0):
            bad = int(np.argmax(np.abs(np.atleast_1d(c2v))))
            raise ValueError(
                f"pose = {_values(pose).reshape(-1, 3)[bad]} is out of the arm's reach "
                f"(elbow cosine {np.atleast_1d(c2v)[bad]:.4f} breaks |cos(theta2)| <= 1)"
            )
        # Clip at the workspace boundary (elbow angle >= min_elbow_angle): out-of-reach
        # poses then map to a regular configuration with finite joint rates, and the
        # workspace constraint pulls an optimiser back.
        c_lim = math.cos(self.min_elbow_angle) if clip else 1.0 - 1e-12
        c2 = _clip(c2, -c_lim, c_lim)
        theta2 = self.elbow * np.arccos(c2)
        phi = self.link3_angle(pose)
        wx = pose[..., 0] - l3 * np.cos(phi) - self.base_xy[0]
        wy = pose[..., 1] - l3 * np.sin(phi) - self.base_xy[1]
        theta1 = (
            np.arctan2(wy, wx)
            - np.arctan2(l2 * np.sin(theta2), l1 + l2 * np.cos(theta2))
            - self.base_angle
        )
        off = self.joint_offsets
        q1 = theta1 - off[0]
        q4 = theta2 - off[1]
        q6 = phi - self.base_angle - theta1 - theta2 - off[2]
        # Choose the 2*pi branches: first sample in (-pi, pi], then continuous in time.
        q1v, q6v = _values(q1), _values(q6)
        shift1 = -2 * np.pi * np.round(q1v / (2 * np.pi))
        shift6 = -2 * np.pi * np.round(q6v / (2 * np.pi))
        if continuous and q1v.ndim >= 1 and q1v.shape[0] > 1:
            shift1 = np.unwrap(q1v, axis=0) - q1v
            shift1 = shift1 - 2 * np.pi * np.round((q1v[0] + shift1[0]) / (2 * np.pi))
            shift6 = np.unwrap(q6v, axis=0) - q6v
            shift6 = shift6 - 2 * np.pi * np.round((q6v[0] + shift6[0]) / (2 * np.pi))
        return _stack([_add_constant(q1, shift1), q4, _add_constant(q6, shift6)])

    def joint_motion(self, pose, pose_dot, pose_ddot, *, clip: bool = False):
        """Joint positions, velocities and accelerations for a hand motion (..., 3) each.

        Velocities solve J(q) qd = pose_dot and accelerations J qdd = pose_ddot - Jdot qd,
        written out for the 3R structure (2-link wrist problem plus the last joint), so
        it works on floats, AutoDiffXd and Duals.
        """
        l1, l2, l3 = self.link_lengths
        q = self.inverse_kinematics(pose, clip=clip)
        phi1, phi12, phi123 = self.planar_angles(q)
        c1, s1 = np.cos(phi1), np.sin(phi1)
        c12, s12 = np.cos(phi12), np.sin(phi12)
        cf, sf = np.cos(phi123), np.sin(phi123)
        thd = pose_dot[..., 2]
        thdd = pose_ddot[..., 2]
        # Wrist velocity and acceleration from the finger frame motion.
        vwx = pose_dot[..., 0] + l3 * sf * thd
        vwy = pose_dot[..., 1] - l3 * cf * thd
        awx = pose_ddot[..., 0] + l3 * (sf * thdd + cf * thd * thd)
        awy = pose_ddot[..., 1] + l3 * (-cf * thdd + sf * thd * thd)
        # 2-link Jacobian [[-l1 s1 - l2 s12, -l2 s12], [l1 c1 + l2 c12, l2 c12]].
        j11 = -l1 * s1 - l2 * s12
        j12 = -l2 * s12
        j21 = l1 * c1 + l2 * c12
        j22 = l2 * c12
        det = j11 * j22 - j12 * j21
        qd1 = (j22 * vwx - j12 * vwy) / det
        qd4 = (-j21 * vwx + j11 * vwy) / det
        qd6 = thd - qd1 - qd4
        w1 = qd1
        w12 = qd1 + qd4
        # Centripetal terms of the 2-link arm.
        bx = -l1 * c1 * w1 * w1 - l2 * c12 * w12 * w12
        by = -l1 * s1 * w1 * w1 - l2 * s12 * w12 * w12
        rx = awx - bx
        ry = awy - by
        qdd1 = (j22 * rx - j12 * ry) / det
        qdd4 = (-j21 * rx + j11 * ry) / det
        qdd6 = thdd - qdd1 - qdd4
        return JointTrajectorySamples(
            q=q, qd=_stack([qd1, qd4, qd6]), qdd=_stack([qdd1, qdd4, qdd6])
        )

    # -- limits -------------------------------------------------------------------------
    def limit_margins(self, motion: JointTrajectorySamples, *, scale: float = 1.0) -> dict:
        """Signed limit margins (>= 0 satisfied) of a joint motion, per kind, shape (..., 6).

        ``scale`` < 1 tightens the velocity and acceleration limits (planning margin).
        """
        lim = self.limits

        def margins(x, low, high, s):
            return _stack([x - s * low, s * high - x], axis=-1).reshape(
                _values(x).shape[:-1] + (6,)
            )

        return {
            "joint_position": margins(motion.q, lim.position_min, lim.position_max, 1.0),
            "joint_velocity": margins(motion.qd, lim.velocity_min, lim.velocity_max, scale),
            "joint_acceleration": margins(
                motion.qdd, lim.acceleration_min, lim.acceleration_max, scale
            ),
        }

    def wam_configuration(self, q146, *, q7: float = 0.0) -> np.ndarray:
        """The 7 WAM joint angles for planar joints (q1, q4, q6): q2 = q3 = pi/2, q5 = 0."""
        q146 = np.asarray(q146, dtype=float)
        out = np.zeros(q146.shape[:-1] + (7,))
        out[..., 0] = q146[..., 0]
        out[..., 1] = math.pi / 2
        out[..., 2] = math.pi / 2
        out[..., 3] = q146[..., 1]
        out[..., 4] = 0.0
        out[..., 5] = q146[..., 2]
        out[..., 6] = q7
        return out
