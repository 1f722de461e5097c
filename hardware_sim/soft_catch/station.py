"""The soft-catch demo of thesis Sec. 3.4 on the simulated ERIN testbed.

:func:`build_soft_catch_station` builds the diagram as a straight line of steps from a
:class:`~hardware_sim.soft_catch.scenario.SoftCatchScenario`:

1. ``MultibodyPlant`` + ``SceneGraph``: the WAM (``hardware_sim.common.models``) with the palm
   board on its flange instead of the gripper, and the 2.5 in pressure ball as a free
   body (``hardware_sim.soft_catch.models``); the robot's self-collisions filtered out.
2. The waiting configuration: Drake's ``InverseKinematics`` puts the end-point (one ball
   radius above the palm centre) at ``arm.wait_position`` with the palm level, nearest
   to ``arm.nominal_posture``.
3. The user's hand (:class:`~hardware_sim.soft_catch.systems.Thrower`) holding,
   swinging and releasing the ball (seeded throw).
4. Motion capture of the ball and the palm (360 Hz, Sec. 3.2.1 delays, spikes, noise)
   and the 500 Hz CAF estimator of the ball (``hardware_sim.common.vision``).
5. The catch controller at 500 Hz: :class:`SoftCatchPlanner` (free flight, Eqs.
   3.1-3.5, palming) -> :class:`EndPointIk` (joint reference) -> the existing WAM
   controller (``hardware_sim.common.controller``, computed torque + PD, reference from its
   input ports).
6. Loggers and Meshcat.

:func:`run_soft_catch` simulates it and measures the catch from the simulation truth
(:class:`SoftCatchResult`): success (ball resting on the board near its centre), the
relative speed ball vs palm at the first contact against the ball's speed, the largest
bounce, the position and velocity matching error at the contact, the planner's
decisions and the wall time. The Fig. 3.6 analogue is drawn by
:func:`drake_slide.app.figures.soft_catch.catch_figure`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np
from pydrake.geometry import (
    Meshcat,
    MeshcatVisualizer,
    SceneGraph,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.solvers import Solve
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, VectorLogSink

from drake_slide.checks import check_positive
from hardware_sim.common.controller import WamController, add_wam_controller, make_control_plant
from hardware_sim.common.meshcat import add_meshcat, frame_camera, write_replay
from hardware_sim.common.models import WAM_URL, make_parser
from hardware_sim.common.runtime import tune_allocator
from hardware_sim.common.simulator import create_simulator, exclude_collisions_within
from hardware_sim.common.vision import (
    CafEstimator,
    MotionCaptureSensor,
    TrackedBody,
    add_motion_capture,
)
from hardware_sim.soft_catch.kinematics import (
    EndPointKinematics,
    JointLimits,
    JointReferenceIntegrator,
    level_rotation,
)
from hardware_sim.soft_catch.models import BALL_RADIUS, BALL_URL, PALM_URL
from hardware_sim.soft_catch.scenario import SoftCatchScenario
from hardware_sim.soft_catch.systems import (
    PLANNER_STATUS,
    EndPointIk,
    SoftCatchPlanner,
    Thrower,
)

__all__ = [
    "SoftCatchModels",
    "SoftCatchResult",
    "SoftCatchStation",
    "build_soft_catch_station",
    "frame_catch_camera",
    "run_soft_catch",
    "simulate_soft_catch",
]

# The replay camera keeps in view the ball and the palm centre from this long before the
# first contact to the end [s] (the whole run without a contact), and this radius round
# them [m]: half the palm board's width (0.3048 m).
REPLAY_LEAD_TIME = 0.1
REPLAY_PAD = 0.15


@dataclasses.dataclass(frozen=True)
class SoftCatchModels:
    """Model instances of the soft-catch plant."""

    wam: ModelInstanceIndex
    palm: ModelInstanceIndex
    ball: ModelInstanceIndex


@dataclasses.dataclass
class SoftCatchStation:
    """A built soft-catch diagram and handles on its parts."""

    scenario: SoftCatchScenario
    diagram: Diagram
    plant: MultibodyPlant
    scene_graph: SceneGraph
    models: SoftCatchModels
    controller: WamController
    thrower: Thrower
    sensor: MotionCaptureSensor
    estimator: CafEstimator
    planner: SoftCatchPlanner
    ik: EndPointIk
    # "plant_state" (every plant step), "planner_status", "joint_reference",
    # "ball.estimate" (every control tick).
    loggers: dict[str, VectorLogSink]
    meshcat: Meshcat | None
    visualizer: MeshcatVisualizer | None
    # The waiting configuration (7) [rad] and the end-point (ball centre on the palm
    # centre) in the palm-surface frame.
    initial_wam_positions: np.ndarray
    X_SE: RigidTransform

    @property
    def palm_surface(self):
        return self.plant.GetFrameByName("palm_surface", self.models.palm)

    @property
    def ball_body(self):
        return self.plant.GetBodyByName("ball", self.models.ball)

    def create_simulator(self) -> Simulator:
        """A simulator on a fresh default context (the waiting pose, the ball in hand)."""
        return create_simulator(self.diagram, self.controller)


def _waiting_configuration(plant: MultibodyPlant, models: SoftCatchModels,
                           scenario: SoftCatchScenario, R_level: np.ndarray) -> np.ndarray:
    """WAM joints putting the end-point at ``arm.wait_position``, palm level (Drake IK)."""
    arm = scenario.arm
    ik = InverseKinematics(plant)
    surface = plant.GetFrameByName("palm_surface", models.palm)
    target = np.asarray(arm.wait_position, float)
    ik.AddPositionConstraint(surface, [0.0, 0.0, BALL_RADIUS], plant.world_frame(),
                             target - 1e-6, target + 1e-6)
    ik.AddOrientationConstraint(plant.world_frame(), RotationMatrix(R_level), surface,
                                RotationMatrix(), 1e-6)
    q = ik.q()
    wam_start = plant.GetJointByName("wam_joint1", models.wam).position_start()
    q_wam = q[wam_start:wam_start + 7]
    nominal = np.asarray(arm.nominal_posture, float)
    ik.prog().AddQuadraticErrorCost(np.eye(7), nominal, q_wam)
    guess = plant.GetPositions(plant.CreateDefaultContext()).copy()
    guess[wam_start:wam_start + 7] = nominal
    ik.prog().SetInitialGuess(q, guess)
    result = Solve(ik.prog())
    if not result.is_success():
        raise ValueError(
            f"arm.wait_position = {target.tolist()} m is not reachable with a level palm "
            f"(inverse kinematics: {result.get_solution_result()})")
    return result.GetSolution(q)[wam_start:wam_start + 7]


def _joint_limits(plant: MultibodyPlant, wam, scenario: SoftCatchScenario) -> JointLimits:
    margin = scenario.arm.position_limit_margin
    joints = [plant.GetJointByName(f"wam_joint{i}", wam) for i in range(1, 8)]
    low = np.array([j.position_lower_limits()[0] for j in joints]) + margin
    high = np.array([j.position_upper_limits()[0] for j in joints]) - margin
    return JointLimits(position_min=low, position_max=high,
                       velocity_max=np.asarray(scenario.arm.velocity_limits, float),
                       acceleration_max=np.asarray(scenario.arm.acceleration_limits, float))


def _integrator(kinematics, limits, scenario) -> JointReferenceIntegrator:
    ik = scenario.ik
    return JointReferenceIntegrator(
        kinematics=kinematics, limits=limits, nominal_posture=scenario.arm.nominal_posture,
        position_kp=ik.position_kp, position_kd=ik.position_kd, rotation_kp=ik.rotation_kp,
        rotation_kd=ik.rotation_kd, damping=ik.damping, posture_kp=ik.posture_kp,
        posture_kd=ik.posture_kd)


def build_soft_catch_station(*, scenario: SoftCatchScenario, meshcat: Meshcat | None = None,
                             loggers: bool = True) -> SoftCatchStation:
    """Build the soft-catch diagram from ``scenario`` (see the module docstring)."""
    scenario.validate()
    tune_allocator()
    builder = DiagramBuilder()

    # 1. Plant and scene graph.
    plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
    parser = make_parser(plant)
    (wam,) = parser.AddModelsFromUrl(WAM_URL)
    (palm,) = parser.AddModelsFromUrl(PALM_URL)
    (ball,) = parser.AddModelsFromUrl(BALL_URL)
    models = SoftCatchModels(wam=wam, palm=palm, ball=ball)
    shoulder = np.array([0.0, 0.0, scenario.shoulder_height])
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("wam_base", wam),
                     RigidTransform(shoulder))
    plant.WeldFrames(plant.GetFrameByName("tool_mount", wam),
                     plant.GetFrameByName("palm_mount", palm), RigidTransform())
    plant.Finalize()
    exclude_collisions_within(plant, scene_graph, (wam, palm))

    # 2. Waiting configuration.
    R_level = level_rotation(0.0)
    q0 = _waiting_configuration(plant, models, scenario, R_level)
    plant.SetDefaultPositions(wam, q0)
    ball_body = plant.GetBodyByName("ball", ball)

    # 3. The thrower.
    thrower = builder.AddNamedSystem("thrower", Thrower(
        scenario=scenario, ball_index=int(ball_body.index()),
        ball_mass=ball_body.default_mass(), gravity=plant.gravity_field().gravity_vector()))
    plant.SetDefaultFloatingBaseBodyPose(ball_body, RigidTransform(thrower.hold_position))
    builder.Connect(plant.get_body_poses_output_port(), thrower.poses_input)
    builder.Connect(plant.get_body_spatial_velocities_output_port(), thrower.velocities_input)
    builder.Connect(thrower.GetOutputPort("force"), plant.get_applied_spatial_force_input_port())

    # 5a. Control plant, kinematics and the WAM controller (reference from input ports).
    probe = plant.CreateDefaultContext()
    tool_mount = plant.GetFrameByName("tool_mount", wam)
    control_plant = make_control_plant(
        plane_height=scenario.shoulder_height,
        gripper_inertia=plant.CalcSpatialInertia(probe, tool_mount,
                                                 plant.GetBodyIndices(palm)),
        gravity=plant.gravity_field().gravity_vector())
    surface = plant.GetFrameByName("palm_surface", palm)
    X_SE = RigidTransform([0.0, 0.0, BALL_RADIUS])
    # E in the flange frame G (= palm_mount, welded to tool_mount).
    X_PG = plant.GetFrameByName("palm_mount", palm).GetFixedPoseInBodyFrame()
    X_GE = X_PG.inverse() @ surface.GetFixedPoseInBodyFrame() @ X_SE
    control_tool = control_plant.GetFrameByName("tool_mount")
    limits = _joint_limits(plant, wam, scenario)
    effort = np.array([plant.get_joint_actuator(i).effort_limit()
                       for i in plant.GetJointActuatorIndices(wam)])
    controller = add_wam_controller(builder, control_plant=control_plant,
                                    config=scenario.controller, effort_limits=effort, q0=q0,
                                    reference_input=True)
    builder.Connect(plant.get_state_output_port(wam),
                    controller.diagram.GetInputPort("wam_state"))
    builder.Connect(controller.diagram.GetOutputPort("torque"),
                    plant.get_actuation_input_port(wam))

    # 4. Motion capture and the CAF estimator of the ball.
    X_PS = surface.GetFixedPoseInBodyFrame()
    palm_body = plant.GetBodyByName("palm_board", palm)
    tracked = [TrackedBody("ball", int(ball_body.index()), RigidTransform()),
               TrackedBody("palm", int(palm_body.index()), X_PS)]
    sensor = add_motion_capture(builder, plant, tracked, scenario)
    estimator = builder.AddNamedSystem("caf_estimator", CafEstimator(
        body_names=["ball", "palm"], config=scenario.filter, estimated=["ball"]))
    builder.Connect(sensor.frames_output, estimator.frames_input)

    # 5b. Planner and joint-reference IK (each with its own kinematics context).
    def kinematics():
        return EndPointKinematics(plant=control_plant, frame=control_tool, X_FE=X_GE)

    planner_kinematics = kinematics()
    X_WE0 = planner_kinematics.pose(q0)
    wrist = planner_kinematics.frame_pose(q0, control_plant.GetFrameByName("wam_link6"))
    wrist_offset = wrist.translation() - X_WE0.translation()
    planner = builder.AddNamedSystem("soft_catch_planner", SoftCatchPlanner(
        scenario=scenario, kinematics=planner_kinematics,
        integrator=_integrator(kinematics(), limits, scenario),
        wait_position=X_WE0.translation(), level_rotation=R_level, wrist_offset=wrist_offset,
        shoulder=shoulder))
    ik = builder.AddNamedSystem("end_point_ik", EndPointIk(
        integrator=_integrator(kinematics(), limits, scenario), q0=q0,
        period=scenario.controller.period))
    builder.Connect(estimator.GetOutputPort("ball.estimate"), planner.ball_input)
    builder.Connect(plant.get_state_output_port(wam), planner.wam_state_input)
    builder.Connect(ik.GetOutputPort("reference"), planner.reference_input)
    builder.Connect(planner.plan_output, ik.plan_input)
    builder.Connect(ik.GetOutputPort("state_desired"),
                    controller.diagram.GetInputPort("state_desired"))
    builder.Connect(ik.GetOutputPort("acceleration_desired"),
                    controller.diagram.GetInputPort("acceleration_desired"))

    # 6. Loggers and Meshcat.
    sinks: dict[str, VectorLogSink] = {}
    if loggers:
        period = scenario.controller.period
        sinks["plant_state"] = LogVectorOutput(plant.get_state_output_port(), builder,
                                               scenario.plant_config.time_step)
        sinks["planner_status"] = LogVectorOutput(planner.GetOutputPort("status"), builder,
                                                  period)
        sinks["joint_reference"] = LogVectorOutput(ik.GetOutputPort("reference"), builder,
                                                   period)
        sinks["ball.estimate"] = LogVectorOutput(estimator.GetOutputPort("ball.estimate"),
                                                 builder, period)
        for key, sink in sinks.items():
            sink.set_name(f"logger:{key}")
    meshcat, visualizer = add_meshcat(builder, scene_graph, meshcat, scenario.visualization)

    builder.ExportOutput(plant.get_state_output_port(wam), "wam.state_measured")
    builder.ExportOutput(ik.GetOutputPort("state_desired"), "wam.state_desired")
    builder.ExportOutput(controller.diagram.GetOutputPort("torque"), "wam.torque_commanded")
    builder.ExportOutput(estimator.GetOutputPort("ball.pose_estimated"), "ball.pose_estimated")
    builder.ExportOutput(planner.GetOutputPort("status"), "planner.status")
    builder.ExportOutput(plant.get_state_output_port(), "plant.state")
    diagram = builder.Build()
    diagram.set_name("soft_catch_station")
    return SoftCatchStation(
        scenario=scenario, diagram=diagram, plant=plant, scene_graph=scene_graph,
        models=models, controller=controller, thrower=thrower, sensor=sensor,
        estimator=estimator, planner=planner, ik=ik, loggers=sinks, meshcat=meshcat,
        visualizer=visualizer, initial_wam_positions=q0, X_SE=X_SE)


# --- measuring a run ------------------------------------------------------------------

@dataclasses.dataclass
class SoftCatchResult:
    """The measured soft catch of one run (simulation truth unless said otherwise)."""

    success: bool
    reason: str
    # The planner's decisions (from the CAF estimate) [s].
    release_time: float
    detect_time: float
    commit_time: float
    planned_contact_time: float
    failure_time: float
    replans: int
    rollouts: int
    refusals: dict
    # First contact of the ball with the board [s] (NaN without one).
    contact_time: float
    # At the first contact: the ball's speed (world) [m/s], the relative speed of the
    # ball vs the palm material point under it [m/s], its normal and tangential parts,
    # and relative / ball speed [-].
    ball_speed_at_contact: float
    relative_speed_at_contact: float
    relative_normal_speed_at_contact: float
    relative_tangential_speed_at_contact: float
    relative_speed_fraction: float
    # Matching at the first contact: end-point (ball centre on the palm centre) vs ball
    # centre, position [m] and velocity [m/s] (vectors, world) and their norms.
    position_error_at_contact: np.ndarray
    velocity_error_at_contact: np.ndarray
    # The catch point the planner committed to vs the ball centre at the first contact
    # [m], and the end-point tracking error (reference vs actual) up to the contact [m].
    planned_vs_actual_catch_point: float
    max_tracking_error: float
    # Largest gap between the ball and the board after the first contact [m] and how
    # many times contact was lost for more than 1 mm.
    max_bounce_height: float
    separations: int
    # At the end: in-plane distance of the ball from the palm centre [m], gap [m],
    # relative speed [m/s].
    final_offset: float
    final_gap: float
    final_relative_speed: float
    # Largest palm tilt [deg] and the first joint-limit violation of the reference.
    max_tilt_deg: float
    joint_limit_violation: str
    # Time series for the figure.
    series: dict = dataclasses.field(repr=False, default_factory=dict)
    sim_time: float = 0.0
    wall_time: float = 0.0

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.sim_time / self.wall_time if self.wall_time > 0 else math.inf

    def summary(self) -> dict:
        """JSON-ready numbers (no time series)."""
        out = {}
        for field in dataclasses.fields(self):
            if field.name == "series":
                continue
            value = getattr(self, field.name)
            if isinstance(value, np.ndarray):
                value = [float(x) for x in value]
            elif isinstance(value, (float, np.floating)):
                value = float(value) if math.isfinite(value) else None
            out[field.name] = value
        out["realtime_factor"] = self.realtime_factor
        out["position_error_at_contact_norm"] = _norm_or_none(self.position_error_at_contact)
        out["velocity_error_at_contact_norm"] = _norm_or_none(self.velocity_error_at_contact)
        return out


def _norm_or_none(x) -> float | None:
    value = float(np.linalg.norm(x))
    return value if math.isfinite(value) else None


def _truth_series(station: SoftCatchStation, log) -> dict:
    """Ball and palm kinematics at every logged plant step (simulation truth)."""
    plant = station.plant
    context = plant.CreateDefaultContext()
    ball = station.ball_body
    surface = station.palm_surface
    palm_body = plant.GetBodyByName("palm_board", station.models.palm)
    t = log.sample_times()
    data = log.data()
    n = len(t)
    out = {k: np.zeros((n, 3)) for k in ("ball_p", "ball_v", "surface_p", "normal",
                                        "end_p", "end_v", "palm_point_v", "tilt")}
    for k in range(n):
        plant.SetPositionsAndVelocities(context, data[:, k])
        X_WS = surface.CalcPoseInWorld(context)
        X_WB = ball.EvalPoseInWorld(context)
        V_ball = ball.EvalSpatialVelocityInWorld(context)
        V_palm = palm_body.EvalSpatialVelocityInWorld(context)
        p_palm = palm_body.EvalPoseInWorld(context).translation()
        n_W = X_WS.rotation().col(2)
        p_ball = X_WB.translation()
        p_end = X_WS.translation() + BALL_RADIUS * n_W
        w = V_palm.rotational()
        v0 = V_palm.translational()
        contact_point = p_ball - BALL_RADIUS * n_W
        out["ball_p"][k] = p_ball
        out["ball_v"][k] = V_ball.translational()
        out["surface_p"][k] = X_WS.translation()
        out["normal"][k] = n_W
        out["end_p"][k] = p_end
        out["end_v"][k] = v0 + np.cross(w, p_end - p_palm)
        out["palm_point_v"][k] = v0 + np.cross(w, contact_point - p_palm)
        out["tilt"][k] = np.degrees([math.atan2(n_W[1], n_W[2]), math.atan2(n_W[0], n_W[2]),
                                     math.acos(min(1.0, n_W[2]))])
    out["t"] = t
    offset = out["ball_p"] - out["surface_p"]
    out["gap"] = np.einsum("ij,ij->i", offset, out["normal"]) - BALL_RADIUS
    in_plane = offset - out["gap"][:, None] * out["normal"] - BALL_RADIUS * out["normal"]
    out["in_plane"] = np.linalg.norm(in_plane, axis=1)
    return out


def _measure(station: SoftCatchStation, simulator: Simulator, wall: float) -> SoftCatchResult:
    scenario = station.scenario
    context = simulator.get_context()
    record = station.planner.record(context)
    violation = station.ik.violation(context)
    truth = _truth_series(station, station.loggers["plant_state"].FindLog(context))
    t = truth["t"]
    on_board = truth["in_plane"] <= 0.5 * 0.3048 + BALL_RADIUS
    # In contact: the ball pressed into the board's top face (not fallen past its plane).
    touching = (truth["gap"] < 0.0) & (truth["gap"] > -BALL_RADIUS) & on_board & \
        (t > scenario.throw.release_time)
    nan3 = np.full(3, np.nan)
    first = int(np.argmax(touching)) if np.any(touching) else None
    if first is not None:
        rel = truth["ball_v"][first] - truth["palm_point_v"][first]
        normal = truth["normal"][first]
        rel_n = float(rel @ normal)
        rel_t = float(np.linalg.norm(rel - rel_n * normal))
        ball_speed = float(np.linalg.norm(truth["ball_v"][first]))
        pos_err = truth["ball_p"][first] - truth["end_p"][first]
        vel_err = truth["ball_v"][first] - truth["end_v"][first]
        after = slice(first, None)
        gaps = np.where(on_board[after], truth["gap"][after], np.inf)
        bounce = float(np.max(np.where(np.isfinite(gaps), gaps, -np.inf)))
        lifted = gaps > 1e-3
        separations = int(np.count_nonzero(lifted[1:] & ~lifted[:-1]))
        contact_time = float(t[first])
        planned_point = record.committed_catch.position(record.committed_catch.contact_time) \
            if record.committed_catch is not None else nan3
        planned_vs_actual = float(np.linalg.norm(planned_point - truth["ball_p"][first]))
    else:
        rel_n = rel_t = ball_speed = bounce = contact_time = planned_vs_actual = math.nan
        rel = pos_err = vel_err = nan3
        separations = 0
    reference = station.loggers["joint_reference"].FindLog(context)
    tracking = _tracking_error(station, reference, truth, until=contact_time)
    rel_speed = float(np.linalg.norm(rel))
    ball_rel_final = truth["ball_v"][-1] - truth["palm_point_v"][-1]
    final_offset = float(truth["in_plane"][-1])
    final_gap = float(truth["gap"][-1])
    final_rel_speed = float(np.linalg.norm(ball_rel_final))
    s = scenario.success
    reasons = []
    if record.failure:
        reasons.append(f"the planner failed at t = {record.failure_time:.3f} s: "
                       f"{record.failure}")
    if violation is not None:
        reasons.append(f"the joint reference broke a limit: {violation.reason}")
    if first is None:
        reasons.append("the ball never touched the palm")
    if not -0.5 * BALL_RADIUS <= final_gap <= s.max_gap or not on_board[-1]:
        reasons.append(f"at the end the ball is not on the palm: gap {final_gap:.4f} m, "
                       f"{final_offset:.4f} m from the centre, breaks "
                       f"'{-0.5 * BALL_RADIUS:.4g} <= gap <= {s.max_gap:g} m' on the board")
    elif not final_offset <= s.centre_radius:
        reasons.append(f"at the end the ball is {final_offset:.4f} m from the palm centre, "
                       f"breaks '<= {s.centre_radius:g} m'")
    elif not final_rel_speed <= s.max_relative_speed:
        reasons.append(f"at the end the ball moves at {final_rel_speed:.4f} m/s on the palm, "
                       f"breaks '<= {s.max_relative_speed:g} m/s'")
    status_log = station.loggers["planner_status"].FindLog(context)
    status = status_log.data()
    tilt = status[PLANNER_STATUS["tilt"]]
    max_tilt = float(np.degrees(np.nanmax(np.linalg.norm(tilt, axis=0)))) \
        if np.any(np.isfinite(tilt)) else 0.0
    estimate_log = station.loggers["ball.estimate"].FindLog(context)
    series = dict(truth)
    series.update({
        "status_t": status_log.sample_times(), "status": status,
        "estimate_t": estimate_log.sample_times(), "estimate": estimate_log.data(),
        "reference_t": reference.sample_times(), "reference_end_p": tracking["reference_p"],
    })
    return SoftCatchResult(
        success=not reasons, reason="; ".join(reasons) or "caught",
        release_time=scenario.throw.release_time, detect_time=record.t_detect,
        commit_time=record.t_commit, planned_contact_time=record.t_contact,
        failure_time=record.failure_time, replans=record.replans, rollouts=record.rollouts,
        refusals=dict(record.refusals), contact_time=contact_time,
        ball_speed_at_contact=ball_speed, relative_speed_at_contact=rel_speed,
        relative_normal_speed_at_contact=rel_n, relative_tangential_speed_at_contact=rel_t,
        relative_speed_fraction=rel_speed / ball_speed if ball_speed else math.nan,
        position_error_at_contact=pos_err, velocity_error_at_contact=vel_err,
        planned_vs_actual_catch_point=planned_vs_actual,
        max_tracking_error=tracking["max_error"], max_bounce_height=bounce,
        separations=separations, final_offset=final_offset, final_gap=final_gap,
        final_relative_speed=final_rel_speed, max_tilt_deg=max_tilt,
        joint_limit_violation=violation.reason if violation is not None else "",
        series=series, sim_time=float(context.get_time()), wall_time=wall)


def _tracking_error(station: SoftCatchStation, reference_log, truth, *, until: float) -> dict:
    """End-point of the joint reference vs the actual end-point, before ``until``."""
    kinematics = station.planner._kin
    times = reference_log.sample_times()
    data = reference_log.data()
    reference_p = np.array([kinematics.pose(data[:7, k]).translation()
                            for k in range(len(times))])
    t_true = truth["t"]
    actual = np.column_stack([np.interp(times, t_true, truth["end_p"][:, i])
                              for i in range(3)])
    mask = times <= until if math.isfinite(until) else np.ones(len(times), bool)
    # The reference at tick k is for time t_k (held by the controller from then on).
    error = np.linalg.norm(reference_p - actual, axis=1)
    return {"reference_p": reference_p,
            "max_error": float(np.max(error[mask])) if np.any(mask) else math.nan}


def run_soft_catch(*, scenario: SoftCatchScenario, meshcat: Meshcat | None = None,
                   replay_html: str | Path | None = None,
                   realtime_rate: float = 0.0) -> SoftCatchResult:
    """Build, simulate ``scenario.simulation_duration`` and measure one soft catch.

    With ``replay_html`` (or ``scenario.visualization.replay_html``) the Meshcat
    recording is written there as a self-contained HTML file (atomically), its camera on
    the catch (:func:`frame_catch_camera`). ``realtime_rate`` > 0 paces the simulation
    (for watching it live); 0 runs it as fast as it can.
    """
    check_positive("realtime_rate", realtime_rate, allow_zero=True)
    replay = replay_html or scenario.visualization.replay_html or None
    if replay and meshcat is None:
        meshcat = Meshcat()
    station = build_soft_catch_station(scenario=scenario, meshcat=meshcat)
    return simulate_soft_catch(station, replay_html=replay, realtime_rate=realtime_rate)


def simulate_soft_catch(station: SoftCatchStation, *, replay_html: str | Path | None = None,
                        realtime_rate: float = 0.0) -> SoftCatchResult:
    """Simulate a built station for ``station.scenario.simulation_duration`` from its
    initial state and measure the catch; with a visualizer, record the run, point the
    camera at the catch (:func:`frame_catch_camera`) and write ``replay_html`` if given."""
    check_positive("realtime_rate", realtime_rate, allow_zero=True)
    if station.visualizer is not None:
        station.visualizer.StartRecording()
    simulator = station.create_simulator()
    simulator.set_target_realtime_rate(realtime_rate)
    started = time.perf_counter()
    simulator.AdvanceTo(station.scenario.simulation_duration)
    wall = time.perf_counter() - started
    result = _measure(station, simulator, wall)
    if station.visualizer is not None:
        station.visualizer.StopRecording()
        station.visualizer.PublishRecording()
        frame_catch_camera(station.meshcat, result)
        if replay_html:
            write_replay(station.meshcat, replay_html)
    return result


def frame_catch_camera(meshcat: Meshcat, result: SoftCatchResult
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Point the Meshcat camera at the catch: the ball and the palm centre (simulation
    truth in ``result.series``) from ``REPLAY_LEAD_TIME`` before the first contact to the
    end of the run, or over the whole run without a contact. Returns (camera, target)
    [m]; call it before ``write_replay``."""
    s = result.series
    keep = s["t"] >= result.contact_time - REPLAY_LEAD_TIME \
        if math.isfinite(result.contact_time) else np.ones(len(s["t"]), bool)
    points = np.vstack([s["ball_p"][keep], s["surface_p"][keep]])
    return frame_camera(meshcat, points, pad=REPLAY_PAD)
