"""The chapter-5 experiment on the spring station (Secs. 5.7.2-5.7.3).

:func:`run_hand_path` executes a hand translation p_h(t) on a freshly built station
(settle, then the WAM tracks the path by inverse kinematics, then settle) and returns a
:class:`HandPathRecord`: fingertip-sphere centres in B from the joint encoders and
forward kinematics with B from the motion capture (the CAF estimate), the hand position
p_h the same way, and the true object pose (simulation only) for the drift.

:func:`run_spring_experiment` is the whole experiment:

1. *identification run* (Sec. 5.7.2): from the grasp at ``identification.initial_heights``
   the hand moves ``travel`` in -y_B over ``duration`` (minimum jerk); ``samples``
   fingertip samples over the motion;
2. *identify* mu, K_1^H, K_2^H, p_01^H, p_02^H with
   :func:`planning.spring.identify.identify_spring_parameters`;
3. *plan* the FCmap (LP 5.41), xi* and the robust path S -> G (5.42) with the
   identified parameters (a goal outside the FCmap is refused before simulating);
4. *execute* the plan on a station whose grasp starts at S (the hand first moves, over
   ``APPROACH_TIME``, from where the programmed springs hold the grasp to the plan's
   start), measure the final contacts against G, and run the quasistatic model on the
   executed (measured) hand motion for model-vs-physics.

Failures of the physics (a finger losing contact, the object tipping or sliding on the
table, a fingertip sliding the wrong way) are reported in ``ExperimentResult.success``
and ``reason`` with their time, not raised.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

from drake_slide.extruded_object import ExtrudedObject
from drake_slide.params import SpringGraspParams
from drake_slide.spring_simulation import simulate_planar_contacts
from hardware_sim.common.vision import ESTIMATE_LAYOUT
from hardware_sim.spring.scenario import SpringScenario
from hardware_sim.spring.station import build_spring_station, programmed_fingers
from planning.spring.fcmap import (
    SpringRegraspConfig,
    compute_fcmap,
    grasp_feasibility,
    most_robust_curve,
)
from planning.spring.identify import FingertipTrajectory, identify_spring_parameters
from planning.spring.regrasp import plan_spring_regrasp

__all__ = [
    "APPROACH_TIME",
    "ExperimentResult",
    "HandPathRecord",
    "check_physics",
    "identification_hand_path",
    "run_hand_path",
    "run_spring_experiment",
]

APPROACH_TIME = 1.0  # [s] hand move from the programmed grasp's p_h to a plan's start
SETTLE_AFTER = 0.3  # [s] hold after a path before the final measurement
# Physics failure thresholds (reported, not raised).
CONTACT_LOSS_GAP = 1.5e-3  # fingertip centre farther than this from its side [m]
TIP_ANGLE_DEG = 2.0  # object tilt [deg]
OBJECT_SLIDE = 2e-3  # object displacement on the table [m]
WRONG_WAY = 1e-3  # rise of a contact above its running minimum while sliding down [m]


@dataclasses.dataclass
class HandPathRecord:
    """What :func:`run_hand_path` measured (station clock; path starts at ``t_path``)."""

    # Sample times [s] (N,) at the WAM control rate.
    t: np.ndarray
    # Fingertip-sphere centres in B from encoders + FK and mocap B (N, 2, 2) [m].
    fingertips: np.ndarray
    # The same with the true object pose (simulation only; for the physics checks).
    fingertips_true: np.ndarray
    # The thesis' hand position p_h in B from encoders + FK (N, 2) [m].
    hand: np.ndarray
    # True object position (N, 3) [m] and tilt from upright (N,) [rad] (simulation only).
    object_position: np.ndarray
    object_tilt: np.ndarray
    # Time the path starts and ends on the station clock [s].
    t_path: float
    t_end: float
    # Simulated time / wall time of the simulation [-] and the wall time [s].
    real_time_factor: float
    simulation_wall_time: float
    # The initial hand position of the grasp held by the programmed springs (B) [m].
    initial_hand: np.ndarray

    def path_slice(self) -> slice:
        """Samples from the path's start to its end."""
        i0 = int(np.searchsorted(self.t, self.t_path - 1e-9))
        i1 = int(np.searchsorted(self.t, self.t_end + 1e-9))
        return slice(i0, i1)


def identification_hand_path(p_h0, *, travel: float, duration: float, samples: int):
    """Times (N,) and hand positions (N, 2): ``travel`` in -y over ``duration`` (min jerk)."""
    t = np.linspace(0.0, duration, int(samples))
    s = t / duration
    profile = 10 * s**3 - 15 * s**4 + 6 * s**5
    return t, np.asarray(p_h0, float) + np.outer(profile, [0.0, -travel])


def _with_heights(scenario: SpringScenario, heights) -> SpringScenario:
    copy = dataclasses.replace(scenario, initial_heights=np.asarray(heights, float))
    copy.validate()
    return copy


def run_hand_path(scenario: SpringScenario, times, hand_positions, *, meshcat=None,
                  from_initial: bool = True, progress=None) -> HandPathRecord:
    """Build the station, settle, track p_h(t) (B), settle; record (module docstring).

    With ``from_initial`` the path's first point must be the station's initial hand
    position; otherwise a minimum-jerk approach of ``APPROACH_TIME`` from it is
    prepended. Refuses (ValueError) before simulating when the WAM cannot follow.
    """
    station = build_spring_station(scenario=scenario, meshcat=meshcat)
    times = np.asarray(times, float) - float(times[0])
    hands = np.asarray(hand_positions, float)
    start = station.initial_hand
    if not from_initial:
        approach_t = np.linspace(0.0, APPROACH_TIME, 51)
        s = approach_t / APPROACH_TIME
        profile = 10 * s**3 - 15 * s**4 + 6 * s**5
        approach = start + np.outer(profile, hands[0] - start)
        times = np.concatenate([approach_t, APPROACH_TIME + times[1:]])
        hands = np.vstack([approach, hands[1:]])
    elif np.linalg.norm(hands[0] - start) > 1e-6:
        raise ValueError(f"hand_positions[0] = {hands[0]} breaks 'equals the initial hand "
                         f"position {start}' (use from_initial=False to approach it)")
    t0 = scenario.settle_time
    reference = station.joint_reference_for_hand_path(times, hands, t0=t0)
    simulator = station.create_simulator()
    station.reference.set_reference(reference)
    if station.visualizer is not None:
        station.visualizer.StartRecording()
    t_end = t0 + times[-1]
    started = time.perf_counter()
    chunk = 1.0
    while simulator.get_context().get_time() < t_end + SETTLE_AFTER - 1e-9:
        target = min(simulator.get_context().get_time() + chunk, t_end + SETTLE_AFTER)
        simulator.AdvanceTo(target)
        if progress is not None:
            progress(target / (t_end + SETTLE_AFTER))
    wall = time.perf_counter() - started
    if station.visualizer is not None:
        station.visualizer.StopRecording()
        station.visualizer.PublishRecording()
    return _record(station, simulator, t0, t_end, wall)


def _record(station, simulator, t0: float, t_end: float, wall: float) -> HandPathRecord:
    log = station.loggers["plant_state"].FindLog(simulator.get_context())
    est = station.loggers["object.estimate"].FindLog(simulator.get_context())
    t = log.sample_times()
    x = log.data()
    plant = station.plant
    context = plant.CreateDefaultContext()
    obj_body = plant.GetBodyByName("extruded_object", station.models.object)
    palm = plant.GetFrameByName("allegro_palm", station.models.hand)
    fingers = (station.scenario.hand.finger_1, station.scenario.hand.finger_2)
    tips = [plant.GetFrameByName(f"{f}_tip", station.models.hand) for f in fingers]
    # Motion-capture estimate of B (CAF position + rpy) at the state samples; before the
    # filter has a fresh estimate (stale or NaN), the first fresh one.
    est_t = est.sample_times()
    data = est.data()
    est_pose = np.array(data[ESTIMATE_LAYOUT["pose"]])
    fresh = ((data[ESTIMATE_LAYOUT["stale"]] == 0) & np.all(np.isfinite(est_pose), axis=0)
             & (data[ESTIMATE_LAYOUT["samples"]] >= station.scenario.filter.n))
    if not np.any(fresh):
        raise ValueError("the motion capture gave no fresh object estimate during the run")
    first = int(np.argmax(fresh))
    for k in range(est_t.size):
        if not fresh[k]:
            est_pose[:, k] = est_pose[:, first] if k < first else est_pose[:, k - 1]
    n = t.size
    fingertips = np.empty((n, 2, 2))
    fingertips_true = np.empty((n, 2, 2))
    hand = np.empty((n, 2))
    obj_pos = np.empty((n, 3))
    tilt = np.empty(n)
    X_PalmH = station.X_PalmH
    for k in range(n):
        plant.SetPositionsAndVelocities(context, x[:, k])
        j = min(max(int(np.searchsorted(est_t, t[k])), 0), est_t.size - 1)
        pose = est_pose[:, j]
        X_WB = RigidTransform(RollPitchYaw(pose[3:6]), pose[:3])
        X_BW = X_WB.inverse()
        X_true = obj_body.EvalPoseInWorld(context)
        X_BW_true = X_true.inverse()
        for i, frame in enumerate(tips):
            p_W = frame.CalcPoseInWorld(context).translation()
            fingertips[k, i] = (X_BW @ p_W)[:2]
            fingertips_true[k, i] = (X_BW_true @ p_W)[:2]
        X_WH = palm.CalcPoseInWorld(context) @ X_PalmH
        hand[k] = (X_BW @ X_WH.translation())[:2]
        obj_pos[k] = X_true.translation()
        R_rel = station.X_WB.rotation().inverse() @ X_true.rotation()
        tilt[k] = abs(R_rel.ToAngleAxis().angle())
    simulated = simulator.get_context().get_time()
    return HandPathRecord(t=t, fingertips=fingertips, fingertips_true=fingertips_true,
                          hand=hand, object_position=obj_pos,
                          object_tilt=tilt, t_path=t0, t_end=t_end,
                          real_time_factor=simulated / wall, simulation_wall_time=wall,
                          initial_hand=station.initial_hand)


def check_physics(record: HandPathRecord, obj: ExtrudedObject, *, sliding_down=(True, True)
                  ) -> tuple[bool, str]:
    """(ok, reason): contact kept, object upright and still, contacts never sliding back
    (checked on the true fingertip positions in B: the physics, not the sensors)."""
    tips = record.fingertips_true
    for i in (1, 2):
        y = np.clip(tips[:, i - 1, 1], 0.0, obj.side_height)
        gap = np.abs(tips[:, i - 1, 0] - obj.side_x(i, y)) * np.cos(
            np.arctan(np.abs(obj.side_slope(i, y))))
        bad = np.nonzero(gap > CONTACT_LOSS_GAP)[0]
        if bad.size:
            k = bad[0]
            return False, (f"finger {i} lost contact at t = {record.t[k]:.3f} s (centre "
                           f"{1e3 * gap[k]:.2f} mm off its side)")
    bad = np.nonzero(np.degrees(record.object_tilt) > TIP_ANGLE_DEG)[0]
    if bad.size:
        return False, f"the object tipped at t = {record.t[bad[0]]:.3f} s"
    drift = np.linalg.norm(record.object_position - record.object_position[0], axis=1)
    bad = np.nonzero(drift > OBJECT_SLIDE)[0]
    if bad.size:
        return False, f"the object slid on the table at t = {record.t[bad[0]]:.3f} s"
    window = record.path_slice()
    for i in (1, 2):
        y = tips[window, i - 1, 1]
        if sliding_down[i - 1]:
            rise = y - np.minimum.accumulate(y)
            bad = np.nonzero(rise > WRONG_WAY)[0]
            if bad.size:
                k = bad[0]
                return False, (f"finger {i} slid the wrong way (up) at t = "
                               f"{record.t[window][k]:.3f} s")
    return True, "ok"


@dataclasses.dataclass
class ExperimentResult:
    """The whole chapter-5 experiment (see :func:`run_spring_experiment`)."""

    success: bool
    reason: str
    summary: dict
    identification_record: HandPathRecord | None = None
    identification: object | None = None
    trajectory: FingertipTrajectory | None = None
    plan: object | None = None
    config: SpringRegraspConfig | None = None
    regrasp_record: HandPathRecord | None = None
    model_heights: np.ndarray | None = None


def _params_dict(params: SpringGraspParams) -> dict:
    return {"mu": float(params.mu),
            "K1": np.asarray(params.stiffness_1).tolist(),
            "K2": np.asarray(params.stiffness_2).tolist(),
            "p01": np.asarray(params.rest_point_1).tolist(),
            "p02": np.asarray(params.rest_point_2).tolist()}


def run_spring_experiment(scenario: SpringScenario, *, meshcat=None, progress=None
                          ) -> ExperimentResult:
    """Identification run, identification, planning and execution (module docstring)."""
    started = time.perf_counter()
    obj = scenario.extruded_object
    programmed = programmed_fingers(scenario)
    summary: dict = {"programmed": _params_dict(programmed),
                     "simulated_friction": {"finger_object": scenario.contact.finger_friction,
                                            "object_table": scenario.contact.table_friction}}

    def stage(name, fraction_from, fraction_to):
        if progress is None:
            return None
        return lambda f: progress(name, fraction_from + f * (fraction_to - fraction_from))

    # 0. Refuse a goal (or start) outside the FCmap before simulating anything: checked
    # with the programmed springs here, and again with the identified ones before the
    # regrasp run (then a failed experiment, reported).
    run = scenario.regrasp
    programmed_config = SpringRegraspConfig(
        fingers=programmed, extruded_object=obj, start=run.start, goal=run.goal,
        table_friction=scenario.contact.table_friction)
    for name, point in (("goal", run.goal), ("start", run.start)):
        feasible, why, _ = grasp_feasibility(point, config=programmed_config)
        if not feasible:
            raise ValueError(f"regrasp.{name} = {np.asarray(point).tolist()} m is outside the "
                             f"FCmap's feasible region ({why}); refused before simulating")
    # 1. Identification run.
    ident = scenario.identification
    ident_scenario = _with_heights(scenario, ident.initial_heights)
    probe = build_spring_station(scenario=ident_scenario, loggers=False)
    t_id, hands_id = identification_hand_path(probe.initial_hand, travel=ident.travel,
                                              duration=ident.duration, samples=ident.samples)
    del probe
    record_id = run_hand_path(ident_scenario, t_id, hands_id, progress=stage("identify run",
                                                                             0.0, 0.35))
    window = record_id.path_slice()
    t_rec = record_id.t[window] - record_id.t_path
    # Resample to the requested number of samples over the motion.
    t_s = np.linspace(t_rec[0], t_rec[-1], int(ident.samples))
    hand_s = np.column_stack([np.interp(t_s, t_rec, record_id.hand[window, k]) for k in (0, 1)])
    tips_s = np.stack([np.column_stack([np.interp(t_s, t_rec, record_id.fingertips[window, i, k])
                                        for k in (0, 1)]) for i in (0, 1)], axis=1)
    trajectory = FingertipTrajectory(t=t_s, hand=hand_s, fingertips=tips_s,
                                     metadata={"source": "spring station identification run"})
    ok_id, reason_id = check_physics(record_id, obj)
    summary["identification_run"] = {"physics_ok": ok_id, "reason": reason_id,
                                     "real_time_factor": record_id.real_time_factor,
                                     "samples": int(t_s.size)}
    # 2. Identify.
    identified = identify_spring_parameters(trajectory, obj=obj)
    if progress is not None:
        progress("identified", 0.4)
    summary["identified"] = _params_dict(identified.parameters)
    summary["identification"] = {
        "success": identified.success, "reason": identified.reason,
        "mean_abs_error_mm": 1e3 * identified.mean_abs_error,
        "std": identified.std, "stiffness_gauge_sums_N_per_m":
            identified.stiffness_sums.tolist(),
        "solve_time_s": identified.solve_time}
    # 3. Plan with the identified parameters.
    config = SpringRegraspConfig(fingers=identified.parameters, extruded_object=obj,
                                 start=run.start, goal=run.goal,
                                 sticking_time=run.sticking_time, sliding_time=run.sliding_time,
                                 kappa=run.kappa, grid_size=run.grid_size,
                                 table_friction=scenario.contact.table_friction)
    result = ExperimentResult(success=False, reason="", summary=summary,
                              identification_record=record_id, identification=identified,
                              trajectory=trajectory, config=config)
    for name, point in (("goal", run.goal), ("start", run.start)):
        feasible, why, _ = grasp_feasibility(point, config=config)
        if not feasible:
            result.reason = (f"regrasp.{name} = {np.asarray(point).tolist()} m is outside the "
                             f"FCmap of the identified parameters ({why})")
            summary.update(success=False, reason=result.reason,
                           wall_time_s=time.perf_counter() - started)
            return result
    fcmap = compute_fcmap(config)
    curve = most_robust_curve(config, fcmap)
    plan = plan_spring_regrasp(config, fcmap=fcmap, curve=curve)
    result.plan = plan
    summary["plan"] = {"success": plan.success, "reason": plan.reason,
                       "phase_times_s": [run.sticking_time, run.sliding_time]}
    if progress is not None:
        progress("planned", 0.45)
    if not plan.success:
        result.reason = f"planning failed: {plan.reason}"
        summary.update(success=False, reason=result.reason,
                       wall_time_s=time.perf_counter() - started)
        return result
    # 4. Execute from a grasp at S.
    exec_scenario = _with_heights(scenario, run.start)
    record = run_hand_path(exec_scenario, plan.times, plan.hand_positions, meshcat=meshcat,
                           from_initial=False, progress=stage("regrasp run", 0.45, 0.95))
    result.regrasp_record = record
    window = record.path_slice()
    # Final contacts: the mean over the last settle samples (averages the mocap noise).
    settled = record.t >= record.t_end + 0.5 * SETTLE_AFTER
    final = record.fingertips[settled].mean(axis=0)
    final_true = record.fingertips_true[settled].mean(axis=0)
    goal_points = np.array([obj.contact_point(i, run.goal[i - 1]) for i in (1, 2)])
    start_tips = record.fingertips[window][0]
    errors = np.linalg.norm(final - goal_points, axis=1)
    travel = np.array([float(obj.arc_length(i, start_tips[i - 1, 1], final[i - 1, 1]))
                       for i in (1, 2)])
    # Quasistatic model on the executed (measured) hand motion, identified parameters.
    t_exec = record.t[window] - record.t[window][0]
    sim = simulate_planar_contacts(
        obj=obj, mu=identified.parameters.mu,
        stiffnesses=np.stack(identified.parameters.stiffnesses),
        rest_points=np.stack(identified.parameters.rest_points), times=t_exec,
        hand_positions=record.hand[window], initial_heights=start_tips[:, 1], validate=False)
    model_final = obj.contact_geometry(sim.heights[0, -1])[0]
    model_errors = np.linalg.norm(model_final - goal_points, axis=1)
    result.model_heights = sim.heights[0]
    drift = np.linalg.norm(record.object_position - record.object_position[0], axis=1)
    ok, reason = check_physics(record, obj)
    summary.update({
        "travel_mm": (1e3 * travel).tolist(),
        "final_error_mm": (1e3 * errors).tolist(),
        "final_error_true_mm": (1e3 * np.linalg.norm(final_true - goal_points, axis=1)).tolist(),
        "final_error_percent_of_travel": (100 * errors / np.maximum(travel, 1e-9)).tolist(),
        "model_final_error_mm": (1e3 * model_errors).tolist(),
        "model_vs_physics_final_mm": (1e3 * np.linalg.norm(model_final - final, axis=1)).tolist(),
        "object_drift_mm": float(1e3 * drift.max()),
        "object_max_tilt_deg": float(np.degrees(record.object_tilt.max())),
        "real_time_factor": float(
            (record.t[-1] + record_id.t[-1])
            / (record.simulation_wall_time + record_id.simulation_wall_time)),
    })
    within = bool(np.all(errors <= 0.01 * travel))
    if not ok:
        result.success, result.reason = False, reason
    elif not within:
        result.success = False
        result.reason = (f"final errors {np.round(1e3 * errors, 2).tolist()} mm exceed 1 % of "
                         f"the travel {np.round(1e3 * travel, 1).tolist()} mm")
    else:
        result.success, result.reason = True, "reached G within 1 % of the travel"
    summary["wall_time_s"] = time.perf_counter() - started
    summary["success"], summary["reason"] = result.success, result.reason
    return result


_ = math
