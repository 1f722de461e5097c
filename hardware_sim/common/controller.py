"""The WAM joint controller of the station (Sec. 4.7) and its joint reference.

The controller is a Drake ``Diagram`` of C++ systems (:func:`add_wam_controller`); it
runs at 500 Hz, like libbarrett's real-time loop, because its torque passes through a
``ZeroOrderHold`` that samples it every ``period`` and holds it until the next tick:

    tau = clip(ID(q, v, qdd_d) + clip(kp (q_d - q) + kd (v_d - v), +-tau_fb), +-tau_max)

* ID is the computed-torque feed-forward: ``InverseDynamics`` (M(q) qdd_d + C(q, v) v
  - tau_g(q)) of a *control model* -- the WAM with the gripper lumped into one rigid
  body of the same composite inertia, without the object -- at the measured q, v and
  the desired acceleration;
* kp, kd are libbarrett's joint PD gains (torque units), computed by stateless C++
  primitives with the arithmetic of Drake's ``PidController`` at ki = 0 (same numbers)
  but without its integral, a continuous state that made the simulator integrate
  between all events; tau_fb is libbarrett's ``control_signal_limit``, which saturates
  only the feedback part (libbarrett adds gravity compensation after it), and tau_max
  the joint effort limits.

Timing: at tick t_k the hold samples the torque computed from the encoders at t_k; the
plant's step at t_k still uses the previous sample, so a reading acts from the next
plant step on (a 1 ms compute latency at dt = 1 ms, cf. the 0.6-1.2 ms loop time of
Sec. 3.3) and is held for one period.

Without an integral term the unmodelled object weight (0.48 N) leaves a static sag of
the joints that carry it (about 2 mrad at joint 5, 1.5 mrad at joint 7): out of the
plane of motion, since joints 1, 4, 6 are vertical; it tilts the pads by < 0.2 deg.

The reference is a 7-row ``PiecewisePolynomial`` on the station clock, built by
:func:`joint_reference`: a minimum-jerk move (an exact quintic) from the current
command to a plan's start configuration, the plan's joints (1, 4, 6) with joints
2, 3, 5, 7 held, then a hold. With ``reference_input=True`` the reference comes instead
from two input ports, for a reference computed online by another system (the soft
catch of Sec. 3.4 replans every tick).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import SpatialInertia
from pydrake.polynomial import Polynomial
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import (
    Adder,
    ConstantVectorSource,
    Demultiplexer,
    Gain,
    PassThrough,
    Saturation,
    TrajectorySource,
    ZeroOrderHold,
)
from pydrake.trajectories import PiecewisePolynomial

from drake_slide.checks import as_float_array, check_positive
from hardware_sim.common.models import PLANAR_HOLD, WAM_URL, make_parser
from hardware_sim.common.scenario import ControllerConfig

__all__ = [
    "PLANAR_JOINT_INDICES",
    "WamController",
    "add_wam_controller",
    "hold_trajectory",
    "joint_reference",
    "make_control_plant",
    "minimum_jerk_duration",
]

PLANAR_JOINT_INDICES = (0, 3, 5)  # WAM joints 1, 4, 6 in the 7-vector
HELD_JOINT_INDICES = (1, 2, 4, 6)  # WAM joints 2, 3, 5, 7
_HOLD_TAIL = 1.0  # length of the final constant segment [s] (values clamp beyond it)


def minimum_jerk_duration(distance, *, max_velocity: float, max_acceleration: float) -> float:
    """Shortest minimum-jerk duration moving ``distance`` within the peak rate limits [s].

    A minimum-jerk move of d over T peaks at speed 1.875 d / T and acceleration
    5.7735 d / T^2.
    """
    check_positive("max_velocity", max_velocity)
    check_positive("max_acceleration", max_acceleration)
    d = float(np.max(np.abs(np.atleast_1d(distance)))) if np.size(distance) else 0.0
    return max(1.875 * d / max_velocity, float(np.sqrt(5.7735 * d / max_acceleration)))


def _constant_column(q) -> np.ndarray:
    return np.array([[Polynomial(float(x))] for x in q], dtype=object)


def _minimum_jerk_column(q0, q1, duration: float) -> np.ndarray:
    """Quintic q0 + d (10 s^3 - 15 s^4 + 6 s^5), s = tau / T, as segment polynomials."""
    rows = []
    for a, b in zip(q0, q1):
        d = float(b - a)
        rows.append([Polynomial(np.array([float(a), 0.0, 0.0, 10 * d / duration**3,
                                          -15 * d / duration**4, 6 * d / duration**5]))])
    return np.array(rows, dtype=object)


def hold_trajectory(q, *, t0: float = 0.0) -> PiecewisePolynomial:
    """Hold the 7 joints at ``q`` from ``t0`` on."""
    q = as_float_array("q", q, (7,))
    return PiecewisePolynomial([_constant_column(q)], [t0, t0 + _HOLD_TAIL])


def joint_reference(*, t0: float, q_now, q_start, approach_duration: float,
                    joint_q: PiecewisePolynomial, hold) -> PiecewisePolynomial:
    """The 7-joint reference: approach, then a plan, then hold (station clock).

    From ``t0`` a minimum-jerk move of ``approach_duration`` takes the joints from
    ``q_now`` (7) to ``q_start`` (7); then the plan's ``joint_q`` (rows: WAM joints 1, 4,
    6; its clock's start at t0 + approach_duration) runs with the other joints held at
    ``hold`` (7); then everything holds at the plan's end. Exact: the plan's segment
    polynomials are copied, not resampled.
    """
    q_now = as_float_array("q_now", q_now, (7,))
    q_start = as_float_array("q_start", q_start, (7,))
    hold = as_float_array("hold", hold, (7,))
    if joint_q.rows() != 3 or joint_q.cols() != 1:
        raise ValueError(f"joint_q has shape ({joint_q.rows()}, {joint_q.cols()}), expected "
                         "(3, 1) (WAM joints 1, 4, 6)")
    polynomials, breaks = [], [float(t0)]
    if approach_duration > 0:
        polynomials.append(_minimum_jerk_column(q_now, q_start, approach_duration))
        breaks.append(t0 + approach_duration)
    shift = breaks[-1] - joint_q.start_time()
    for i in range(joint_q.get_number_of_segments()):
        plan = joint_q.getPolynomialMatrix(i)
        column = _constant_column(hold)
        for row, joint in enumerate(PLANAR_JOINT_INDICES):
            column[joint, 0] = plan[row, 0]
        polynomials.append(column)
        breaks.append(joint_q.end_time(i) + shift)
    q_end = hold.copy()
    q_end[list(PLANAR_JOINT_INDICES)] = joint_q.value(joint_q.end_time())[:, 0]
    polynomials.append(_constant_column(q_end))
    breaks.append(breaks[-1] + _HOLD_TAIL)
    return PiecewisePolynomial(polynomials, breaks)


def make_control_plant(*, plane_height: float, gripper_inertia: SpatialInertia,
                       gravity: np.ndarray) -> MultibodyPlant:
    """The controller's model: the WAM with the gripper as one rigid body, no object."""
    plant = MultibodyPlant(0.0)
    (wam,) = make_parser(plant).AddModelsFromUrl(WAM_URL)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("wam_base", wam),
                     RigidTransform([0.0, 0.0, float(plane_height)]))
    gripper = plant.AddRigidBody("gripper_lumped", wam, gripper_inertia)
    plant.WeldFrames(plant.GetFrameByName("tool_mount", wam), gripper.body_frame(),
                     RigidTransform())
    plant.mutable_gravity_field().set_gravity_vector(gravity)
    plant.Finalize()
    return plant


@dataclasses.dataclass
class WamController:
    """Handles on the controller subdiagram added by :func:`add_wam_controller`."""

    diagram: Diagram
    # Sources of the reference q_d, v_d (14) and qdd_d (7); see :meth:`set_reference`.
    # None when the reference comes from the input ports (``reference_input=True``).
    state_source: TrajectorySource | None
    acceleration_source: TrajectorySource | None
    control_plant: MultibodyPlant
    # The torque hold (its state is the torque applied until the next tick).
    hold: ZeroOrderHold
    # The trajectory currently tracked (7 rows, station clock); None with input ports.
    reference: PiecewisePolynomial | None

    def set_reference(self, reference: PiecewisePolynomial) -> None:
        """Track ``reference`` (7 rows) from now on (the sources own the trajectory)."""
        if self.state_source is None:
            raise ValueError("set_reference: this controller takes its reference from the "
                             "input ports state_desired and acceleration_desired")
        if reference.rows() != 7 or reference.cols() != 1:
            raise ValueError(f"reference has shape ({reference.rows()}, {reference.cols()}), "
                             "expected (7, 1)")
        self.state_source.UpdateTrajectory(reference)
        self.acceleration_source.UpdateTrajectory(reference.derivative(2))
        self.reference = reference

    def prime(self, root_context) -> None:
        """Load the hold with the torque for the context's current state.

        A ``ZeroOrderHold`` starts at zero, which would drop the arm for the first tick.
        """
        limited = self.diagram.GetSubsystemByName("effort_limit")
        torque = limited.get_output_port().Eval(limited.GetMyContextFromRoot(root_context))
        self.hold.GetMyMutableContextFromRoot(root_context).SetDiscreteState(torque)


def add_wam_controller(builder: DiagramBuilder, *, control_plant: MultibodyPlant,
                       config: ControllerConfig, effort_limits, q0,
                       reference_input: bool = False) -> WamController:
    """Add the 500 Hz computed-torque + PD controller (see the module docstring).

    The subdiagram ``wam_controller`` has input ``wam_state`` (q, v, 14) and outputs
    ``torque`` (7, held between ticks) and ``state_desired`` (q_d, v_d, 14). With
    ``reference_input`` the reference is read from the inputs ``state_desired`` (q_d,
    v_d, 14) and ``acceleration_desired`` (qdd_d, 7) instead of trajectory sources
    (``q0`` is then unused and :meth:`WamController.set_reference` refuses).
    """
    config.validate("controller")
    effort = as_float_array("effort_limits", effort_limits, (7,))
    inner = DiagramBuilder()
    if reference_input:
        reference = state_source = acceleration_source = None
        state_port = inner.AddNamedSystem("reference_state", PassThrough(14))
        acceleration_port = inner.AddNamedSystem("reference_acceleration", PassThrough(7))
        inner.ExportInput(state_port.get_input_port(), "state_desired")
        inner.ExportInput(acceleration_port.get_input_port(), "acceleration_desired")
    else:
        reference = hold_trajectory(q0)
        state_port = state_source = inner.AddNamedSystem("reference_state", TrajectorySource(
            reference, output_derivative_order=1, zero_derivatives_beyond_limits=True))
        acceleration_port = acceleration_source = inner.AddNamedSystem(
            "reference_acceleration", TrajectorySource(reference.derivative(2),
                                                       output_derivative_order=0))
    # PD feedback kp (q_d - q) + kd (v_d - v) from stateless primitives: the same
    # arithmetic as Drake's PidController with ki = 0 (q_d + (-q), elementwise gains,
    # then position + velocity terms), without its integral state (module docstring).
    negate = inner.AddNamedSystem("pd_negate_state", Gain(-1.0, 14))
    error = inner.AddNamedSystem("pd_state_error", Adder(2, 14))
    gains = inner.AddNamedSystem("pd_gains", Gain(np.concatenate(
        [np.asarray(config.kp, float), np.asarray(config.kd, float)])))
    split = inner.AddNamedSystem("pd_split", Demultiplexer([7, 7]))
    pd = inner.AddNamedSystem("pd", Adder(2, 7))
    inner.Connect(state_port.get_output_port(), error.get_input_port(0))
    inner.Connect(negate.get_output_port(), error.get_input_port(1))
    inner.Connect(error.get_output_port(), gains.get_input_port())
    inner.Connect(gains.get_output_port(), split.get_input_port())
    inner.Connect(split.get_output_port(0), pd.get_input_port(0))
    inner.Connect(split.get_output_port(1), pd.get_input_port(1))
    feedback_limit = np.asarray(config.feedback_torque_limits, float)
    saturate_feedback = inner.AddNamedSystem("feedback_limit",
                                             Saturation(-feedback_limit, feedback_limit))
    adder = inner.AddNamedSystem("sum", Adder(2, 7))
    saturate = inner.AddNamedSystem("effort_limit", Saturation(-effort, effort))
    hold = inner.AddNamedSystem("zero_order_hold", ZeroOrderHold(config.period, 7))
    inner.Connect(pd.get_output_port(), saturate_feedback.get_input_port())
    inner.Connect(saturate_feedback.get_output_port(), adder.get_input_port(1))
    inner.Connect(adder.get_output_port(), saturate.get_input_port())
    inner.Connect(saturate.get_output_port(), hold.get_input_port())
    if config.feedforward:
        inverse_dynamics = inner.AddNamedSystem("inverse_dynamics", InverseDynamics(
            control_plant, InverseDynamics.InverseDynamicsMode.kInverseDynamics))
        inner.Connect(acceleration_port.get_output_port(),
                      inverse_dynamics.get_input_port_desired_acceleration())
        inner.Connect(inverse_dynamics.get_output_port_generalized_force(),
                      adder.get_input_port(0))
        inner.ExportInput(inverse_dynamics.get_input_port_estimated_state(), "wam_state")
        inner.ConnectInput("wam_state", negate.get_input_port())
    else:
        zero = inner.AddNamedSystem("no_feedforward", ConstantVectorSource(np.zeros(7)))
        inner.Connect(zero.get_output_port(), adder.get_input_port(0))
        inner.ExportInput(negate.get_input_port(), "wam_state")
    inner.ExportOutput(hold.get_output_port(), "torque")
    inner.ExportOutput(state_port.get_output_port(), "state_desired")
    diagram = inner.Build()
    diagram.set_name("wam_controller")
    builder.AddSystem(diagram)
    return WamController(diagram=diagram, state_source=state_source,
                         acceleration_source=acceleration_source, control_plant=control_plant,
                         hold=hold, reference=reference)


def planar_hold(q7: float = 0.0) -> np.ndarray:
    """Held values of joints (2, 3, 5, 7) in a 7-vector (planar joints zero)."""
    q = np.zeros(7)
    q[1], q[2], q[4] = PLANAR_HOLD
    q[6] = q7
    return q
