"""Run dynamic regrasp plans on the simulated station (Sec. 4.7): :class:`StationExecutor`.

It implements :class:`planning.pinch.executor.RegraspExecutor`, so the iterative
plan-and-execute loop of Sec. 4.7.2 runs on physics unchanged. The executor owns one
station and its simulator; the world keeps its state between calls, as the real testbed
does.

* :meth:`StationExecutor.measure_relative_pose` measures r_f^B as the thesis did: the
  object from the motion capture through the CAF (Sec. 3.3), the hand (finger contact
  frame) from the joint encoders and the forward kinematics (Sec. 4.7.1: "the finger
  poses were calculated from the recorded joint angles and the forward kinematics").
  With ``executor.measure_window`` > 0 it holds still that long and averages the raw
  frames instead (the measurement noise divided by ~sqrt(frames)).
* :meth:`StationExecutor.execute` refuses a plan whose joint trajectory breaks the arm's
  limits, or whose approach or motion would sweep the object within
  ``executor.min_clearance`` of the WAM's links (:mod:`hardware_sim.pinch.clearance`), before
  simulating (the error names the joint or link, the time and the limit), moves
  the arm slowly (minimum jerk, sticking) from its current command to the plan's start
  configuration, runs the plan, holds ``executor.settle_time`` and returns an
  :class:`~planning.pinch.executor.ExecutionResult`: measured and true r_f^B(t) on the plan's
  clock, the finger tracking error (Fig. 4.14 analog), final errors, sim and wall time.
  The object leaving the grasp ends the run as a failed experiment that reports when.
"""

from __future__ import annotations

import math
import time

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.framework import EventStatus
from pydrake.trajectories import PiecewisePolynomial

from drake_slide.params import ArmLimits
from drake_slide.planar_dynamics import relative_pose_body
from drake_slide.units import wrap_angle
from hardware_sim.common.controller import (
    PLANAR_JOINT_INDICES,
    joint_reference,
    minimum_jerk_duration,
)
from hardware_sim.common.meshcat import write_replay
from hardware_sim.common.models import planar_wam_positions
from hardware_sim.common.vision import ESTIMATE_LAYOUT
from hardware_sim.pinch.clearance import ClearanceChecker
from hardware_sim.pinch.models import PLATE_THICKNESS
from hardware_sim.pinch.scenario import Scenario
from hardware_sim.pinch.station import Station, build_station, planar_pose
from planning.pinch.executor import ExecutionResult, ExecutionTrace, SlideFeedbackReport
from planning.pinch.iterate import MeasurementUnavailable
from planning.pinch.plan import DynamicRegraspPlan, check_joint_limits

__all__ = ["StationExecutor", "VisionStaleError"]

# Fewest raw frames an averaged measurement (executor.measure_window) is made of; fewer
# (vision dropped out in the window) and the measurement is the CAF's, with its stale wait.
MIN_AVERAGED_FRAMES = 5



class VisionStaleError(MeasurementUnavailable):
    """The motion capture has not delivered a sample for longer than the filter's max_age."""


class StationExecutor:
    """A :class:`planning.pinch.executor.RegraspExecutor` on the simulated ERIN station."""

    name = "station"

    def __init__(self, *, scenario: Scenario, meshcat: Meshcat | None = None,
                 limits: ArmLimits | None = None):
        self.scenario = scenario
        self.limits = ArmLimits() if limits is None else limits
        self.station: Station = build_station(scenario=scenario, meshcat=meshcat)
        self.simulator = self.station.create_simulator()
        self._recording = self.station.visualizer is not None
        if self._recording:
            self.station.visualizer.StartRecording()
        plant = self.station.plant
        self._fk_context = plant.CreateDefaultContext()
        self._pad_frame = self.station.hand_frame
        self._object_body = self.station.object_body
        self._wam = self.station.models.wam
        self._nq = plant.num_positions()
        self._command = self.station.initial_wam_positions.copy()
        self._theta_ref = float(scenario.initial.grasp.r_f_B[2])
        self._last_measured = scenario.initial.grasp.r_f_B.copy()
        self._clearance: ClearanceChecker | None = None
        self._lost: tuple[float, str] | None = None
        # Raw frames in the last averaged measurement (executor.measure_window), else 0.
        self.last_averaged_frames = 0
        self._next_check = 0.0
        self.results: list[ExecutionResult] = []
        self.simulator.set_monitor(self._monitor)
        self._advance(scenario.executor.initial_settle_time)

    # ---------------------------------------------------------------- the world
    @property
    def time(self) -> float:
        """Station clock [s]."""
        return self.simulator.get_context().get_time()

    @property
    def grasp_lost(self) -> tuple[float, str] | None:
        """(time, reason) when the object has left the grasp, else None."""
        return self._lost

    def _poses_from_positions(self, q: np.ndarray):
        """Planar object and hand poses for full plant positions q (FK of the model)."""
        plant, context = self.station.plant, self._fk_context
        plant.SetPositions(context, q)
        X_WB = plant.EvalBodyPoseInWorld(context, self._object_body)
        X_WF = self._pad_frame.CalcPoseInWorld(context)
        return X_WB, X_WF

    def _grasp_violation(self, X_WB, X_WF) -> str | None:
        """Why the object is out of the grasp, or None (see ExecutorConfig)."""
        config = self.scenario.executor
        X_FB = X_WF.InvertAndCompose(X_WB)
        normal = X_FB.rotation().matrix()[:, 2]
        tilt = math.degrees(math.acos(min(1.0, abs(float(normal[2])))))
        if tilt > config.grasp_loss_tilt_deg:
            return (f"the object tilted {tilt:.1f} deg from the pads, beyond "
                    f"executor.grasp_loss_tilt_deg = {config.grasp_loss_tilt_deg:g}")
        height = float(X_FB.translation()[2]) - PLATE_THICKNESS / 2
        if abs(height) > config.grasp_loss_height:
            return (f"the object's mid-plane is {1e3 * height:.1f} mm from the pads', beyond "
                    f"executor.grasp_loss_height = {1e3 * config.grasp_loss_height:g} mm")
        p_BF = X_FB.inverse().translation()
        half = (0.06, 0.045)
        if abs(p_BF[0]) > half[0] or abs(p_BF[1]) > half[1]:
            return (f"the pad centre is at ({1e3 * p_BF[0]:.1f}, {1e3 * p_BF[1]:.1f}) mm in the "
                    "object frame, off the 120 mm x 90 mm plate")
        return None

    def _monitor(self, root_context):
        t = root_context.get_time()
        if t < self._next_check:
            return EventStatus.Succeeded()
        self._next_check = t + self.scenario.executor.grasp_check_period
        plant_context = self.station.plant_context(root_context)
        X_WB = self._object_body.EvalPoseInWorld(plant_context)
        X_WF = self._pad_frame.CalcPoseInWorld(plant_context)
        why = self._grasp_violation(X_WB, X_WF)
        if why is None:
            return EventStatus.Succeeded()
        self._lost = (t, why)
        return EventStatus.ReachedTermination(self.station.diagram, why)

    def _advance(self, t_final: float) -> bool:
        """Simulate to ``t_final``; False when the grasp was lost on the way."""
        if self._lost is not None:
            return False
        self.simulator.AdvanceTo(t_final)
        return self._lost is None

    # ---------------------------------------------------------------- measuring
    def _continuous(self, theta: float) -> float:
        """theta moved by 2 pi multiples to be near the last reported angle."""
        return self._theta_ref + float(wrap_angle(theta - self._theta_ref))

    def _estimate(self):
        return self.station.diagram.GetOutputPort("object.estimate").Eval(
            self.simulator.get_context())

    def measure_relative_pose(self) -> np.ndarray:
        """Measured r_f^B [m, m, rad]: vision + CAF for the object, encoders + FK for the hand.

        When the filter flags its estimate stale, the executor holds still for up to
        ``executor.max_stale_wait`` for fresh data; still stale raises
        :class:`VisionStaleError` (the loop then stops rather than replan from it).
        The angle is continuous with the previous measurement (not wrapped).
        """
        if self._lost is not None:
            raise self._lost_error()
        if self.scenario.executor.measure_window > 0.0:
            averaged = self._averaged_measurement(self.scenario.executor.measure_window)
            if averaged is not None:
                return averaged
        estimate = self._estimate()
        waited, wait = 0.0, self.scenario.executor.max_stale_wait
        while estimate[ESTIMATE_LAYOUT["stale"]] > 0.5 and waited < wait - 1e-12:
            step = min(self.scenario.filter.max_age, wait - waited)
            self._advance(self.time + step)
            waited += step
            estimate = self._estimate()
        if estimate[ESTIMATE_LAYOUT["stale"]] > 0.5:
            raise VisionStaleError(
                f"vision is stale: the newest sample is {estimate[ESTIMATE_LAYOUT['age']]:.3f}"
                f" s old at t = {self.time:.3f} s after waiting {waited:.3f} s, which breaks "
                f"'age <= filter.max_age = {self.scenario.filter.max_age:g} s' (occluded "
                "markers?)"
            )
        pose = estimate[ESTIMATE_LAYOUT["pose"]]
        q_object = np.array([pose[0], pose[1], pose[5]])
        q = self.station.plant.GetPositions(self.station.plant_context(
            self.simulator.get_context()))
        _, X_WF = self._poses_from_positions(q)  # encoders are the WAM part of q
        r = relative_pose_body(q_object, planar_pose(X_WF))
        r[2] = self._continuous(r[2])
        self._theta_ref = float(r[2])
        self._last_measured = r.copy()
        return r

    def _averaged_measurement(self, window: float) -> np.ndarray | None:
        """r_f^B averaged over the raw motion-capture frames received while holding still
        for ``window`` seconds (``executor.measure_window``), each frame paired with the
        encoders' hand pose when it arrived; None when fewer than
        ``MIN_AVERAGED_FRAMES`` arrived (a dropout: the caller falls back to the CAF and
        its stale wait).

        Why raw frames and not the CAF's estimate: at rest the CAF's constant-acceleration
        fit over its last n = 10 frames (Sec. 3.3) passes most of the marker noise through
        (its end-point value is off by about as much as one frame), and successive
        estimates share frames, so averaging them gains less than averaging the frames.
        The averages are of x, y and the angle unwrapped about the last reported one; the
        object is at rest in the grasp here (after a plan's settle time or before the
        first), so the frames' delays do not matter.
        """
        self.last_averaged_frames = 0
        frames: dict[int, np.ndarray] = {}
        step = self.scenario.controller.period
        t_end = self.time + window
        while self.time < t_end - 1e-12:
            if not self._advance(min(self.time + step, t_end)):
                raise self._lost_error()
            estimate = self._estimate()
            index = estimate[ESTIMATE_LAYOUT["raw_index"]]
            pose = estimate[ESTIMATE_LAYOUT["raw_pose"]]
            if not (np.isfinite(index) and np.all(np.isfinite(pose))) or int(index) in frames:
                continue
            q = self.station.plant.GetPositions(self.station.plant_context(
                self.simulator.get_context()))
            _, X_WF = self._poses_from_positions(q)
            r = relative_pose_body(np.array([pose[0], pose[1], pose[5]]), planar_pose(X_WF))
            r[2] = self._continuous(r[2])
            frames[int(index)] = r
        if len(frames) < MIN_AVERAGED_FRAMES:
            return None
        r = np.mean(np.array(list(frames.values())), axis=0)
        self._theta_ref = float(r[2])
        self._last_measured = r.copy()
        self.last_averaged_frames = len(frames)
        return r

    def _lost_error(self) -> RuntimeError:
        return RuntimeError(f"no object in the grasp: it left at t = {self._lost[0]:.3f} s "
                            f"({self._lost[1]})")

    def true_relative_pose(self) -> np.ndarray:
        """Ground-truth r_f^B now (simulation only) [m, m, rad]."""
        q = self.station.plant.GetPositions(self.station.plant_context(
            self.simulator.get_context()))
        X_WB, X_WF = self._poses_from_positions(q)
        r = relative_pose_body(planar_pose(X_WB), planar_pose(X_WF))
        r[2] = self._theta_ref + float(wrap_angle(r[2] - self._theta_ref))
        return r

    # ---------------------------------------------------------------- executing
    def execute(self, plan: DynamicRegraspPlan) -> ExecutionResult:
        """Run ``plan`` from the current grasp; the world keeps the final state."""
        plan.require_success()
        check_joint_limits(plan, self.limits)
        wall_start = time.perf_counter()
        if self._lost is not None:
            return self._failed_before(plan, wall_start)
        config = self.scenario.executor
        joint_q = plan.joint_q
        reference, t_begin, approach = self._move_then(plan, joint_q)
        t_plan0 = t_begin + approach
        duration = joint_q.end_time() - joint_q.start_time()
        self.check_clearance(plan, reference, t_begin=t_begin, t_plan0=t_plan0)
        feedback = self.station.feedback
        if feedback is None:
            self.station.controller.set_reference(reference)
        else:
            counters_before = feedback.counters(self.simulator.get_context())
            feedback.set_plan(reference, r_f_B=plan.r_f_B, q_object=plan.q_object,
                              t_plan0=t_plan0,
                              slide=plan.sliding_interval, end=plan.total_time,
                              q_hand=plan.q_hand, params=plan.params)
        t_end = t_plan0 + duration + config.settle_time
        completed = self._advance(t_end)
        self._command = reference.value(reference.end_time())[:, 0]
        result = self._result(plan, t_plan0=t_plan0, t_stop=self.time, approach=approach,
                              completed=completed, wall_start=wall_start,
                              sim_start=t_begin)
        if feedback is not None:
            context = self.simulator.get_context()
            # The next approach starts from the command actually in force (plan + the
            # correction still decaying).
            self._command = self._command + feedback.correction(context)
            after = feedback.counters(context)
            result.feedback = SlideFeedbackReport(
                ticks_active=after["ticks_active"] - counters_before["ticks_active"],
                ticks_saturated=after["ticks_saturated"] - counters_before["ticks_saturated"],
                ticks_stale=after["ticks_stale"] - counters_before["ticks_stale"],
                fallbacks=after["fallbacks"] - counters_before["fallbacks"],
                max_error_xy=after["max_error_xy"],
                max_correction_xy=after["max_correction_xy"],
                rate_hz=1.0 / feedback.period, law=feedback.config.law,
                ticks_position_limited=(after["ticks_position_limited"]
                                        - counters_before["ticks_position_limited"]))
        self.results.append(result)
        return result

    def approach(self, plan: DynamicRegraspPlan) -> float:
        """Move to ``plan``'s start configuration (the same minimum-jerk move as
        :meth:`execute` makes first) and hold ``executor.settle_time`` there, without
        running the plan; returns the move's duration [s]. Refuses what :meth:`execute`
        refuses (joint limits, clearance) with the same errors. The loop measures the grasp
        after it (``executor.replan_after_approach``): the move shifts the object in the
        grasp a little, after the measurement the plan was made from. A later
        :meth:`execute` of this plan then starts with no move; of a plan replanned from
        here, with a short one.
        """
        plan.require_success()
        check_joint_limits(plan, self.limits)
        if self._lost is not None:
            return 0.0
        config = self.scenario.executor
        q_plan = plan.joint_q.value(plan.joint_q.start_time())[:, 0]
        at_start = PiecewisePolynomial.ZeroOrderHold([0.0, config.settle_time + 1e-3],
                                                     np.column_stack([q_plan, q_plan]))
        reference, t_begin, duration = self._move_then(plan, at_start)
        self.check_clearance(plan, reference, t_begin=t_begin, t_plan0=t_begin + duration)
        if self.station.feedback is None:
            self.station.controller.set_reference(reference)
        else:
            self.station.feedback.set_plan(reference, r_f_B=None)
        self._advance(t_begin + duration + config.settle_time)
        self._command = reference.value(reference.end_time())[:, 0]
        return duration

    def _move_then(self, plan: DynamicRegraspPlan, tail):
        """(reference, its start time, the move's duration): from the command in force, the
        minimum-jerk move to ``plan``'s start configuration, then ``tail`` (WAM joints 1, 4,
        6) with the other joints held."""
        config = self.scenario.executor
        q_start = planar_wam_positions(plan.joint_q.value(plan.joint_q.start_time())[:, 0])
        move = minimum_jerk_duration(q_start - self._command,
                                     max_velocity=config.approach_max_velocity,
                                     max_acceleration=config.approach_max_acceleration)
        t_begin = self.time
        reference = joint_reference(t0=t_begin, q_now=self._command, q_start=q_start,
                                    approach_duration=move, joint_q=tail,
                                    hold=planar_wam_positions(np.zeros(3)))
        return reference, t_begin, move

    def check_clearance(self, plan: DynamicRegraspPlan, reference, *, t_begin: float,
                        t_plan0: float) -> float:
        """Raise ``ValueError`` when the approach or the plan brings the object closer than
        ``executor.min_clearance`` to a WAM link; return the smallest distance found
        (inf when nothing came within the limit).

        The approach is checked with the object at the last measured grasp, the plan with
        the object at the plan's r_f^B(t), every ``executor.clearance_check_period``.
        """
        config = self.scenario.executor
        checker = self.clearance_checker
        limit, dt = config.min_clearance, config.clearance_check_period
        phases = []
        if t_plan0 > t_begin:
            times = np.append(np.arange(t_begin, t_plan0, dt), t_plan0)
            q = np.array([reference.value(t)[:, 0] for t in times])
            distance, link, t = checker.closest(
                times, q, np.tile(self._last_measured, (times.size, 1)), max_distance=limit)
            phases.append(("the approach to the plan's start", distance, link,
                           None if t is None else t - t_plan0))
        # The plan itself (cached: the station planner has usually checked it already).
        phases.append(("the plan", *checker.plan_closest(plan, dt=dt,
                                                          max_distance=limit + 0.1)))
        smallest = math.inf
        for what, distance, link, t in phases:
            if distance < limit:
                raise ValueError(
                    f"plan: the object would come {1e3 * distance:.1f} mm from WAM {link} "
                    f"during {what} at t = {t:.3f} s on the plan's clock, which "
                    f"breaks 'clearance >= executor.min_clearance = {1e3 * limit:g} mm' (the "
                    "executor refuses the plan before simulating; a plan that folds the "
                    "elbow sweeps the plate into the arm: plan with a larger "
                    "Arm3R.min_elbow_angle, see hardware_sim.pinch.regrasp)"
                )
            smallest = min(smallest, distance)
        return smallest

    @property
    def clearance_checker(self) -> ClearanceChecker:
        """The object-to-arm distance checker on this station (built on first use)."""
        if self._clearance is None:
            self._clearance = ClearanceChecker(self.station)
        return self._clearance

    def _failed_before(self, plan, wall_start) -> ExecutionResult:
        t, why = self._lost
        r = np.full(3, np.nan)
        return ExecutionResult(
            success=False, reason=f"the object already left the grasp at t = {t:.3f} s ({why})",
            t=np.zeros(0), r_f_B_measured=np.zeros((0, 3)), final_r_f_B_measured=r,
            failure_time=t, wall_time=time.perf_counter() - wall_start)

    def _logged(self, name: str):
        log = self.station.loggers[name].FindLog(self.simulator.get_context())
        return log.sample_times(), log.data()

    def _result(self, plan, *, t_plan0, t_stop, approach, completed, wall_start, sim_start):
        times, states = self._logged("plant_state")
        keep = times >= t_plan0 - 1e-9
        times, states = times[keep], states[:, keep]
        n = times.shape[0]
        q_object = np.zeros((n, 3))
        q_hand = np.zeros((n, 3))
        v_hand = np.zeros((n, 3))
        plant, context = self.station.plant, self._fk_context
        for i in range(n):
            plant.SetPositionsAndVelocities(context, states[:, i])
            X_WB = plant.EvalBodyPoseInWorld(context, self._object_body)
            X_WF = self._pad_frame.CalcPoseInWorld(context)
            V_WF = self._pad_frame.CalcSpatialVelocityInWorld(context)
            q_object[i] = planar_pose(X_WB)
            q_hand[i] = planar_pose(X_WF)
            v_hand[i] = (V_WF.translational()[0], V_WF.translational()[1],
                         V_WF.rotational()[2])
        r_true = relative_pose_body(q_object, q_hand)
        r_true[:, 2] = self._theta_ref + np.unwrap(wrap_angle(r_true[:, 2] - self._theta_ref))
        # Measured: CAF estimates at their tick times, hand from the encoders then.
        est_times, estimates = self._logged("object.estimate")
        t_query = estimates[ESTIMATE_LAYOUT["t_query"]]
        usable = (t_query >= t_plan0 - 1e-9) & np.isfinite(estimates[1])
        t_query, estimates = t_query[usable], estimates[:, usable]
        index = np.clip(np.searchsorted(times, t_query - 1e-9), 0, max(n - 1, 0))
        pose = estimates[ESTIMATE_LAYOUT["pose"]]
        q_object_measured = np.column_stack([pose[0], pose[1], pose[5]])
        r_measured = relative_pose_body(q_object_measured, q_hand[index]) if n else \
            np.zeros((0, 3))
        if len(r_measured):
            r_measured[:, 2] = self._theta_ref + np.unwrap(
                wrap_angle(r_measured[:, 2] - self._theta_ref))
        stale = estimates[ESTIMATE_LAYOUT["stale"]] > 0.5
        # Finger tracking (Fig. 4.14): actual (encoders + FK) minus planned, plan window.
        t_rel = times - t_plan0
        duration = plan.q_hand.end_time() - plan.q_hand.start_time()
        window = (t_rel >= 0) & (t_rel <= duration + 1e-9)
        planned = np.array([plan.q_hand.value(plan.q_hand.start_time() + t)[:, 0]
                            for t in t_rel[window]]).reshape(-1, 3)
        error = q_hand[window] - planned
        error[:, 2] = wrap_angle(error[:, 2])
        joint_error = (states[: self._nq][list(PLANAR_JOINT_INDICES)][:, window]
                       if window.any() else np.zeros((3, 0)))
        joint_planned = np.array([plan.joint_q.value(plan.joint_q.start_time() + t)[:, 0]
                                  for t in t_rel[window]]).reshape(-1, 3).T
        joint_error = joint_error - joint_planned
        if completed:
            final_measured = self.measure_relative_pose()
            success, reason, failure_time = True, "executed", None
        else:
            t_fail, why = self._lost
            final_measured = r_measured[-1] if len(r_measured) else np.full(3, np.nan)
            success, reason, failure_time = False, (
                f"the object left the grasp at t = {t_fail - t_plan0:.3f} s on the plan's "
                f"clock ({why})"), t_fail - t_plan0
        final_true = r_true[-1] if n else np.full(3, np.nan)
        if completed:
            self._theta_ref = float(final_measured[2])
        return ExecutionResult(
            success=success,
            reason=reason,
            t=t_query - t_plan0,
            r_f_B_measured=r_measured,
            final_r_f_B_measured=final_measured,
            r_f_B_true=r_true[index] if n else np.zeros((0, 3)),
            final_r_f_B_true=final_true,
            hand_tracking_mean_abs=np.mean(np.abs(error), axis=0) if len(error) else None,
            hand_tracking_std=np.std(error, axis=0) if len(error) else None,
            sim_time=t_stop - sim_start,
            wall_time=time.perf_counter() - wall_start,
            failure_time=failure_time,
            trace=ExecutionTrace(t=t_rel, q_hand=q_hand, q_object=q_object, r_f_B=r_true,
                                 v_hand=v_hand),
            q_object_measured=q_object_measured,
            approach_duration=approach,
            station_time_plan_start=t_plan0,
            vision_stale_fraction=float(np.mean(stale)) if stale.size else 1.0,
            joint_tracking_mean_abs=(np.mean(np.abs(joint_error), axis=1)
                                     if joint_error.size else None),
            joint_tracking_max_abs=(np.max(np.abs(joint_error), axis=1)
                                    if joint_error.size else None),
        )

    # ---------------------------------------------------------------- replay
    def save_replay(self, path) -> None:
        """Write the Meshcat recording of everything so far as a self-contained HTML file."""
        if not self._recording:
            raise ValueError("no recording: set visualization.meshcat or "
                             "visualization.replay_html in the scenario, or pass meshcat=")
        visualizer = self.station.visualizer
        visualizer.StopRecording()
        visualizer.PublishRecording()
        self.station.frame_replay_camera(self.simulator.get_context())
        write_replay(self.station.meshcat, path)
        visualizer.StartRecording()
