"""The chapter-5 spring station: the WAM carrying the Allegro hand, a table and the object.

:func:`build_spring_station` builds the diagram from a
:class:`~hardware_sim.spring.scenario.SpringScenario` as a straight line of steps:

1. ``MultibodyPlant`` + ``SceneGraph`` from ``scenario.plant_config``; the WAM
   (``hardware_sim.common.models``), the Allegro hand welded to its flange in place of
   the pinch gripper, the table and the extruded object (``hardware_sim.spring.models``);
   friction per contact pair from ``scenario.contact``; robot self-collisions and the
   parked fingertips filtered out.
2. The initial state: the object standing on the table at ``object_position``; the
   fingertip-sphere centres at ``initial_heights`` on its sides (each finger's joints by
   inverse kinematics on the controller's hand model, refused outside the joint limits);
   the hand where both spring forces are inside their cones
   (``planning.spring.fcmap.initial_hand_position`` with the *programmed* springs); the
   WAM joints by Drake's ``InverseKinematics`` for that constant-orientation hand pose.
3. The hand controller at 333 Hz (``hardware_sim.spring.controller``, Eq. 5.37) and,
   optionally, the physics' joint friction.
4. The WAM joint controller at 500 Hz (``hardware_sim.common.controller``) with its
   control model (the hand lumped into one body).
5. Motion capture at 360 Hz of the object and the hand frame H, and the CAF estimator
   for the object (``hardware_sim.common.vision``, as the pinch station).
6. Loggers, Meshcat.

Exported ports (``<model>.<signal>``):

==============================  ==========================================================
``wam.state_measured``           WAM q, v (encoders) (14)
``wam.state_desired``            WAM q_d, v_d (14)
``wam.torque_commanded``         WAM torques held until the next tick [N m] (7)
``hand.state_measured``          Allegro q, v (encoders) (32)
``hand.torque_commanded``        Allegro torques held until the next tick [N m] (16)
``hand.fingertips_H``            p_f1^H, p_f2^H from the encoders at the last tick [m] (6)
``object.pose_estimated``        CAF estimate [x, y, z, roll, pitch, yaw] (6)
``object.pose_measured``         newest raw motion-capture sample of the object (6)
``object.estimate``, ``object.stale``  as in the pinch station
``mocap.frames_captured``        camera frames (object, hand frame H)
``object.pose_true``             CHEAT (simulation only): true object pose (6)
``hand.pose_true``               CHEAT (simulation only): true pose of H (6)
``plant.state``                  CHEAT (simulation only): the whole plant state
``plant.contact_results``        CHEAT (simulation only): contact forces and patches
``plant.body_poses``             CHEAT (simulation only): every body's pose
``query_object``                 SceneGraph query object
==============================  ==========================================================

Hand paths: :meth:`SpringStation.joint_reference_for_hand_path` turns a hand
translation p_h(t) (in B, the thesis' plane) into the WAM joint reference: Drake's
inverse kinematics at knots every ``wam.knot_period`` (constant hand orientation, no
joint limits in the solve), each knot checked against the WAM's joint limits *before*
anything is simulated (a ``ValueError`` names the time, the joint and the limit), and a
cubic spline with continuous second derivatives through the knots.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    CollisionFilterDeclaration,
    GeometrySet,
    Meshcat,
    MeshcatVisualizer,
    ProximityProperties,
    RoleAssign,
    SceneGraph,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlant
from pydrake.multibody.tree import BodyIndex, ModelInstanceIndex
from pydrake.solvers import Solve
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Adder, LogVectorOutput, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial

from drake_slide.params import SpringGraspParams
from hardware_sim.common.controller import WamController, add_wam_controller, make_control_plant
from hardware_sim.common.meshcat import add_meshcat, frame_trajectories
from hardware_sim.common.models import WAM_URL, make_parser
from hardware_sim.common.runtime import tune_allocator
from hardware_sim.common.simulator import create_simulator
from hardware_sim.common.vision import (
    CafEstimator,
    MotionCaptureSensor,
    TrackedBody,
    add_motion_capture,
    pose6,
)
from hardware_sim.spring.controller import (
    HandKinematics,
    HandSpringController,
    JointFriction,
    make_hand_control_plant,
)
from hardware_sim.spring.models import (
    FINGER_FIRST_JOINT,
    FINGERTIP_RADIUS,
    HAND_URL,
    OBJECT_URL,
    TABLE_URL,
)
from hardware_sim.spring.scenario import SpringScenario
from planning.spring.fcmap import SpringRegraspConfig, initial_hand_position

__all__ = [
    "R_PALM_H",
    "R_WB",
    "R_WPALM",
    "SpringModels",
    "SpringStation",
    "build_spring_bare_plant",
    "build_spring_station",
    "combined_friction_inputs",
    "programmed_fingers",
    "run_spring_station",
]

# B in the world: x_B = +y_W, y_B = +z_W (up), z_B = +x_W (columns).
R_WB = RotationMatrix(np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]))
# The palm: fingers (z) along +x_W, palm side (x) down, y across = +y_W.
R_WPALM = RotationMatrix(np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]))
# H in the palm (H has B's orientation): R_PalmH = R_WPalm^T R_WB.
R_PALM_H = R_WPALM.inverse() @ R_WB
# hand_mount (z along the fingers) on the WAM's tool_mount G (x along the flange axis):
# mount x = G z, mount y = -G y, mount z = G x.
R_G_MOUNT = RotationMatrix(np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]))
TRACKED = ("object", "hand")


@dataclasses.dataclass(frozen=True)
class SpringModels:
    """Model instances of the spring-station plant."""

    wam: ModelInstanceIndex
    hand: ModelInstanceIndex
    table: ModelInstanceIndex
    object: ModelInstanceIndex


# Radius [m] round the palm and the object that the replay camera keeps in view (the
# object is ~0.1 m across, the fingertips reach ~0.1 m from the palm).
REPLAY_PAD = 0.12


def programmed_fingers(scenario: SpringScenario) -> SpringGraspParams:
    """The programmed springs as the planner's parameter set (mu: the simulated one)."""
    hand = scenario.hand
    return SpringGraspParams(mu=scenario.contact.finger_friction,
                             stiffness_1=hand.stiffness_1, stiffness_2=hand.stiffness_2,
                             rest_point_1=hand.rest_point_1, rest_point_2=hand.rest_point_2)


def combined_friction_inputs(finger: float, table: float) -> tuple[float, float, float]:
    """Per-geometry (object, fingertip, table) friction whose pairwise combinations
    2 a b / (a + b) (Drake's rule) give ``finger`` (tip-object) and ``table`` (object-
    table): the object takes the larger of the two and the others follow."""
    obj = max(finger, table)
    def partner(target: float) -> float:
        return target * obj / (2 * obj - target)
    return obj, partner(finger), partner(table)


def _apply_contact(plant: MultibodyPlant, scene_graph: SceneGraph, models: SpringModels,
                   scenario: SpringScenario) -> None:
    contact = scenario.contact
    mu_obj, mu_tip, mu_table = combined_friction_inputs(contact.finger_friction,
                                                        contact.table_friction)
    inspector = scene_graph.model_inspector()
    for instance, mu in ((models.object, mu_obj), (models.hand, mu_tip),
                         (models.table, mu_table)):
        for index in plant.GetBodyIndices(instance):
            for geometry in plant.GetCollisionGeometriesForBody(plant.get_body(index)):
                props = ProximityProperties(inspector.GetProximityProperties(geometry))
                props.UpdateProperty("material", "coulomb_friction", CoulombFriction(mu, mu))
                if instance == models.hand:
                    props.UpdateProperty("material", "point_contact_stiffness",
                                         contact.fingertip_contact_stiffness)
                if instance == models.table or (
                        instance == models.object
                        and "base_collision" in inspector.GetName(geometry)):
                    props.UpdateProperty("material", "point_contact_stiffness",
                                         contact.base_contact_stiffness)
                props.UpdateProperty("material", "hunt_crossley_dissipation",
                                     contact.hunt_crossley_dissipation)
                scene_graph.AssignRole(plant.get_source_id(), geometry, props,
                                       RoleAssign.kReplace)


def _filter_collisions(plant, scene_graph, models: SpringModels, scenario) -> None:
    """Only the two grasping fingertips, the object and the table collide."""
    robot = GeometrySet()
    for instance in (models.wam, models.hand):
        for index in plant.GetBodyIndices(instance):
            robot.Add(plant.GetCollisionGeometriesForBody(plant.get_body(index)))
    manager = scene_graph.collision_filter_manager()
    manager.Apply(CollisionFilterDeclaration().ExcludeWithin(robot))
    everything = GeometrySet()
    for index in range(plant.num_bodies()):
        everything.Add(plant.GetCollisionGeometriesForBody(plant.get_body(BodyIndex(index))))
    quiet = GeometrySet()
    grasping = {FINGER_FIRST_JOINT[scenario.hand.finger_1] + 3,
                FINGER_FIRST_JOINT[scenario.hand.finger_2] + 3}
    for index in plant.GetBodyIndices(models.wam):
        quiet.Add(plant.GetCollisionGeometriesForBody(plant.get_body(index)))
    for index in plant.GetBodyIndices(models.hand):
        body = plant.get_body(index)
        if not (body.name().startswith("link_") and int(body.name()[5:]) in grasping):
            quiet.Add(plant.GetCollisionGeometriesForBody(body))
    manager.Apply(CollisionFilterDeclaration().ExcludeBetween(quiet, everything))
    # The object touches the table only with its base spheres, the fingers its sides.
    inspector = scene_graph.model_inspector()
    mesh, base = GeometrySet(), GeometrySet()
    body = plant.GetBodyByName("extruded_object", models.object)
    for geometry in plant.GetCollisionGeometriesForBody(body):
        (base if "base_collision" in inspector.GetName(geometry) else mesh).Add(geometry)
    table = GeometrySet(plant.GetCollisionGeometriesForBody(
        plant.GetBodyByName("table", models.table)))
    manager.Apply(CollisionFilterDeclaration().ExcludeBetween(mesh, table))
    manager.Apply(CollisionFilterDeclaration().ExcludeBetween(base, robot))


def _add_models(plant: MultibodyPlant, scenario: SpringScenario) -> SpringModels:
    parser = make_parser(plant)
    (wam,) = parser.AddModelsFromUrl(WAM_URL)
    (hand,) = parser.AddModelsFromUrl(HAND_URL)
    (table,) = parser.AddModelsFromUrl(TABLE_URL)
    (obj,) = parser.AddModelsFromUrl(OBJECT_URL)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("wam_base", wam),
                     RigidTransform([0.0, 0.0, scenario.wam.shoulder_height]))
    plant.WeldFrames(plant.GetFrameByName("tool_mount", wam),
                     plant.GetFrameByName("hand_mount", hand), RigidTransform(R_G_MOUNT))
    x, y = scenario.object_position
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("table", table),
                     RigidTransform([x, y, 0.0]))
    return SpringModels(wam=wam, hand=hand, table=table, object=obj)


class WamHandIk:
    """Drake ``InverseKinematics`` of the 7-DOF WAM for a palm pose (orientation fixed).

    Solved without joint limits (so that a limit violation can be reported, not hidden
    by a failed solve); :meth:`check_limits` compares with the WAM's limits.
    """

    def __init__(self, control_plant: MultibodyPlant, X_GPalm: RigidTransform,
                 nominal_posture):
        self.plant = control_plant
        self.X_PalmG = X_GPalm.inverse()
        self.frame = control_plant.GetFrameByName("tool_mount")
        self.nominal = np.asarray(nominal_posture, float)
        joints = [control_plant.GetJointByName(f"wam_joint{i}") for i in range(1, 8)]
        self.low = np.array([j.position_lower_limits()[0] for j in joints])
        self.high = np.array([j.position_upper_limits()[0] for j in joints])

    def solve(self, X_WPalm: RigidTransform, q_guess, *, time: float) -> np.ndarray:
        X_WG = X_WPalm @ self.X_PalmG
        ik = InverseKinematics(self.plant, with_joint_limits=False)
        p = X_WG.translation()
        ik.AddPositionConstraint(self.frame, np.zeros(3), self.plant.world_frame(),
                                 p - 1e-7, p + 1e-7)
        ik.AddOrientationConstraint(self.plant.world_frame(), X_WG.rotation(), self.frame,
                                    RotationMatrix(), 1e-7)
        q = ik.q()
        guess = np.asarray(q_guess, float)
        ik.prog().AddQuadraticErrorCost(np.eye(7) * 0.1, self.nominal, q)
        ik.prog().AddQuadraticErrorCost(np.eye(7), guess, q)
        ik.prog().SetInitialGuess(q, guess)
        result = Solve(ik.prog())
        if not result.is_success():
            raise ValueError(
                f"hand pose at t = {time:.3f} s (palm at {np.round(X_WPalm.translation(), 4)} m)"
                f" has no WAM inverse-kinematics solution ({result.get_solution_result()})")
        return result.GetSolution(q)

    def check_limits(self, q, *, time: float, margin: float = 0.0) -> None:
        for j in range(7):
            low, high = self.low[j] + margin, self.high[j] - margin
            if not low <= q[j] <= high:
                raise ValueError(
                    f"hand path at t = {time:.3f} s needs WAM joint {j + 1} = {q[j]:.4f} rad, "
                    f"which breaks '{low:g} <= q{j + 1} <= {high:g} rad'")


class IntegralJointReference(LeafSystem):
    """The WAM's joint reference with a slow integral correction (discrete, 500 Hz).

    Outputs ``state_desired`` = [q_ref(t) + c, v_ref(t)] and ``acceleration_desired`` =
    a_ref(t) for the PD + feed-forward controller, where c integrates the joint error:
    c_{k+1} = clip(c_k + rate * period * (q_ref(t_k) - q_k), +-limit). This is the
    integral term of libbarrett's PID (which the shared controller leaves out): without
    it the unmodelled contact loads and the light wrist gains (kp = 50, 8 N m/rad) leave
    the hand 2-4 mm off its path, comparable with the 1 % target of the regrasp.
    """

    def __init__(self, *, q0, period: float, rate: float, limit: float = 0.05):
        super().__init__()
        self._rate, self._limit, self._period = float(rate), float(limit), float(period)
        self.set_reference(PiecewisePolynomial(np.asarray(q0, float).reshape(7, 1)))
        self.state_input = self.DeclareVectorInputPort("wam_state", 14)
        self._correction = self.DeclareDiscreteState(7)
        if self._rate > 0:
            self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._tick)
        self.DeclareVectorOutputPort("state_desired", 14, self._state,
                                     prerequisites_of_calc={self.time_ticket(),
                                                            self.xd_ticket()})
        self.DeclareVectorOutputPort("acceleration_desired", 7, self._acceleration,
                                     prerequisites_of_calc={self.time_ticket()})

    def set_reference(self, trajectory: PiecewisePolynomial) -> None:
        """Track ``trajectory`` (7 rows, station clock; values clamp beyond its ends)."""
        self._q = trajectory
        self._v = trajectory.derivative(1)
        self._a = trajectory.derivative(2)

    def _clamped(self, trajectory, t: float) -> np.ndarray:
        return trajectory.value(min(max(t, trajectory.start_time()), trajectory.end_time()))[:, 0]

    def _inside(self, t: float) -> bool:
        return self._q.start_time() <= t <= self._q.end_time()

    def _tick(self, context, state) -> None:
        t = context.get_time()
        q = self.state_input.Eval(context)[:7]
        c = context.get_discrete_state(self._correction).value()
        c = np.clip(c + self._rate * self._period * (self._clamped(self._q, t) - q),
                    -self._limit, self._limit)
        state.get_mutable_vector(self._correction).SetFromVector(c)

    def _state(self, context, output) -> None:
        t = context.get_time()
        c = context.get_discrete_state(self._correction).value()
        v = self._clamped(self._v, t) if self._inside(t) else np.zeros(7)
        output.SetFromVector(np.concatenate([self._clamped(self._q, t) + c, v]))

    def _acceleration(self, context, output) -> None:
        t = context.get_time()
        output.SetFromVector(self._clamped(self._a, t) if self._inside(t) else np.zeros(7))


class GroundTruth(LeafSystem):
    """Simulation-only ("cheat") true poses of the object and of the hand frame H."""

    def __init__(self, *, object_index: int, palm_index: int, X_PalmH: RigidTransform):
        super().__init__()
        self._object, self._palm, self._X_PalmH = object_index, palm_index, X_PalmH
        self.body_poses_input = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareVectorOutputPort("object.pose_true", 6, self._object_pose)
        self.DeclareVectorOutputPort("hand.pose_true", 6, self._hand_pose)

    def _object_pose(self, context, output):
        output.SetFromVector(pose6(self.body_poses_input.Eval(context)[self._object]))

    def _hand_pose(self, context, output):
        poses = self.body_poses_input.Eval(context)
        output.SetFromVector(pose6(poses[self._palm] @ self._X_PalmH))


@dataclasses.dataclass
class SpringStation:
    """A built spring station: the diagram and handles on its parts."""

    scenario: SpringScenario
    diagram: Diagram
    plant: MultibodyPlant
    scene_graph: SceneGraph
    models: SpringModels
    controller: WamController
    # The WAM's joint reference (set it with ``reference.set_reference(trajectory)``).
    reference: IntegralJointReference
    hand_controller: HandSpringController
    kinematics: HandKinematics
    ik: WamHandIk
    sensor: MotionCaptureSensor
    estimator: CafEstimator
    # "plant_state" (every wam-controller tick), "hand_torque", "object.estimate".
    loggers: dict[str, VectorLogSink]
    meshcat: Meshcat | None
    visualizer: MeshcatVisualizer | None
    initial_wam_positions: np.ndarray
    initial_hand_positions: np.ndarray
    # The object frame B in the world and H in the palm.
    X_WB: RigidTransform
    X_PalmH: RigidTransform
    # The thesis' hand position p_h (in B's plane) of the initial grasp [m].
    initial_hand: np.ndarray

    def create_simulator(self) -> Simulator:
        """A simulator on a fresh default context (the scenario's initial grasp)."""
        return create_simulator(self.diagram, self.controller)

    def frame_replay_camera(self, root_context) -> tuple[np.ndarray, np.ndarray]:
        """Point the Meshcat camera at the hand and the object: at every position the
        palm and the object took in the run so far (the ``plant_state`` log, or the
        current state). Call it before ``write_replay``. Returns (camera, target) [m]."""
        if self.meshcat is None:
            raise ValueError("meshcat: the station has no Meshcat (pass meshcat=)")
        plant = self.plant
        states = plant.GetPositions(plant.GetMyContextFromRoot(root_context))[:, None]
        if "plant_state" in self.loggers:
            logged = self.loggers["plant_state"].FindLog(root_context).data()
            states = logged if logged.shape[1] else states
        bodies = [plant.GetBodyByName("allegro_palm", self.models.hand),
                  plant.GetBodyByName("extruded_object", self.models.object)]
        return frame_trajectories(self.meshcat, plant, states, bodies, pad=REPLAY_PAD)

    def palm_pose_for_hand(self, p_h) -> RigidTransform:
        """Palm pose in the world for the thesis' hand position p_h (2, in B) [m]."""
        p = np.asarray(p_h, float)
        X_WH = RigidTransform(R_WB, self.X_WB @ np.array([p[0], p[1],
                                                            self.scenario.contact_depth]))
        return X_WH @ self.X_PalmH.inverse()

    def joint_reference_for_hand_path(self, times, hand_positions, *, t0: float = 0.0
                                      ) -> PiecewisePolynomial:
        """WAM joint reference (7 rows, from t0) for p_h(t) sampled at ``times``.

        Knots every ``wam.knot_period`` (and the last sample); each knot's joints come
        from :class:`WamHandIk` and are checked against the joint limits before
        returning (``ValueError`` naming the time, the joint and the limit).
        """
        times = np.asarray(times, float)
        hands = np.asarray(hand_positions, float)
        period = self.scenario.wam.knot_period
        knots = np.arange(times[0], times[-1], period)
        knots = np.append(knots, times[-1]) if times[-1] - knots[-1] > 1e-9 else knots
        points = np.column_stack([np.interp(knots, times, hands[:, k]) for k in range(2)])
        q = self.initial_wam_positions.copy()
        solutions = []
        for t, p in zip(knots, points):
            q = self.ik.solve(self.palm_pose_for_hand(p), q, time=float(t))
            self.ik.check_limits(q, time=float(t),
                                 margin=self.scenario.wam.position_limit_margin)
            solutions.append(q)
        values = np.array(solutions).T
        return PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
            knots - knots[0] + t0, values, np.zeros(7), np.zeros(7))

    def fingertips_B(self, q_wam, q_hand) -> np.ndarray:
        """Fingertip-sphere centres (2, 2) in B's plane from joint angles (encoders + FK)."""
        context = self.plant.CreateDefaultContext()
        self.plant.SetPositions(context, self.models.wam, q_wam)
        self.plant.SetPositions(context, self.models.hand, q_hand)
        out = []
        for finger in (self.scenario.hand.finger_1, self.scenario.hand.finger_2):
            frame = self.plant.GetFrameByName(f"{finger}_tip", self.models.hand)
            p_W = frame.CalcPoseInWorld(context).translation()
            out.append((self.X_WB.inverse() @ p_W)[:2])
        return np.array(out)


def _initial_configuration(scenario: SpringScenario, kinematics: HandKinematics,
                           X_PalmH: RigidTransform):
    """The hand position p_h (B), the hand joints (16) of the initial grasp, or ValueError."""
    obj = scenario.extruded_object
    heights = scenario.initial_heights
    config = SpringRegraspConfig(fingers=programmed_fingers(scenario), extruded_object=obj,
                                 start=heights, goal=heights - 0.01)
    p_h = initial_hand_position(heights, config=config)
    hand = scenario.hand
    q = np.zeros(16)
    for name, posture in (("middle", hand.parked_middle), ("thumb", hand.parked_thumb)):
        first = FINGER_FIRST_JOINT[name]
        q[first:first + 4] = posture
    lows = np.array([j.position_lower_limits()[0] for j in _hand_joints(kinematics.plant)])
    highs = np.array([j.position_upper_limits()[0] for j in _hand_joints(kinematics.plant)])
    nominal = np.array([0.0, 0.3, 0.6, 0.6])
    for i, finger in enumerate((hand.finger_1, hand.finger_2), start=1):
        contact = obj.contact_point(i, heights[i - 1])
        target = np.array([contact[0] - p_h[0], contact[1] - p_h[1], 0.0])
        first = FINGER_FIRST_JOINT[finger]
        q[first:first + 4] = nominal
        q = kinematics.solve_tip(finger, target, q)
        residual = float(np.linalg.norm(kinematics.tip_H(finger) - target))
        if residual > 1e-6:
            raise ValueError(
                f"initial_heights[{i - 1}] = {heights[i - 1]:.4f} m puts finger {i} "
                f"({finger}) at {np.round(target, 4)} m in H, out of its reach (residual "
                f"{residual:.2e} m)")
        for k in range(4):
            j = first + k
            if not lows[j] <= q[j] <= highs[j]:
                raise ValueError(
                    f"initial_heights[{i - 1}] = {heights[i - 1]:.4f} m needs finger {i} "
                    f"({finger}) joint_{j} = {q[j]:.4f} rad, which breaks "
                    f"'{lows[j]:g} <= joint_{j} <= {highs[j]:g} rad'")
    return p_h, q


def _hand_joints(plant: MultibodyPlant):
    return [plant.GetJointByName(f"joint_{j}") for j in range(16)]


def _add_plant(builder: DiagramBuilder, scenario: SpringScenario):
    plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
    models = _add_models(plant, scenario)
    _apply_contact(plant, scene_graph, models, scenario)
    plant.Finalize()
    _filter_collisions(plant, scene_graph, models, scenario)
    gravity = plant.gravity_field().gravity_vector()
    X_PalmH = RigidTransform(R_PALM_H, scenario.hand.frame_in_palm)
    kinematics = HandKinematics(
        make_hand_control_plant(gravity_in_palm=R_WPALM.inverse() @ gravity), X_PalmH)
    p_h, q_hand = _initial_configuration(scenario, kinematics, X_PalmH)
    x, y = scenario.object_position
    X_WB = RigidTransform(R_WB, [x, y, 0.0])
    plant.SetDefaultFloatingBaseBodyPose(plant.GetBodyByName("extruded_object", models.object),
                                         X_WB)
    plant.SetDefaultPositions(models.hand, q_hand)
    # WAM: inverse kinematics of the control model for the initial palm pose.
    probe = plant.CreateDefaultContext()
    hand_bodies = plant.GetBodyIndices(models.hand)
    tool = plant.GetFrameByName("tool_mount", models.wam)
    control_plant = make_control_plant(
        plane_height=scenario.wam.shoulder_height,
        gripper_inertia=plant.CalcSpatialInertia(probe, tool, hand_bodies), gravity=gravity)
    X_GPalm = plant.GetFrameByName("allegro_palm", models.hand).CalcPose(probe, tool)
    ik = WamHandIk(control_plant, X_GPalm, scenario.wam.nominal_posture)
    X_WH = RigidTransform(R_WB, X_WB @ np.array([p_h[0], p_h[1], scenario.contact_depth]))
    q_wam = ik.solve(X_WH @ X_PalmH.inverse(), scenario.wam.nominal_posture, time=0.0)
    ik.check_limits(q_wam, time=0.0, margin=scenario.wam.position_limit_margin)
    plant.SetDefaultPositions(models.wam, q_wam)
    return (plant, scene_graph, models, kinematics, ik, control_plant, q_wam, q_hand, X_WB,
            X_PalmH, p_h)


def build_spring_bare_plant(*, scenario: SpringScenario) -> tuple[Diagram, MultibodyPlant,
                                                                  SpringModels]:
    """Steps 1-2 only (plant + scene graph, no controllers): the benchmarks' baseline.
    The caller fixes the actuation inputs."""
    scenario.validate()
    tune_allocator()
    builder = DiagramBuilder()
    plant, _, models, *_ = _add_plant(builder, scenario)
    diagram = builder.Build()
    diagram.set_name("spring_bare_plant")
    return diagram, plant, models


def build_spring_station(*, scenario: SpringScenario, meshcat: Meshcat | None = None,
                         loggers: bool = True) -> SpringStation:
    """Build the spring station from ``scenario`` (see the module docstring)."""
    scenario.validate()
    tune_allocator()
    builder = DiagramBuilder()
    (plant, scene_graph, models, kinematics, ik, control_plant, q_wam, q_hand, X_WB,
     X_PalmH, p_h) = _add_plant(builder, scenario)
    object_body = plant.GetBodyByName("extruded_object", models.object)
    palm = plant.GetBodyByName("allegro_palm", models.hand)

    # 3. Hand controller (333 Hz) and the physics' joint friction.
    hand_controller = builder.AddNamedSystem("hand_controller", HandSpringController(
        config=scenario.hand, kinematics=kinematics, q_initial=q_hand))
    builder.Connect(plant.get_state_output_port(models.hand), hand_controller.state_input)
    if scenario.hand.joint_friction > 0:
        friction = builder.AddNamedSystem("hand_joint_friction",
                                          JointFriction(scenario.hand.joint_friction))
        adder = builder.AddNamedSystem("hand_torque_sum", Adder(2, 16))
        builder.Connect(plant.get_state_output_port(models.hand), friction.state_input)
        builder.Connect(hand_controller.GetOutputPort("torque"), adder.get_input_port(0))
        builder.Connect(friction.get_output_port(), adder.get_input_port(1))
        builder.Connect(adder.get_output_port(), plant.get_actuation_input_port(models.hand))
    else:
        builder.Connect(hand_controller.GetOutputPort("torque"),
                        plant.get_actuation_input_port(models.hand))

    # 4. WAM controller (500 Hz).
    effort = np.array([plant.get_joint_actuator(i).effort_limit()
                       for i in plant.GetJointActuatorIndices(models.wam)])
    controller = add_wam_controller(builder, control_plant=control_plant,
                                    config=scenario.wam.controller, effort_limits=effort,
                                    q0=q_wam, reference_input=True)
    reference = builder.AddNamedSystem("wam_reference", IntegralJointReference(
        q0=q_wam, period=scenario.wam.controller.period,
        rate=scenario.wam.reference_integral_rate))
    builder.Connect(plant.get_state_output_port(models.wam), reference.state_input)
    builder.Connect(reference.GetOutputPort("state_desired"),
                    controller.diagram.GetInputPort("state_desired"))
    builder.Connect(reference.GetOutputPort("acceleration_desired"),
                    controller.diagram.GetInputPort("acceleration_desired"))
    builder.Connect(plant.get_state_output_port(models.wam),
                    controller.diagram.GetInputPort("wam_state"))
    builder.Connect(controller.diagram.GetOutputPort("torque"),
                    plant.get_actuation_input_port(models.wam))

    # 5. Motion capture and CAF.
    tracked = [TrackedBody("object", int(object_body.index()), RigidTransform()),
               TrackedBody("hand", int(palm.index()), X_PalmH)]
    sensor = add_motion_capture(builder, plant, tracked, scenario)
    estimator = builder.AddSystem(CafEstimator(body_names=list(TRACKED),
                                               config=scenario.filter, estimated=["object"]))
    estimator.set_name("caf_estimator")
    builder.Connect(sensor.frames_output, estimator.frames_input)
    truth = builder.AddNamedSystem("ground_truth", GroundTruth(
        object_index=int(object_body.index()), palm_index=int(palm.index()), X_PalmH=X_PalmH))
    builder.Connect(plant.get_body_poses_output_port(), truth.body_poses_input)

    # 6. Loggers and Meshcat.
    sinks: dict[str, VectorLogSink] = {}
    if loggers:
        period = scenario.wam.controller.period
        sinks["plant_state"] = LogVectorOutput(plant.get_state_output_port(), builder, period)
        sinks["hand_torque"] = LogVectorOutput(hand_controller.GetOutputPort("torque"),
                                               builder, scenario.hand.period)
        sinks["object.estimate"] = LogVectorOutput(estimator.GetOutputPort("object.estimate"),
                                                   builder, scenario.filter.period)
        for key, sink in sinks.items():
            sink.set_name(f"logger:{key}")
    meshcat, visualizer = add_meshcat(builder, scene_graph, meshcat, scenario.visualization)

    builder.ExportOutput(plant.get_state_output_port(models.wam), "wam.state_measured")
    builder.ExportOutput(controller.diagram.GetOutputPort("state_desired"), "wam.state_desired")
    builder.ExportOutput(controller.diagram.GetOutputPort("torque"), "wam.torque_commanded")
    builder.ExportOutput(plant.get_state_output_port(models.hand), "hand.state_measured")
    builder.ExportOutput(hand_controller.GetOutputPort("torque"), "hand.torque_commanded")
    builder.ExportOutput(hand_controller.GetOutputPort("fingertips_H"), "hand.fingertips_H")
    for signal in ("pose_estimated", "pose_measured", "estimate", "stale"):
        builder.ExportOutput(estimator.GetOutputPort(f"object.{signal}"), f"object.{signal}")
    builder.ExportOutput(sensor.frames_output, "mocap.frames_captured")
    for port in ("object.pose_true", "hand.pose_true"):
        builder.ExportOutput(truth.GetOutputPort(port), port)
    builder.ExportOutput(plant.get_state_output_port(), "plant.state")
    builder.ExportOutput(plant.get_contact_results_output_port(), "plant.contact_results")
    builder.ExportOutput(plant.get_body_poses_output_port(), "plant.body_poses")
    builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")
    diagram = builder.Build()
    diagram.set_name("spring_station")
    return SpringStation(
        scenario=scenario, diagram=diagram, plant=plant, scene_graph=scene_graph,
        models=models, controller=controller, reference=reference,
        hand_controller=hand_controller,
        kinematics=kinematics, ik=ik, sensor=sensor, estimator=estimator, loggers=sinks,
        meshcat=meshcat, visualizer=visualizer, initial_wam_positions=q_wam,
        initial_hand_positions=q_hand, X_WB=X_WB, X_PalmH=X_PalmH, initial_hand=p_h)


def run_spring_station(*, scenario: SpringScenario, meshcat: Meshcat | None = None
                       ) -> tuple[SpringStation, Simulator]:
    """Build the station and simulate ``scenario.simulation_duration`` holding still."""
    station = build_spring_station(scenario=scenario, meshcat=meshcat)
    simulator = station.create_simulator()
    simulator.AdvanceTo(scenario.simulation_duration)
    return station, simulator


_ = (math, FINGERTIP_RADIUS)
