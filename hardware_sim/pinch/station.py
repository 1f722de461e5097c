"""The simulated ERIN pinch station: one factory, :func:`build_station` (ch. 3, Sec. 4.7).

The diagram, built as a straight line of configuration steps from a
:class:`~hardware_sim.pinch.scenario.Scenario`:

1. ``MultibodyPlant`` + ``SceneGraph`` from ``scenario.plant_config``; the WAM, the pinch
   gripper and the laminar object (``hardware_sim.common.models``); pad contact properties and
   friction from ``scenario.contact``; the robot's self-collisions filtered out.
2. The initial state: the arm at rest at ``scenario.initial.hand`` (3R inverse
   kinematics, joints 2, 3, 5, 7 at the planar configuration) and the object between the
   pads at ``scenario.initial.grasp`` (r_f^B), both checked (reach, joint limits, pad on
   the plate, gamma <= gamma_max of Eq. B.12).
3. The WAM joint controller at 500 Hz (``hardware_sim.common.controller``) with its control
   model (the plant without the object).
4. The motion capture (360 Hz frames, delays of Sec. 3.2.1, marker noise) and the CAF
   estimator at 500 Hz (``hardware_sim.common.vision``) for the object and the hand.
5. Simulation-only ground truth ("cheat" ports), loggers, Meshcat.

Exported ports, named ``<model>.<signal>``; the joint reference is set with
``station.controller.set_reference(trajectory)`` (a 7-row ``PiecewisePolynomial``):

==============================  ==========================================================
``wam.state_measured``           q, v of joints 1-7 (the encoders) [rad, rad/s] (14)
``wam.state_desired``            q_d, v_d at the last control tick (14)
``wam.torque_commanded``         joint torques held until the next tick [N m] (7)
``object.pose_estimated``        CAF estimate [x, y, z, roll, pitch, yaw] [m, rad] (6)
``object.pose_measured``         newest raw motion-capture sample received (6)
``object.estimate``              estimator state, see ``vision.ESTIMATE_LAYOUT`` (19)
``object.stale``                 1 when no sample for ``filter.max_age`` (1)
``hand.*``                       the same four for the finger contact frame (pad centre),
                                 with ``filter.estimate_hand``
``mocap.frames_captured``        camera frames (``vision.MocapFrame``, stamped with their
                                 arrival time) captured since the last control tick
``object.pose_true``             CHEAT (simulation only): true object pose (6)
``hand.pose_true``               CHEAT (simulation only): true pad-centre pose (6)
``grasp.r_f_B_true``             CHEAT (simulation only): true r_f^B [m, m, rad] (3)
``plant.state``                  CHEAT (simulation only): the whole plant state
``plant.contact_results``        CHEAT (simulation only): contact forces and patches
``plant.body_poses``             CHEAT (simulation only): every body's pose
``query_object``                 SceneGraph query object (for visualisers)
==============================  ==========================================================
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    Meshcat,
    MeshcatVisualizer,
    ProximityProperties,
    RoleAssign,
    SceneGraph,
)
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import (
    LogVectorOutput,
    TrajectorySource,
    VectorLogSink,
)
from pydrake.trajectories import PiecewisePolynomial

from drake_slide.params import ArmLimits, PinchGraspParams
from drake_slide.pinch import gamma_max
from drake_slide.planar_dynamics import relative_pose_body
from drake_slide.units import rot2, wrap_angle
from hardware_sim.common.controller import WamController, add_wam_controller, make_control_plant
from hardware_sim.common.meshcat import add_meshcat, frame_trajectories, write_replay
from hardware_sim.common.models import planar_wam_positions
from hardware_sim.common.runtime import tune_allocator
from hardware_sim.common.simulator import create_simulator, exclude_collisions_within
from hardware_sim.common.vision import (
    CafEstimator,
    MotionCaptureSensor,
    TrackedBody,
    add_motion_capture,
    pose6,
)
from hardware_sim.pinch import model_sources
from hardware_sim.pinch.models import StationModels, add_station_models, exact_arm3r
from hardware_sim.pinch.scenario import Scenario
from hardware_sim.pinch.slide_feedback import SlideFeedback

__all__ = [
    "REPLAY_PAD",
    "Station",
    "build_bare_plant",
    "build_station",
    "check_grasp_placement",
    "initial_wam_positions",
    "object_pose_in_grasp",
    "planar_pose",
    "run",
]

TRACKED = ("object", "hand")
# Radius [m] round the pad centre, the gripper's mount and the object's centre that the
# replay camera keeps in view: about half the plate's diagonal (0.12 m x 0.09 m, Table 4.2).
REPLAY_PAD = 0.08


def planar_pose(X: RigidTransform) -> np.ndarray:
    """[x, y, yaw] of a pose in the world plane [m, m, rad]."""
    p = X.translation()
    return np.array([p[0], p[1], RollPitchYaw(X.rotation()).yaw_angle()])


def check_grasp_placement(r_f_B, *, params: PinchGraspParams | None = None,
                          name: str = "initial.grasp") -> None:
    """Raise ``ValueError`` unless the pads can hold the object at r_f^B (Eq. B.12).

    The pad centre must lie on the plate, and its distance gamma from the CM must not
    exceed gamma_max, beyond which finger 2's pressure would turn negative and the
    object would fall (App. B.1).
    """
    params = PinchGraspParams() if params is None else params
    r = np.asarray(r_f_B, dtype=float)
    half = 0.5 * np.asarray(params.object_size, float)
    for axis, value, limit in (("x", r[0], half[0]), ("y", r[1], half[1])):
        if abs(value) > limit:
            raise ValueError(
                f"{name}.{axis} = {value:.6g} m breaks '|{axis}| <= {limit:g} m' (the pad "
                "centre must lie on the 0.12 m x 0.09 m plate)"
            )
    gamma = math.hypot(r[0], r[1])
    g_max = gamma_max(params)
    if gamma > g_max:
        raise ValueError(
            f"{name} = ({r[0]:.6g} m, {r[1]:.6g} m) has gamma = {gamma:.6g} m, which breaks "
            f"'gamma <= gamma_max = {g_max:.6g} m' (Eq. B.12): finger 2 would lose contact "
            "and the object would fall out of the grasp"
        )


def initial_wam_positions(scenario: Scenario, *, limits: ArmLimits | None = None) -> np.ndarray:
    """The 7 WAM joint angles that put the hand at ``scenario.initial.hand`` [rad].

    Raises ``ValueError`` when the pose is out of reach or needs a joint beyond its limit.
    """
    limits = ArmLimits() if limits is None else limits
    arm = exact_arm3r(elbow=scenario.initial.elbow, limits=limits)
    pose = scenario.initial.hand.pose
    try:
        q146 = arm.inverse_kinematics(pose, continuous=False)
    except ValueError as err:
        raise ValueError(f"initial.hand = {scenario.initial.hand} is unreachable: {err}") \
            from err
    margin = arm.workspace_margin(pose)
    if np.any(margin < 0):
        raise ValueError(
            f"initial.hand = {scenario.initial.hand} breaks the workspace limit: the elbow "
            f"angle is within {math.degrees(arm.min_elbow_angle):.3g} deg of stretched"
        )
    for i, joint in enumerate((1, 4, 6)):
        low, high = limits.position_min[i], limits.position_max[i]
        if not low <= q146[i] <= high:
            raise ValueError(
                f"initial.hand = {scenario.initial.hand} needs WAM joint {joint} = "
                f"{q146[i]:.4f} rad, which breaks '{low:g} <= q{joint} <= {high:g} rad'"
            )
    return planar_wam_positions(q146)


def object_pose_in_grasp(X_WF: RigidTransform, r_f_B) -> RigidTransform:
    """World pose of the object with the finger frame F at ``X_WF`` and r_f^B given.

    Inverse of Eq. (4.18): theta_o = theta_f - theta_r, p_o = p_f - R(theta_o) [x_r, y_r];
    the plate lies flat on the bottom pad (its mid-plane half a thickness above it).
    """
    r = np.asarray(r_f_B, dtype=float)
    q_f = planar_pose(X_WF)
    theta_o = q_f[2] - r[2]
    p_o = q_f[:2] - rot2(theta_o) @ r[:2]
    z = X_WF.translation()[2] + model_sources.PLATE_THICKNESS / 2
    return RigidTransform(RollPitchYaw(0.0, 0.0, theta_o), [p_o[0], p_o[1], z])


def _apply_contact_config(plant: MultibodyPlant, scene_graph: SceneGraph,
                          models: StationModels, scenario: Scenario) -> None:
    """Set pad compliance, mesh resolution, dissipation and the friction of the physics."""
    contact = scenario.contact
    friction = CoulombFriction(contact.friction, contact.friction)
    inspector = scene_graph.model_inspector()
    bodies = [plant.get_body(i) for i in plant.GetBodyIndices(models.gripper)]
    bodies.append(plant.GetBodyByName("object", models.object))
    for body in bodies:
        for geometry in plant.GetCollisionGeometriesForBody(body):
            props = ProximityProperties(inspector.GetProximityProperties(geometry))
            if not props.HasProperty("hydroelastic", "compliance_type"):
                continue
            props.UpdateProperty("material", "coulomb_friction", friction)
            if props.HasProperty("hydroelastic", "hydroelastic_modulus"):  # compliant pads
                props.UpdateProperty("hydroelastic", "hydroelastic_modulus",
                                     contact.pad_hydroelastic_modulus)
                props.UpdateProperty("hydroelastic", "resolution_hint",
                                     contact.pad_resolution_hint)
                props.UpdateProperty("material", "hunt_crossley_dissipation",
                                     contact.pad_hunt_crossley_dissipation)
            scene_graph.AssignRole(plant.get_source_id(), geometry, props, RoleAssign.kReplace)


class GroundTruth(LeafSystem):
    """Simulation-only ("cheat") true poses of the object and the hand, and true r_f^B."""

    def __init__(self, *, object_index: int, hand_index: int, X_HF: RigidTransform):
        super().__init__()
        self._object = object_index
        self._hand = hand_index
        self._X_HF = X_HF
        self.body_poses_input = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareVectorOutputPort("object.pose_true", 6, self._object_pose)
        self.DeclareVectorOutputPort("hand.pose_true", 6, self._hand_pose)
        self.DeclareVectorOutputPort("grasp.r_f_B_true", 3, self._r_f_B)

    def _poses(self, context):
        poses = self.body_poses_input.Eval(context)
        return poses[self._object], poses[self._hand] @ self._X_HF

    def _object_pose(self, context, output):
        output.SetFromVector(pose6(self._poses(context)[0]))

    def _hand_pose(self, context, output):
        output.SetFromVector(pose6(self._poses(context)[1]))

    def _r_f_B(self, context, output):
        X_WB, X_WF = self._poses(context)
        r = relative_pose_body(planar_pose(X_WB), planar_pose(X_WF))
        r[2] = wrap_angle(r[2])
        output.SetFromVector(r)


@dataclasses.dataclass
class Station:
    """A built station: the diagram and handles on its parts."""

    scenario: Scenario
    diagram: Diagram
    plant: MultibodyPlant
    scene_graph: SceneGraph
    models: StationModels
    # The joint controller (its control_plant: the WAM and the gripper, no object); track
    # a joint trajectory with ``station.controller.set_reference(trajectory)``.
    controller: WamController
    sensor: MotionCaptureSensor
    estimator: CafEstimator
    ground_truth: GroundTruth
    # "plant_state" and "wam_torque" (every plant step), "wam_desired" and
    # "<body>.estimate" (every control tick).
    loggers: dict[str, VectorLogSink]
    meshcat: Meshcat | None
    visualizer: MeshcatVisualizer | None
    # Initial arm configuration (7) [rad] and initial object pose.
    initial_wam_positions: np.ndarray
    initial_object_pose: RigidTransform
    # The slide feedback (the controller's reference) when scenario.feedback.enabled,
    # else None; load a plan with ``feedback.set_plan(...)``.
    feedback: SlideFeedback | None = None

    @property
    def hand_frame(self):
        """The finger contact frame (bottom pad face centre) ``pad_center``."""
        return self.plant.GetFrameByName("pad_center", self.models.gripper)

    @property
    def object_body(self):
        return self.plant.GetBodyByName("object", self.models.object)

    def plant_context(self, root_context):
        return self.plant.GetMyContextFromRoot(root_context)

    def hand_pose(self, root_context) -> np.ndarray:
        """True planar pose [x, y, theta] of the finger contact frame [m, m, rad]."""
        return planar_pose(self.hand_frame.CalcPoseInWorld(self.plant_context(root_context)))

    def object_pose(self, root_context) -> RigidTransform:
        """True pose of the object."""
        return self.object_body.EvalPoseInWorld(self.plant_context(root_context))

    def frame_replay_camera(self, root_context) -> tuple[np.ndarray, np.ndarray]:
        """Point the Meshcat camera at the gripper and the plate: at every position the
        pad centre, the gripper's mount and the object took in the run so far (from the
        ``plant_state`` log; the current state without loggers). Call it before
        ``write_replay``. Returns (camera, target) [m]."""
        if self.meshcat is None:
            raise ValueError("meshcat: the station has no Meshcat (set visualization.meshcat "
                             "or visualization.replay_html, or pass meshcat=)")
        states = self.plant.GetPositions(self.plant_context(root_context))[:, None]
        if "plant_state" in self.loggers:
            logged = self.loggers["plant_state"].FindLog(root_context).data()
            states = logged if logged.shape[1] else states
        gripper_base = self.plant.GetBodyByName("gripper_base", self.models.gripper)
        return frame_trajectories(self.meshcat, self.plant, states,
                                  [self.hand_frame, gripper_base, self.object_body],
                                  pad=REPLAY_PAD)

    def create_simulator(self) -> Simulator:
        """A simulator on a fresh default context (the scenario's initial state)."""
        return create_simulator(self.diagram, self.controller)


def _add_plant(builder: DiagramBuilder, scenario: Scenario):
    """Steps 1-2: plant, scene graph, models, contact, filters and the initial state."""
    plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
    models = add_station_models(plant, plane_height=scenario.plane_height)
    _apply_contact_config(plant, scene_graph, models, scenario)
    plant.Finalize()
    exclude_collisions_within(plant, scene_graph, (models.wam, models.gripper))
    check_grasp_placement(scenario.initial.grasp.r_f_B)
    q0 = initial_wam_positions(scenario)
    plant.SetDefaultPositions(models.wam, q0)
    probe = plant.CreateDefaultContext()
    X_WF = plant.GetFrameByName("pad_center", models.gripper).CalcPoseInWorld(probe)
    X_WB = object_pose_in_grasp(X_WF, scenario.initial.grasp.r_f_B)
    plant.SetDefaultFloatingBaseBodyPose(plant.GetBodyByName("object", models.object), X_WB)
    return plant, scene_graph, models, q0, X_WB


def build_bare_plant(*, scenario: Scenario, replay_torque: PiecewisePolynomial | None = None
                     ) -> tuple[Diagram, MultibodyPlant, StationModels]:
    """Only steps 1-2 of :func:`build_station`: the plant and scene graph, no controller,
    sensor, filter or loggers (the benchmarks' same-run baseline).

    With ``replay_torque`` (7 rows) the WAM's actuation comes from that trajectory (a
    C++ ``TrajectorySource``); otherwise the caller fixes the actuation input.
    """
    scenario.validate()
    tune_allocator()
    builder = DiagramBuilder()
    plant, _, models, _, _ = _add_plant(builder, scenario)
    if replay_torque is not None:
        source = builder.AddNamedSystem("torque_replay", TrajectorySource(replay_torque))
        builder.Connect(source.get_output_port(), plant.get_actuation_input_port(models.wam))
    diagram = builder.Build()
    diagram.set_name("bare_plant")
    return diagram, plant, models


def build_station(*, scenario: Scenario, meshcat: Meshcat | None = None,
                  loggers: bool = True) -> Station:
    """Build the pinch station diagram from ``scenario`` (see the module docstring).

    ``meshcat`` is used when given; otherwise one is created when
    ``scenario.visualization`` asks for a live view or a replay. ``loggers=False`` leaves
    the loggers out (for benchmarks).
    """
    scenario.validate()
    tune_allocator()
    builder = DiagramBuilder()
    plant, scene_graph, models, q0, X_WB = _add_plant(builder, scenario)
    object_body = plant.GetBodyByName("object", models.object)

    # 3. Controller and its control model (gripper lumped, no object).
    probe = plant.CreateDefaultContext()
    gripper_bodies = plant.GetBodyIndices(models.gripper)
    gripper_frame = plant.GetFrameByName("gripper_base", models.gripper)
    control_plant = make_control_plant(
        plane_height=scenario.plane_height,
        gripper_inertia=plant.CalcSpatialInertia(probe, gripper_frame, gripper_bodies),
        gravity=plant.gravity_field().gravity_vector())
    effort = np.array([plant.get_joint_actuator(i).effort_limit()
                       for i in plant.GetJointActuatorIndices(models.wam)])
    feedback_on = scenario.feedback.enabled
    controller = add_wam_controller(builder, control_plant=control_plant,
                                    config=scenario.controller, effort_limits=effort, q0=q0,
                                    reference_input=feedback_on)
    builder.Connect(plant.get_state_output_port(models.wam),
                    controller.diagram.GetInputPort("wam_state"))
    builder.Connect(controller.diagram.GetOutputPort("torque"),
                    plant.get_actuation_input_port(models.wam))

    # 4. Motion capture and CAF estimator.
    gripper_base = plant.GetBodyByName("gripper_base", models.gripper)
    X_HF = plant.GetFrameByName("pad_center", models.gripper).GetFixedPoseInBodyFrame()
    tracked = [
        TrackedBody("object", int(object_body.index()), RigidTransform()),
        TrackedBody("hand", int(gripper_base.index()), X_HF),
    ]
    sensor = add_motion_capture(builder, plant, tracked, scenario)
    estimated = list(TRACKED) if scenario.filter.estimate_hand else ["object"]
    estimator = builder.AddSystem(CafEstimator(body_names=list(TRACKED),
                                               config=scenario.filter, estimated=estimated))
    estimator.set_name("caf_estimator")
    builder.Connect(sensor.frames_output, estimator.frames_input)

    # 4b. Optional slide feedback (the controller's reference, hardware_sim.pinch.slide_feedback).
    feedback = None
    if feedback_on:
        feedback = builder.AddNamedSystem("slide_feedback", SlideFeedback(
            arm=exact_arm3r(), config=scenario.feedback, period=scenario.controller.period,
            q0=q0))
        builder.Connect(plant.get_state_output_port(models.wam), feedback.wam_state_input)
        builder.Connect(estimator.GetOutputPort("object.estimate"), feedback.estimate_input)
        builder.Connect(feedback.GetOutputPort("state_desired"),
                        controller.diagram.GetInputPort("state_desired"))
        builder.Connect(feedback.GetOutputPort("acceleration_desired"),
                        controller.diagram.GetInputPort("acceleration_desired"))

    # 5. Ground truth, loggers, visualisation.
    truth = builder.AddSystem(GroundTruth(object_index=int(object_body.index()),
                                          hand_index=int(gripper_base.index()), X_HF=X_HF))
    truth.set_name("ground_truth")
    builder.Connect(plant.get_body_poses_output_port(), truth.body_poses_input)
    sinks: dict[str, VectorLogSink] = {}
    if loggers:
        dt = scenario.plant_config.time_step
        sinks["plant_state"] = LogVectorOutput(plant.get_state_output_port(), builder, dt)
        sinks["wam_torque"] = LogVectorOutput(controller.diagram.GetOutputPort("torque"),
                                              builder, dt)
        sinks["wam_desired"] = LogVectorOutput(
            controller.diagram.GetOutputPort("state_desired"), builder,
            scenario.controller.period)
        for name in estimated:
            sinks[f"{name}.estimate"] = LogVectorOutput(
                estimator.GetOutputPort(f"{name}.estimate"), builder, scenario.filter.period)
        for key, sink in sinks.items():
            sink.set_name(f"logger:{key}")
    meshcat, visualizer = add_meshcat(builder, scene_graph, meshcat, scenario.visualization)

    # Exported ports, <model>.<signal>.
    builder.ExportOutput(plant.get_state_output_port(models.wam), "wam.state_measured")
    builder.ExportOutput(controller.diagram.GetOutputPort("state_desired"), "wam.state_desired")
    builder.ExportOutput(controller.diagram.GetOutputPort("torque"), "wam.torque_commanded")
    for name in estimated:
        for signal in ("pose_estimated", "pose_measured", "estimate", "stale"):
            builder.ExportOutput(estimator.GetOutputPort(f"{name}.{signal}"),
                                 f"{name}.{signal}")
    builder.ExportOutput(sensor.frames_output, "mocap.frames_captured")
    for port in ("object.pose_true", "hand.pose_true", "grasp.r_f_B_true"):
        builder.ExportOutput(truth.GetOutputPort(port), port)
    builder.ExportOutput(plant.get_state_output_port(), "plant.state")
    builder.ExportOutput(plant.get_contact_results_output_port(), "plant.contact_results")
    builder.ExportOutput(plant.get_body_poses_output_port(), "plant.body_poses")
    builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")

    diagram = builder.Build()
    diagram.set_name("pinch_station")
    return Station(
        scenario=scenario, diagram=diagram, plant=plant, scene_graph=scene_graph,
        models=models, controller=controller, sensor=sensor,
        estimator=estimator, ground_truth=truth, loggers=sinks, meshcat=meshcat,
        visualizer=visualizer, initial_wam_positions=q0, initial_object_pose=X_WB,
        feedback=feedback,
    )


def run(*, scenario: Scenario, meshcat: Meshcat | None = None) -> tuple[Station, Simulator]:
    """Build the station and simulate ``scenario.simulation_duration`` holding still.

    Writes the replay when ``scenario.visualization.replay_html`` is set. Returns the
    station and its simulator (at the final time).
    """
    station = build_station(scenario=scenario, meshcat=meshcat)
    if station.visualizer is not None:
        station.visualizer.StartRecording()
    simulator = station.create_simulator()
    simulator.AdvanceTo(scenario.simulation_duration)
    if station.visualizer is not None:
        station.visualizer.StopRecording()
        station.visualizer.PublishRecording()
        station.frame_replay_camera(simulator.get_context())
        if scenario.visualization.replay_html:
            write_replay(station.meshcat, scenario.visualization.replay_html)
    return station, simulator
