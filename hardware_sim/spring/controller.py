"""The Allegro hand's 333 Hz torque controller: two programmed springs, Eq. (5.37).

For the two grasping fingers (finger 1 = ring, finger 2 = index by default)

    tau_i = J_i^T K_i (p_0i - p_fi) + N_i^T (kp_n (q_i,0 - q_i) - kd_n qdot_i) - tau_g,i

with p_fi the fingertip-sphere centre and J_i its 3 x 4 translational Jacobian, both in
the thesis' hand frame H and both evaluated from the joint encoders on the
controller's *own* kinematic model (a hand-only ``MultibodyPlant`` with the palm fixed,
not the station's plant); K_i = blockdiag(K_i^H, k_out) and p_0i = (p_0i^H, 0): the
programmed in-plane spring of Table 5.1 plus an out-of-plane spring that keeps the
fingertip in the plane. A finger has 4 joints and a 3-D spring, so one joint motion
(the null space N_i = I - J_i^+ J_i) is left free; a weak joint PD towards the initial
posture, projected on it, holds it without changing the fingertip force. tau_g is the
fingers' gravity torque at the constant commanded hand orientation (optional,
``HandConfig.gravity_compensation``). The middle finger and the thumb are parked under
joint PD. Every torque is clipped to the joints' 0.7 N m effort limit.

Timing: a periodic discrete update at ``HandConfig.period`` (0.003 s) reads the encoders
and stores the torque, which the output holds until the next tick (like the Allegro's
CAN loop).
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector, LeafSystem

from hardware_sim.common.models import make_parser
from hardware_sim.spring.models import FINGER_FIRST_JOINT, HAND_URL, JOINT_EFFORT
from hardware_sim.spring.scenario import HandConfig

__all__ = ["HandKinematics", "HandSpringController", "make_hand_control_plant"]


def make_hand_control_plant(*, gravity_in_palm) -> MultibodyPlant:
    """The controller's model: the hand alone, palm welded at the origin, gravity in palm axes."""
    plant = MultibodyPlant(0.0)
    (hand,) = make_parser(plant).AddModelsFromUrl(HAND_URL)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("allegro_palm", hand),
                     RigidTransform())
    plant.mutable_gravity_field().set_gravity_vector(np.asarray(gravity_in_palm, float))
    plant.Finalize()
    return plant


class HandKinematics:
    """Fingertip positions and Jacobians in H from joint angles, on a hand-only plant."""

    def __init__(self, plant: MultibodyPlant, X_PalmH: RigidTransform):
        self.plant = plant
        self.context = plant.CreateDefaultContext()
        self.palm = plant.GetFrameByName("allegro_palm")
        self.tips = {name: plant.GetFrameByName(f"{name}_tip")
                     for name in ("index", "middle", "ring", "thumb")}
        self.R_HPalm = X_PalmH.rotation().inverse().matrix()
        self.p_PalmH = X_PalmH.translation()

    def set(self, q) -> None:
        self.plant.SetPositions(self.context, np.asarray(q, float))

    def tip_H(self, finger: str) -> np.ndarray:
        """Fingertip-sphere centre of ``finger`` in H [m] (call :meth:`set` first)."""
        p = self.plant.CalcPointsPositions(self.context, self.tips[finger], np.zeros(3),
                                           self.palm)[:, 0]
        return self.R_HPalm @ (p - self.p_PalmH)

    def jacobian_H(self, finger: str) -> np.ndarray:
        """3 x 4 translational Jacobian of the fingertip in H w.r.t. the finger's joints."""
        full = self.plant.CalcJacobianTranslationalVelocity(
            self.context, JacobianWrtVariable.kV, self.tips[finger], np.zeros(3), self.palm,
            self.palm)
        first = FINGER_FIRST_JOINT[finger]
        return self.R_HPalm @ full[:, first:first + 4]

    def angular_jacobian_H(self, finger: str) -> np.ndarray:
        """3 x 4 angular-velocity Jacobian of the fingertip link in H."""
        full = self.plant.CalcJacobianSpatialVelocity(
            self.context, JacobianWrtVariable.kV, self.tips[finger], np.zeros(3), self.palm,
            self.palm)
        first = FINGER_FIRST_JOINT[finger]
        return self.R_HPalm @ full[:3, first:first + 4]

    def gravity_torques(self) -> np.ndarray:
        """Torques (16) that cancel the fingers' weight: -tau_g(q)."""
        return -self.plant.CalcGravityGeneralizedForces(self.context)

    def solve_tip(self, finger: str, target_H, q_guess, *, iterations: int = 60) -> np.ndarray:
        """Joint angles (16) putting ``finger``'s tip at ``target_H`` (damped Gauss-Newton
        from ``q_guess``, regularised towards it). Returns q; check the residual."""
        q = np.array(q_guess, float)
        first = FINGER_FIRST_JOINT[finger]
        target = np.asarray(target_H, float)
        for _ in range(iterations):
            self.set(q)
            error = target - self.tip_H(finger)
            if np.linalg.norm(error) < 1e-10:
                break
            jac = self.jacobian_H(finger)
            step = jac.T @ np.linalg.solve(jac @ jac.T + 1e-8 * np.eye(3), error)
            q[first:first + 4] += step
        self.set(q)
        return q


class HandSpringController(LeafSystem):
    """The 333 Hz Eq. (5.37) controller (see the module docstring).

    Input ``hand_state`` (q, v of the 16 hand joints); outputs ``torque`` (16, held) and
    ``fingertips_H`` (p_f1^H, p_f2^H from the encoders at the last tick, 6).
    """

    def __init__(self, *, config: HandConfig, kinematics: HandKinematics, q_initial):
        super().__init__()
        self._config = config
        self._kin = kinematics
        self._fingers = (config.finger_1, config.finger_2)
        k_out = config.out_of_plane_stiffness
        self._stiffness = []
        self._rest = []
        for k2, p0 in zip(config.stiffnesses, config.rest_points):
            k3 = np.zeros((3, 3))
            k3[:2, :2] = k2
            k3[2, 2] = k_out
            self._stiffness.append(k3)
            self._rest.append(np.array([p0[0], p0[1], 0.0]))
        # Finger 1 touches the object's left side (contact towards +x_H), finger 2 the
        # right side (-x_H).
        offset = config.contact_point_offset
        self._levers = (np.array([offset, 0.0, 0.0]), np.array([-offset, 0.0, 0.0]))
        self._q_nominal = np.array(q_initial, float)
        parked = {"middle": config.parked_middle, "thumb": config.parked_thumb}
        self._parked = [(FINGER_FIRST_JOINT[name], np.asarray(posture, float))
                        for name, posture in parked.items()]
        self.state_input = self.DeclareVectorInputPort("hand_state", 32)
        torque0, tips0 = self.compute(np.concatenate([q_initial, np.zeros(16)]))
        self._state_index = self.DeclareDiscreteState(BasicVector(np.concatenate([torque0,
                                                                                  tips0])))
        self.DeclarePeriodicDiscreteUpdateEvent(config.period, 0.0, self._tick)
        self.DeclareVectorOutputPort("torque", 16, self._torque,
                                     prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("fingertips_H", 6, self._tips,
                                     prerequisites_of_calc={self.xd_ticket()})

    def compute(self, x) -> tuple[np.ndarray, np.ndarray]:
        """Torques (16, clipped) and fingertips in H (6) for hand state ``x`` (32)."""
        q, v = x[:16], x[16:]
        kin = self._kin
        kin.set(q)
        tau = kin.gravity_torques() if self._config.gravity_compensation else np.zeros(16)
        tips = []
        for finger, k3, p0, lever in zip(self._fingers, self._stiffness, self._rest,
                                         self._levers):
            first = FINGER_FIRST_JOINT[finger]
            joints = slice(first, first + 4)
            p = kin.tip_H(finger)
            jac = kin.jacobian_H(finger)
            tips.append(p)
            force = k3 @ (p0 - p)
            # Apply the spring force at the expected contact point p + lever (the sphere's
            # surface towards the object): J_q = J_c - [lever]x J_w.
            jac_q = jac - _skew(lever) @ kin.angular_jacobian_H(finger) if lever.any() else jac
            tau[joints] += jac_q.T @ force
            null = np.eye(4) - jac.T @ np.linalg.solve(jac @ jac.T, jac)
            posture = self._config.null_space_kp * (self._q_nominal[joints] - q[joints]) \
                - self._config.null_space_kd * v[joints]
            tau[joints] += null.T @ posture
        for first, posture in self._parked:
            joints = slice(first, first + 4)
            tau[joints] += self._config.parked_kp * (posture - q[joints]) \
                - self._config.parked_kd * v[joints]
        return np.clip(tau, -JOINT_EFFORT, JOINT_EFFORT), np.concatenate(tips)

    def _tick(self, context, state) -> None:
        torque, tips = self.compute(self.state_input.Eval(context))
        state.get_mutable_vector().SetFromVector(np.concatenate([torque, tips]))

    def _torque(self, context, output) -> None:
        output.SetFromVector(context.get_discrete_state_vector().value()[:16])

    def _tips(self, context, output) -> None:
        output.SetFromVector(context.get_discrete_state_vector().value()[16:])


def _skew(v) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


class JointFriction(LeafSystem):
    """Coulomb joint friction of the physics, -f tanh(v / 0.01 rad/s) (16 hand joints)."""

    def __init__(self, friction: float):
        super().__init__()
        self._friction = float(friction)
        self.state_input = self.DeclareVectorInputPort("hand_state", 32)
        self.DeclareVectorOutputPort("torque", 16, self._calc)

    def _calc(self, context, output) -> None:
        v = self.state_input.Eval(context)[16:]
        output.SetFromVector(-self._friction * np.tanh(v / 0.01))
