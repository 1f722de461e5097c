"""The soft-catch Drake systems (thesis Sec. 3.4): the thrower, the catch planner, the IK.

* :class:`Thrower` -- the user's hand (environment, not robot): an external force that
  holds the ball, swings it and lets go at the release time.
* :class:`SoftCatchPlanner` -- the 500 Hz catch controller of the WAM PC. From the CAF
  estimate of the ball only (never the simulation truth) it detects free flight by the z
  acceleration threshold, fits the free-flight quadratic to the estimates since then
  (their times moved back by the vision's mean transport delay), solves Eqs.
  (3.1)-(3.4) at every tick from the end-point's reference state, commits to a catch once
  the catch point, the rest point and the joint reference rolled out along the whole
  catch are feasible (with margins), replans every tick after that until
  ``freeze_time`` before the contact, decelerates by Eq. (3.5) from the contact and
  tilts the palm by the palming PD law. Two additions to the thesis, both switchable:
  while no catch is feasible yet the palm pre-positions horizontally under the predicted
  descent, and Eq. (3.3) meets the ball ``contact_offset`` above its centre. Its output
  is an :class:`EndPointPlan` (the end-point target as a function of time).
* :class:`EndPointIk` -- the joint reference (q_d, v_d, qdd_d) of the WAM controller,
  integrated each tick from the plan by resolved-acceleration kinematics
  (:mod:`hardware_sim.soft_catch.kinematics`), limited to the joint limits.

Timing at a tick t_k (all three periodic systems update together): the planner reads
the CAF estimate made at t_{k-1} (stamped with its time, so the fit is exact in time)
and the encoders at t_k; the IK reads the plan made at t_{k-1} and evaluates it at
t_{k+1}, the time its new reference is for; the controller reads that reference at
t_{k+1}.

Abstract states are mutated in place and shared by copies (their ``__deepcopy__``
returns self): the simulation only ever runs forward, as the real loop does.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import BasicVector, LeafSystem

from hardware_sim.common.vision import ESTIMATE_LAYOUT, ESTIMATE_SIZE, expected_delay_moments
from hardware_sim.soft_catch.kinematics import (
    EndPointKinematics,
    EndPointTarget,
    JointReferenceIntegrator,
    LimitViolation,
)
from hardware_sim.soft_catch.scenario import SoftCatchScenario
from planning.catch.plan import (
    BallFlight,
    CatchInfeasible,
    CatchTrajectory,
    FreeFlightDetector,
    FreeFlightFit,
    SlidingQuadratic,
    StopTrajectory,
    descent_crossing_time,
    palm_tilt,
    solve_catch_trajectory,
)

__all__ = [
    "EndPointIk",
    "EndPointPlan",
    "Phase",
    "PLANNER_STATUS",
    "SoftCatchPlanner",
    "Thrower",
    "throw_state",
]


class Phase:
    """Phases of the catch (the planner's status output ``phase``)."""

    WAITING = 0  # holding the waiting pose, no free flight yet
    FLIGHT = 1  # free flight detected, no feasible catch yet
    APPROACH = 2  # committed; Eqs. 3.1-3.4 re-solved every tick
    FROZEN = 3  # committed; the last plan is followed to the contact
    PALMING = 4  # after the contact: Eq. 3.5 deceleration and the palming PD
    FAILED = 5  # the catch failed; the arm brakes to rest from its reference
    NAMES = ("waiting", "flight", "approach", "frozen", "palming", "failed")


# Layout of the planner's status vector (logged every tick).
PLANNER_STATUS = {
    "phase": 0,  # Phase [-]
    "contact_time": 1,  # t* + Delta t of the current plan [s] (NaN without one)
    "delta_t": 2,  # Delta t solved at this tick [s] (NaN when infeasible)
    "catch_point": slice(3, 6),  # ball centre at the contact of this tick's solution [m]
    "z_acceleration": 6,  # detector's z acceleration of the ball estimate [m/s^2]
    "tilt": slice(7, 10),  # palm tilt rotation vector [rad]
    "ball_estimate": slice(10, 13),  # CAF ball position used [m]
}
_STATUS_SIZE = 13


def throw_state(scenario: SoftCatchScenario):
    """(p_hold, p_release, v_release) of the seeded throw [m, m, m/s]."""
    throw = scenario.throw
    rng = np.random.default_rng(np.random.SeedSequence([int(scenario.random_seed), 3401]))
    p_release = throw.release_position + rng.normal(0.0, throw.position_perturbation_std, 3)
    v_release = throw.release_velocity + rng.normal(0.0, throw.velocity_perturbation_std, 3)
    p_hold = p_release - 0.5 * throw.swing_duration * v_release
    return p_hold, p_release, v_release


class Thrower(LeafSystem):
    """The user's hand: holds, swings (uniform acceleration) and releases the ball.

    Before the release it applies F = m (a_ref - g) + K (p_ref - p) + D (v_ref - v) to the
    ball (input ``body_poses``/``body_spatial_velocities`` of the plant: the hand feels
    the ball, this is the environment, not the robot's sensing); afterwards nothing.
    Output ``force`` for the plant's ``applied_spatial_force`` input.
    """

    def __init__(self, *, scenario: SoftCatchScenario, ball_index: int, ball_mass: float,
                 gravity):
        super().__init__()
        throw = scenario.throw
        self._p_hold, self.p_release, self.v_release = throw_state(scenario)
        self._t_swing = throw.hold_time
        self.t_release = throw.release_time
        self._a_swing = self.v_release / throw.swing_duration
        self._index = ball_index
        self._mass = float(ball_mass)
        self._gravity = np.asarray(gravity, float)
        self._k = float(throw.hand_stiffness)
        self._d = float(throw.hand_damping)
        self.poses_input = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self.velocities_input = self.DeclareAbstractInputPort(
            "body_spatial_velocities", AbstractValue.Make([SpatialVelocity()]))
        self.DeclareAbstractOutputPort(
            "force", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_force)

    @property
    def hold_position(self) -> np.ndarray:
        return self._p_hold.copy()

    def reference(self, t: float):
        """The hand's (p, v, a) at ``t`` [m, m/s, m/s^2]."""
        tau = min(max(t - self._t_swing, 0.0), self.t_release - self._t_swing)
        a = self._a_swing if 0.0 < t - self._t_swing < self.t_release - self._t_swing \
            else np.zeros(3)
        return self._p_hold + 0.5 * tau * tau * self._a_swing, tau * self._a_swing, a

    def _calc_force(self, context, output) -> None:
        t = context.get_time()
        if t >= self.t_release:
            output.set_value([])
            return
        X = self.poses_input.Eval(context)[self._index]
        V = self.velocities_input.Eval(context)[self._index]
        p_ref, v_ref, a_ref = self.reference(t)
        force = (self._mass * (a_ref - self._gravity) + self._k * (p_ref - X.translation())
                 + self._d * (v_ref - V.translational()))
        applied = ExternallyAppliedSpatialForce()
        applied.body_index = BodyIndex(self._index)
        applied.p_BoBq_B = np.zeros(3)
        applied.F_Bq_W = SpatialForce(-0.01 * V.rotational(), force)
        output.set_value([applied])


class EndPointPlan(NamedTuple):
    """The end-point target as a function of time (immutable).

    Before ``catch.contact_time`` the Eq. (3.1)-(3.4) trajectory, then the Eq. (3.5)
    ``stop``; without a catch the stop alone; without either the *hold* segment: constant
    acceleration from (``hold``, ``hold_velocity``) at ``hold_time`` (at rest while
    waiting; the pre-positioning filter while the ball flies). The orientation target
    is ``rotation`` (the palming tilt, constant between ticks).
    """

    hold: np.ndarray
    rotation: np.ndarray
    catch: CatchTrajectory | None = None
    stop: StopTrajectory | None = None
    hold_velocity: np.ndarray = np.zeros(3)
    hold_acceleration: np.ndarray = np.zeros(3)
    hold_time: float = 0.0

    def target(self, t: float) -> EndPointTarget:
        """The target at time ``t``."""
        if self.catch is not None and t < self.catch.contact_time:
            c = self.catch
            return EndPointTarget(c.position(t), c.velocity(t), c.acceleration(t),
                                  self.rotation)
        if self.stop is not None:
            s = self.stop
            return EndPointTarget(s.position(t), s.velocity(t), s.acceleration(t),
                                  self.rotation)
        tau = t - self.hold_time
        a = self.hold_acceleration
        return EndPointTarget(self.hold + tau * (self.hold_velocity + 0.5 * tau * a),
                              self.hold_velocity + tau * a, a, self.rotation)


@dataclasses.dataclass
class CatchRecord:
    """What the planner decided and when (its abstract state; read after a run)."""

    detector: FreeFlightDetector
    fit: FreeFlightFit
    error_fit: SlidingQuadratic  # the palming error and its rate
    plan: EndPointPlan
    phase: int = Phase.WAITING
    t_detect: float = math.nan
    t_commit: float = math.nan
    # The contact time of the newest plan [s].
    t_contact: float = math.nan
    # The plan solved at the commit and the last one solved (for the report).
    committed_catch: CatchTrajectory | None = None
    last_catch: CatchTrajectory | None = None
    # Why the newest refusal / the failure, and when; refusals per kind (see refuse).
    last_refusal: str = ""
    last_refusal_time: float = math.nan
    refusals: dict = dataclasses.field(default_factory=dict)
    failure: str = ""
    failure_time: float = math.nan
    replans: int = 0
    rollouts: int = 0
    # The palm tilt commanded at the last tick (world rotation vector) [rad].
    tilt: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))

    def __deepcopy__(self, memo):
        return self

    def refuse(self, kind: str, reason: str, t: float) -> None:
        """Note a tick whose catch was refused: per kind, count, first and last reason."""
        self.last_refusal, self.last_refusal_time = reason, t
        entry = self.refusals.get(kind)
        if entry is None:
            self.refusals[kind] = {"count": 1, "first_time": t, "first": reason,
                                   "last_time": t, "last": reason}
        else:
            entry.update(count=entry["count"] + 1, last_time=t, last=reason)


class SoftCatchPlanner(LeafSystem):
    """The catch controller of Sec. 3.4 at the control rate (see the module docstring).

    Inputs ``ball_estimate`` (the CAF estimator's state vector, ``vision.ESTIMATE_LAYOUT``),
    ``wam_state`` (encoders, 14) and ``joint_reference`` (the IK's q_d, v_d, qdd_d, 21).
    Outputs ``end_point_plan`` (:class:`EndPointPlan`) and ``status``
    (:data:`PLANNER_STATUS`).

    Each tick, by phase:

    * waiting: feed the estimate to the free-flight detector (z acceleration threshold);
    * flight: add the estimate to the free-flight fit; solve Eqs. (3.1)-(3.4) from the
      end-point's reference state; refuse the catch if it has no solution, its catch or
      rest point is outside the workspace, its lead time is out of range or (roll-out)
      it would break a joint limit; otherwise commit. While refusing, pre-position the
      palm horizontally under the predicted descent (``catch.preposition``). When the
      ball is past the palm without a feasible catch, the catch has failed;
    * approach: re-solve Eqs. (3.1)-(3.4) every tick (a failed re-solve or a catch point
      leaving the workspace fails the catch) until ``freeze_time`` before the contact;
    * palming (from the contact time): the Eq. (3.5) stop, and the palm tilt of the
      palming PD from the ball estimate and the encoders' palm position;
    * failed: the end-point stops by Eq. (3.5) from its reference state.
    """

    def __init__(self, *, scenario: SoftCatchScenario, kinematics: EndPointKinematics,
                 integrator: JointReferenceIntegrator, wait_position, level_rotation,
                 wrist_offset, shoulder):
        super().__init__()
        self._s = scenario
        self._kin = kinematics
        self._integrator = integrator.scaled(scenario.catch.commit_limit_fraction)
        self._wait = np.asarray(wait_position, float)
        self._R_level = np.asarray(level_rotation, float)
        self._wrist_offset = np.asarray(wrist_offset, float)  # p_wrist - p_E, level palm
        self._shoulder = np.asarray(shoulder, float)
        self._period = scenario.controller.period
        # The mean transport delay of the vision (Sec. 3.2.1, measured on the testbed): the
        # CAF stamps samples with their receive time, so its estimate lags by about this.
        self._latency = expected_delay_moments(scenario.vision)[0] \
            if scenario.catch.compensate_mean_delay else 0.0
        self.ball_input = self.DeclareVectorInputPort("ball_estimate", ESTIMATE_SIZE)
        self.wam_state_input = self.DeclareVectorInputPort("wam_state", 14)
        self.reference_input = self.DeclareVectorInputPort("joint_reference", 21)
        self._record_index = self.DeclareAbstractState(AbstractValue.Make(self._new_record()))
        initial = np.full(_STATUS_SIZE, np.nan)
        initial[0] = Phase.WAITING
        self._status_index = self.DeclareDiscreteState(BasicVector(initial))
        # A fresh record per simulation (the declared default is shared by every context).
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialize)
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._period, 0.0, self._tick)
        self.plan_output = self.DeclareAbstractOutputPort(
            "end_point_plan", lambda: AbstractValue.Make(self._hold_plan()),
            self._calc_plan, prerequisites_of_calc={self.abstract_state_ticket(
                self._record_index)})
        self.DeclareStateOutputPort("status", self._status_index)

    # ----------------------------------------------------------------- helpers
    def _hold_plan(self) -> EndPointPlan:
        return EndPointPlan(hold=self._wait.copy(), rotation=self._R_level.copy())

    def _new_record(self) -> CatchRecord:
        c, p = self._s.catch, self._s.palming
        return CatchRecord(
            detector=FreeFlightDetector(threshold=c.free_flight_acceleration_threshold,
                                        window=c.detection_window, ticks=c.detection_ticks),
            fit=FreeFlightFit(), error_fit=SlidingQuadratic(window=p.error_window),
            plan=self._hold_plan())

    def _initialize(self, context, state) -> None:
        state.get_mutable_abstract_state(self._record_index).set_value(self._new_record())

    def record(self, context) -> CatchRecord:
        """The planner's :class:`CatchRecord` in ``context`` (this system's or the root's)."""
        try:
            context = self.GetMyContextFromRoot(context)
        except RuntimeError:
            pass
        return context.get_abstract_state(self._record_index).get_value()

    def _calc_plan(self, context, output) -> None:
        output.set_value(context.get_abstract_state(self._record_index).get_value().plan)

    def workspace_violation(self, p_E, what: str, margin: float = 0.0) -> str | None:
        """Why the end-point position ``p_E`` is outside the workspace shrunk by ``margin``
        [m] (every bound moved inwards), or None."""
        w = self._s.workspace
        p = np.asarray(p_E, float)
        where = f"{what} point {np.round(p, 3).tolist()} m is outside the workspace"
        if margin:
            where += f" (less a {margin:g} m commit margin)"
        reach = float(np.linalg.norm(p + self._wrist_offset - self._shoulder))
        low, high = w.reach_min + margin, w.reach_max - margin
        if not low <= reach <= high:
            return (f"{where}: its wrist centre is {reach:.3f} m from the shoulder, which "
                    f"breaks '{low:g} <= reach <= {high:g} m'")
        low, high = w.z_min + margin, w.z_max - margin
        if not low <= p[2] <= high:
            return f"{where}: z = {p[2]:.3f} m breaks '{low:g} <= z <= {high:g} m'"
        if p[0] < w.x_min + margin:
            return f"{where}: x = {p[0]:.3f} m breaks 'x >= {w.x_min + margin:g} m'"
        return None

    def stop_for(self, catch: CatchTrajectory) -> StopTrajectory:
        """The Eq. (3.5) deceleration from ``catch``'s contact state."""
        t_c = catch.contact_time
        return StopTrajectory(t_contact=t_c, position_contact=catch.position(t_c),
                              velocity_contact=catch.velocity(t_c), d_stop=self._s.catch.d_stop,
                              mode=self._s.catch.stop_mode)

    def rollout_violation(self, plan: EndPointPlan, t0: float, reference) -> LimitViolation | None:
        """The first joint limit (``commit_limit_fraction`` of the velocity and acceleration
        limits) the joint reference breaks following ``plan`` from ``t0`` to rest."""
        q, v, a = reference[:7].copy(), reference[7:14].copy(), reference[14:].copy()
        h = self._s.catch.rollout_step
        t_end = (plan.stop.rest_time if plan.stop is not None else t0) + 0.05
        t = t0
        while t < t_end:
            q, v, a, violation = self._integrator.step(t, q, v, a, h, plan.target(t + h))
            if violation is not None:
                return violation
            t += h
        return None

    def _fail(self, record: CatchRecord, reason: str, t: float) -> None:
        record.phase = Phase.FAILED
        record.failure, record.failure_time = reason, t
        target = record.plan.target(t)
        stop = None
        speed = float(np.linalg.norm(target.velocity))
        if speed > 0:  # brake at abort_deceleration along the velocity (Eq. 3.5's form)
            stop = StopTrajectory(t_contact=t, position_contact=target.position,
                                  velocity_contact=target.velocity,
                                  d_stop=speed**2 / (2.0 * self._s.catch.abort_deceleration),
                                  mode="along_velocity")
        record.plan = EndPointPlan(hold=target.position, rotation=self._R_level.copy(),
                                   stop=stop, hold_time=t)

    # ----------------------------------------------------------------- the tick
    def _tick(self, context, state) -> None:
        t = context.get_time()
        record = context.get_abstract_state(self._record_index).get_value()
        estimate = self.ball_input.Eval(context)
        status = np.full(_STATUS_SIZE, np.nan)
        t_est = float(estimate[ESTIMATE_LAYOUT["t_query"]])
        ball = estimate[ESTIMATE_LAYOUT["pose"]][:3]
        fresh = (estimate[ESTIMATE_LAYOUT["stale"]] == 0.0 and math.isfinite(t_est)
                 and bool(np.all(np.isfinite(ball))))
        if fresh:
            status[PLANNER_STATUS["ball_estimate"]] = ball
        c = self._s.catch
        if record.phase == Phase.WAITING and fresh:
            if record.detector.add(t_est, ball):
                record.phase, record.t_detect = Phase.FLIGHT, t_est
            status[PLANNER_STATUS["z_acceleration"]] = record.detector.z_acceleration
        elif record.phase in (Phase.FLIGHT, Phase.APPROACH) and fresh:
            record.fit.add(t_est - self._latency, ball)
        if record.phase in (Phase.FLIGHT, Phase.APPROACH) and len(record.fit) >= \
                c.min_fit_samples and record.fit.span() >= c.min_fit_span:
            reference = self.reference_input.Eval(context)
            self._replan(record, t, reference, status)
        if record.phase == Phase.FROZEN and t >= record.t_contact:
            record.phase = Phase.PALMING
        if record.phase == Phase.PALMING and fresh:
            self._palm(record, context, t_est, ball, status)
        status[PLANNER_STATUS["phase"]] = record.phase
        status[PLANNER_STATUS["contact_time"]] = record.t_contact
        state.get_mutable_abstract_state(self._record_index).set_value(record)
        state.get_mutable_discrete_state(self._status_index).SetFromVector(status)

    def _replan(self, record: CatchRecord, t: float, reference, status) -> None:
        c = self._s.catch
        committed = record.phase == Phase.APPROACH
        current = record.plan.target(t)
        # Eq. (3.3) meets the ball contact_offset above its centre (see CatchConfig).
        flight = record.fit.flight().shifted([0.0, 0.0, c.contact_offset])
        try:
            catch = solve_catch_trajectory(t_now=t, p_arm=current.position,
                                           v_arm=current.velocity, ball=flight)
        except CatchInfeasible as err:
            if committed:
                self._fail(record, f"re-solving Eqs. (3.1)-(3.4) failed: {err}", t)
            else:
                self._refuse(record, "no solution", str(err), t, current, flight)
            return
        status[PLANNER_STATUS["delta_t"]] = catch.duration
        status[PLANNER_STATUS["catch_point"]] = catch.position(catch.contact_time)
        stop = self.stop_for(catch)
        margin = 0.0 if committed else self._s.workspace.commit_margin
        problem = self.workspace_violation(catch.position(catch.contact_time), "catch",
                                           margin) or \
            self.workspace_violation(stop.rest_position, "rest", margin)
        if problem is not None:
            if committed:
                self._fail(record, problem, t)
            else:
                self._refuse(record, "workspace", problem, t, current, flight)
            return
        if not committed:
            if catch.duration > c.max_lead_time:
                self._refuse(record, "lead time", f"contact interval Delta t = "
                             f"{catch.duration:.3f} s breaks 'Delta t <= {c.max_lead_time:g} s'",
                             t, current, flight)
                return
            if catch.duration < c.min_lead_time:
                self._refuse(record, "lead time", f"contact interval Delta t = "
                             f"{catch.duration:.3f} s breaks 'Delta t >= {c.min_lead_time:g} s' "
                             "(too late to start)", t, current, flight, too_late=True)
                return
        plan = EndPointPlan(hold=current.position, rotation=self._R_level.copy(), catch=catch,
                            stop=stop, hold_time=t)
        if not committed and c.check_joint_limits:
            record.rollouts += 1
            violation = self.rollout_violation(plan, t, reference)
            if violation is not None:
                self._refuse(record, "joint limits", violation.reason, t, current, flight)
                return
        if not committed:
            record.phase, record.t_commit = Phase.APPROACH, t
            record.committed_catch = catch
        record.replans += 1
        record.plan = plan
        record.last_catch = catch
        record.t_contact = catch.contact_time
        if catch.duration < c.freeze_time:
            record.phase = Phase.FROZEN

    def _refuse(self, record: CatchRecord, kind: str, reason: str, t: float, current,
                flight: BallFlight, too_late: bool = False) -> None:
        """Refuse this tick's catch; pre-position, or fail once the ball is past the palm."""
        record.refuse(kind, reason, t)
        descending = flight.velocity(t)[2] < 0.0
        below = flight.position(t)[2] <= current.position[2]
        if descending and (below or too_late):
            # Report the newest refusal that says why (the last ticks only say "too late").
            informative = [(entry["last_time"], name, entry["last"])
                           for name, entry in record.refusals.items()
                           if name not in ("no solution", "lead time")]
            when, name, why = max(informative) if informative else (t, kind, reason)
            self._fail(record, f"no feasible catch before the ball reached the palm; last "
                       f"'{name}' refusal (t = {when:.3f} s): {why}", t)
            return
        if self._s.catch.preposition:
            record.plan = self._preposition(t, current, flight)

    def _preposition(self, t: float, current, flight: BallFlight) -> EndPointPlan:
        """The hold segment that pre-positions the palm horizontally (``catch.preposition``).

        x and y follow the cubic of Eqs. (3.1)-(3.4) towards the ball's predicted position
        and velocity when it falls through ``preposition_drop`` below the waiting height
        (the expected catch), re-solved every tick (the segment is the cubic's
        acceleration now, limited to ``preposition_max_acceleration`` and the speed to
        ``preposition_max_speed``); z stays at the
        waiting height. The goal is kept within ``preposition_radius`` of the waiting
        position (where it is clipped the velocity goal is zero).
        """
        c = self._s.catch
        a = np.zeros(3)
        t_cross = descent_crossing_time(flight, height=self._wait[2] - c.preposition_drop,
                                        after=t + 2.0 * self._period)
        if t_cross is not None:
            goal = flight.position(t_cross)[:2]
            goal_velocity = flight.velocity(t_cross)[:2]
            offset = goal - self._wait[:2]
            distance = float(np.linalg.norm(offset))
            if distance > c.preposition_radius:
                goal = self._wait[:2] + offset * (c.preposition_radius / distance)
                goal_velocity = np.zeros(2)
            h = t_cross - t
            p0, v0 = current.position[:2], current.velocity[:2]
            a[:2] = 2.0 * (3.0 * (goal - p0) - (2.0 * v0 + goal_velocity) * h) / h**2
        else:  # no descent through the catch height predicted: stop where we are
            a[:2] = -current.velocity[:2] / max(self._period, 0.05)
        norm = float(np.linalg.norm(a))
        if norm > c.preposition_max_acceleration:
            a *= c.preposition_max_acceleration / norm
        v_next = current.velocity[:2] + self._period * a[:2]
        speed = float(np.linalg.norm(v_next))
        if speed > c.preposition_max_speed:
            a[:2] = (v_next * (c.preposition_max_speed / speed) - current.velocity[:2]) \
                / self._period
        velocity = current.velocity.copy()
        velocity[2] = 0.0
        position = current.position.copy()
        position[2] = self._wait[2]
        return EndPointPlan(hold=position, rotation=self._R_level.copy(),
                            hold_velocity=velocity, hold_acceleration=a, hold_time=t)

    def _palm(self, record: CatchRecord, context, t_est: float, ball, status) -> None:
        """The palming PD (Sec. 3.4): tilt the palm from the ball's x, y error."""
        p = self._s.palming
        q = self.wam_state_input.Eval(context)[:7]
        error = ball - self._kin.pose(q).translation()
        record.error_fit.add(t_est, error)
        rate = record.error_fit.rate(t_est)[:2] if len(record.error_fit) >= 3 else np.zeros(2)
        tilt = palm_tilt(error[:2], rate, kp=p.kp, kd=p.kd,
                         max_tilt=math.radians(p.max_tilt_deg))
        step = tilt - record.tilt
        limit = math.radians(p.max_tilt_rate_deg) * self._period
        norm = float(np.linalg.norm(step))
        if norm > limit:
            tilt = record.tilt + step * (limit / norm)
        record.tilt = tilt
        angle = float(np.linalg.norm(tilt))
        R_tilt = np.eye(3) if angle == 0.0 else \
            RotationMatrix(AngleAxis(angle, tilt / angle)).matrix()
        record.plan = record.plan._replace(rotation=R_tilt @ self._R_level)
        status[PLANNER_STATUS["tilt"]] = tilt


class EndPointIk(LeafSystem):
    """The WAM joint reference from the end-point plan (resolved acceleration, 500 Hz).

    Input ``end_point_plan``; outputs ``state_desired`` (q_d, v_d, 14),
    ``acceleration_desired`` (qdd_d, 7) and ``reference`` (all 21). The first limit the
    reference broke is kept in the abstract state (:meth:`violation`).
    """

    def __init__(self, *, integrator: JointReferenceIntegrator, q0, period: float):
        super().__init__()
        self._integrator = integrator
        self._period = float(period)
        self.plan_input = self.DeclareAbstractInputPort(
            "end_point_plan", AbstractValue.Make(EndPointPlan(np.zeros(3), np.eye(3))))
        q0 = np.asarray(q0, float)
        self._state_index = self.DeclareDiscreteState(
            BasicVector(np.concatenate([q0, np.zeros(14)])))
        self._violation_index = self.DeclareAbstractState(AbstractValue.Make(_Violation()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._period, 0.0, self._tick)
        self.DeclareVectorOutputPort(
            "state_desired", 14, lambda context, out: out.SetFromVector(
                context.get_discrete_state(self._state_index).value()[:14]),
            prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort(
            "acceleration_desired", 7, lambda context, out: out.SetFromVector(
                context.get_discrete_state(self._state_index).value()[14:]),
            prerequisites_of_calc={self.xd_ticket()})
        self.DeclareStateOutputPort("reference", self._state_index)

    def violation(self, context) -> LimitViolation | None:
        """The first joint limit the reference broke (root or own context), or None."""
        try:
            context = self.GetMyContextFromRoot(context)
        except RuntimeError:
            pass
        return context.get_abstract_state(self._violation_index).get_value().first

    def _tick(self, context, state) -> None:
        t = context.get_time()
        x = context.get_discrete_state(self._state_index).value()
        plan = self.plan_input.Eval(context)
        h = self._period
        q, v, a, violation = self._integrator.step(t, x[:7], x[7:14], x[14:], h,
                                                   plan.target(t + h))
        state.get_mutable_discrete_state(self._state_index).SetFromVector(
            np.concatenate([q, v, a]))
        holder = context.get_abstract_state(self._violation_index).get_value()
        if violation is not None and holder.first is None:
            holder = _Violation(violation)
        state.get_mutable_abstract_state(self._violation_index).set_value(holder)


class _Violation:
    """Holder of the first :class:`LimitViolation` (immutable once set)."""

    __slots__ = ("first",)

    def __init__(self, first: LimitViolation | None = None):
        self.first = first

    def __deepcopy__(self, memo):
        return self
