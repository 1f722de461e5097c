"""The chapter-5 Allegro spring station: models, the 333 Hz springs, physics vs the model,
scenarios and refusals (short horizons; physics tests are marked slow)."""

import math

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    ExternallyAppliedSpatialForce,
    MultibodyPlantConfig,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from drake_slide.extruded_object import ExtrudedObject
from drake_slide.resources import models_dir
from drake_slide.spring_simulation import simulate_planar_contacts
from hardware_sim.common.models import make_parser
from hardware_sim.spring import models as spring_models
from hardware_sim.spring.controller import (
    HandKinematics,
    HandSpringController,
    make_hand_control_plant,
)
from hardware_sim.spring.experiment import (
    check_physics,
    identification_hand_path,
    run_hand_path,
)
from hardware_sim.spring.scenario import HandConfig, load_spring_scenario, spring_scenario_names
from hardware_sim.spring.station import (
    R_PALM_H,
    R_WPALM,
    build_spring_station,
    combined_friction_inputs,
    programmed_fingers,
)


def _hand_plant():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.001), builder)
    parser = make_parser(plant)
    (hand,) = parser.AddModelsFromUrl(spring_models.HAND_URL)
    return builder, plant, scene_graph, hand


# --- models ------------------------------------------------------------------------------

def test_committed_models_equal_the_generator():
    for name, text in spring_models.generate_models().items():
        assert (models_dir() / name).read_text() == text, f"models/{name} is stale: run " \
            "python -m hardware_sim.spring.models"


def test_hand_model_matches_the_facts():
    _, plant, _, hand = _hand_plant()
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("allegro_palm"))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    assert plant.num_positions() == 16 and plant.num_actuators() == 16
    palm = plant.GetFrameByName("allegro_palm")
    for finger, y in (("index", 0.0435), ("middle", 0.0), ("ring", -0.0435)):
        # At q = 0 the tip centre is the base plus the summed link lengths along the
        # base's z, rolled by -+5 deg about x (hardware-facts section 2).
        roll = spring_models.FINGER_BASE_ROLL[finger]
        length = sum(spring_models.FINGER_LINK_LENGTHS)
        expected = np.array([0.0, y - length * math.sin(roll), length * math.cos(roll)])
        tip = plant.GetFrameByName(f"{finger}_tip").CalcPose(context, palm).translation()
        np.testing.assert_allclose(tip, expected, atol=1e-9, err_msg=f"{finger} link lengths")
    facts = {0: (-0.47, 0.47), 1: (-0.196, 1.61), 2: (-0.174, 1.709), 3: (-0.227, 1.618),
             12: (0.263, 1.396), 13: (-0.105, 1.163), 14: (-0.189, 1.644),
             15: (-0.162, 1.719)}
    for j, (low, high) in facts.items():
        joint = plant.GetJointByName(f"joint_{j}")
        assert joint.position_lower_limits()[0] == low and \
            joint.position_upper_limits()[0] == high, f"joint_{j} limits"
        assert joint.default_damping() == pytest.approx(0.015), f"joint_{j} damping"
    for index in plant.GetJointActuatorIndices(hand):
        assert plant.get_joint_actuator(index).effort_limit() == pytest.approx(0.7)
    total = sum(plant.get_body(b).default_mass() for b in plant.GetBodyIndices(hand))
    np.testing.assert_allclose(total, 0.955, atol=5e-4, err_msg="hand mass (facts: 0.955 kg)")
    masses = [plant.GetBodyByName(f"link_{j}").default_mass() for j in range(4)]
    np.testing.assert_allclose(masses, (0.0119, 0.065, 0.0355, 0.0264), err_msg="finger")


def test_object_model_mass_inertia_and_offset_sides():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.001), builder)
    (obj,) = make_parser(plant).AddModelsFromUrl(spring_models.OBJECT_URL)
    plant.Finalize()
    body = plant.GetBodyByName("extruded_object")
    assert body.default_mass() * 9.81 == pytest.approx(10.1), "thesis weight 10.1 N"
    assert body.default_spatial_inertia().IsPhysicallyValid()
    # A fingertip sphere centred on the model's side touches the physical side: its
    # centre is one fingertip radius from the side boxes (the inward offset).
    object_model = ExtrudedObject()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    query = scene_graph.get_query_output_port().Eval(
        scene_graph.GetMyContextFromRoot(context))
    for finger in (1, 2):
        for y in (0.04, 0.13, 0.19):
            p = np.append(object_model.contact_point(finger, y), 0.0)
            distances = query.ComputeSignedDistanceToPoint(p, threshold=0.05)
            nearest = min(d.distance for d in distances)
            np.testing.assert_allclose(nearest, spring_models.FINGERTIP_RADIUS, atol=3e-5,
                                       err_msg=f"side {finger} at y = {y}: centre-to-side "
                                       "(chord sagitta < 20 um)")


def test_friction_inputs_combine_to_the_pair_values():
    obj, tip, table = combined_friction_inputs(0.25, 1.0)
    np.testing.assert_allclose(2 * obj * tip / (obj + tip), 0.25, err_msg="finger-object")
    np.testing.assert_allclose(2 * obj * table / (obj + table), 1.0, err_msg="object-table")


# --- the programmed springs ------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("finger_index", [0, 1])
def test_push_test_realises_the_programmed_stiffness(finger_index):
    """A known force at a fingertip (no object) moves it K^-1 f from its rest point.

    The force is the one the object applies in the default grasp at S, K_i (p_fi - p_0i),
    so the finger is tested at its working posture; the displacement is measured on the
    physics plant (not the controller's model). 5 % tolerance (the issue's)."""
    config = HandConfig()
    builder, plant, scene_graph, hand = _hand_plant()
    X_PalmH = RigidTransform(R_PALM_H, config.frame_in_palm)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("allegro_palm"),
                     RigidTransform(R_WPALM))
    plant.Finalize()
    gravity = plant.gravity_field().gravity_vector()
    kin = HandKinematics(make_hand_control_plant(gravity_in_palm=R_WPALM.inverse() @ gravity),
                         X_PalmH)
    finger = (config.finger_1, config.finger_2)[finger_index]
    k = config.stiffnesses[finger_index]
    p0 = config.rest_points[finger_index]
    # Contact points of the default grasp at S relative to H (station geometry).
    scenario = load_spring_scenario()
    station = build_spring_station(scenario=scenario, loggers=False)
    p_grasp = scenario.extruded_object.contact_point(
        finger_index + 1, scenario.initial_heights[finger_index]) - station.initial_hand
    force_H = k @ (p_grasp - p0)
    q = station.initial_hand_positions.copy()
    controller = builder.AddSystem(HandSpringController(config=config, kinematics=kin,
                                                        q_initial=q))
    builder.Connect(plant.get_state_output_port(hand), controller.state_input)
    builder.Connect(controller.GetOutputPort("torque"), plant.get_actuation_input_port(hand))
    tip_body = plant.GetBodyByName(f"link_{spring_models.FINGER_FIRST_JOINT[finger] + 3}")
    push = ExternallyAppliedSpatialForce()
    push.body_index = tip_body.index()
    # Pushed where the object would touch: the sphere's surface towards the object (the
    # point the controller applies its spring at, HandConfig.contact_point_offset).
    R_WH = R_WPALM @ R_PALM_H
    probe = plant.CreateDefaultContext()
    plant.SetPositions(probe, hand, q)
    R_LW = tip_body.EvalPoseInWorld(probe).rotation().inverse()
    towards = np.array([1.0 if finger_index == 0 else -1.0, 0.0, 0.0])
    push.p_BoBq_B = np.array([0.0, 0.0, spring_models.FINGER_LINK_LENGTHS[3]]) + \
        R_LW @ (R_WH @ (config.contact_point_offset * towards))
    push.F_Bq_W = SpatialForce(np.zeros(3), R_WH @ np.append(force_H, 0.0))
    source = builder.AddSystem(ConstantValueSource(AbstractValue.Make([push])))
    builder.Connect(source.get_output_port(), plant.get_applied_spatial_force_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), hand, q)
    simulator.AdvanceTo(1.5)
    plant_context = plant.GetMyContextFromRoot(context)
    p_W = plant.GetFrameByName(f"{finger}_tip").CalcPoseInWorld(plant_context).translation()
    p_H = (RigidTransform(R_WPALM) @ X_PalmH).inverse() @ p_W
    displacement = p_H[:2] - p0
    measured = force_H / displacement
    np.testing.assert_allclose(measured, np.diag(k), rtol=0.05,
                               err_msg=f"{finger}: push {force_H} N, displacement "
                                       f"{displacement} m")
    np.testing.assert_allclose(p_H[2], 0.0, atol=1e-3, err_msg="out of plane")


# --- physics vs the quasistatic model -----------------------------------------------------

@pytest.mark.slow
def test_one_second_of_identification_motion_slides_like_the_model():
    """The hand moves 30 mm down in 1 s from the identification grasp; both fingertips
    slide down and end where the quasistatic model (Sec. 5.3, programmed springs,
    simulated friction, driven by the measured hand motion) puts them, within 15 % of
    the slide + 0.3 mm: the physics adds finger dynamics, the 333 Hz torque hold and the
    tips' contact penetration (~0.1-0.2 mm), none of which the model has; measured
    0.3 and 0.8 mm of ~14 mm."""
    scenario = load_spring_scenario(
        scenario_name="IdealVision",
        scenario_text="{initial_heights: [0.19, 0.19], settle_time: 0.6}")
    probe = build_spring_station(scenario=scenario, loggers=False)
    t, hands = identification_hand_path(probe.initial_hand, travel=0.03, duration=1.0,
                                        samples=101)
    record = run_hand_path(scenario, t, hands)
    ok, reason = check_physics(record, scenario.extruded_object)
    assert ok, reason
    window = record.path_slice()
    fingers = programmed_fingers(scenario)
    start = record.fingertips[window][0, :, 1]
    model = simulate_planar_contacts(
        obj=scenario.extruded_object, mu=fingers.mu, stiffnesses=np.stack(fingers.stiffnesses),
        rest_points=np.stack(fingers.rest_points), times=record.t[window] - record.t_path,
        hand_positions=record.hand[window], initial_heights=start, validate=False)
    physics = record.fingertips[-1, :, 1]
    slide = start - physics
    assert np.all(slide > 0.008), f"both fingertips slide down > 8 mm, slid {slide} m"
    np.testing.assert_allclose(physics, model.heights[0, -1], atol=0.15 * slide.max() + 3e-4,
                               err_msg="station vs quasistatic model, final contact heights")
    drift = np.linalg.norm(record.object_position - record.object_position[0], axis=1).max()
    assert drift < 5e-4, f"the object stays put on the table (drift {drift} m; target < 1 mm)"


def _fingertip_slip_speeds(scenario_name: str) -> np.ndarray:
    """Slip speeds [m/s] of the fingertip contacts holding the default grasp, once the
    WAM's reference integral has settled (3 s), from the plant's contact results."""
    station = build_spring_station(scenario=load_spring_scenario(scenario_name=scenario_name),
                                   loggers=False)
    simulator = station.create_simulator()
    simulator.AdvanceTo(3.0)
    results = station.diagram.GetOutputPort("plant.contact_results").Eval(
        simulator.get_context())
    hand_bodies = set(int(i) for i in station.plant.GetBodyIndices(station.models.hand))
    speeds = []
    for i in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(i)
        if {int(info.bodyA_index()), int(info.bodyB_index())} & hand_bodies:
            speeds.append(info.slip_speed())
    assert len(speeds) >= 2, "both fingertips touch the object"
    return np.array(speeds)


@pytest.mark.slow
def test_sticking_fingertips_creep_below_1um_per_s_at_half_ms():
    """The lagged contact's friction is regularised (stiction_tolerance does not apply
    to it): a sticking contact creeps at a speed proportional to the time step. At
    0.5 ms (scenario FineStep) the sticking fingertips creep < 1 um/s (measured 0.5 and
    0.8 um/s); the default 1 ms step gives 0.85 and 1.3 um/s (27 um over a 20 s regrasp),
    checked below 2 um/s in the next test."""
    speeds = _fingertip_slip_speeds("FineStep")
    assert np.all(speeds < 1e-6), f"fingertip creep {speeds} m/s"


@pytest.mark.slow
def test_sticking_fingertips_creep_at_the_default_step():
    speeds = _fingertip_slip_speeds("Default")
    assert np.all(speeds < 2e-6), f"fingertip creep {speeds} m/s"


# --- scenarios and refusals ---------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("name", spring_scenario_names())
def test_every_named_scenario_builds_and_runs(name):
    scenario = load_spring_scenario(scenario_name=name)
    station = build_spring_station(scenario=scenario, loggers=False)
    simulator = station.create_simulator()
    simulator.AdvanceTo(0.05)
    pose = station.diagram.GetOutputPort("object.pose_true").Eval(simulator.get_context())
    np.testing.assert_allclose(pose[:2], scenario.object_position, atol=1e-4,
                               err_msg=f"{name}: object stays on the table")


def test_unknown_and_out_of_range_fields_are_named():
    with pytest.raises(ValueError, match="'contact.no_such_field' is not a field"):
        load_spring_scenario(scenario_text="{contact: {no_such_field: 1}}")
    with pytest.raises(ValueError, match=r"contact.finger_friction = -0.1.*0"):
        load_spring_scenario(scenario_text="{contact: {finger_friction: -0.1}}")
    with pytest.raises(ValueError, match=r"hand.period = 0.0025 s breaks 'a whole multiple"):
        load_spring_scenario(scenario_text="{hand: {period: 0.0025}}")


def test_fingertip_off_the_object_is_refused_at_load():
    with pytest.raises(ValueError, match=r"initial_heights\[0\].*0.25.*<= 0.2"):
        load_spring_scenario(scenario_text="{initial_heights: [0.25, 0.19]}")


def test_fingertip_outside_its_joint_limits_is_refused_at_load():
    # H far to the side of the palm: the ring finger would need joint 8 beyond 0.47 rad.
    scenario = load_spring_scenario(scenario_text="{hand: {frame_in_palm: [0.115, 0.06, 0.085]}}")
    with pytest.raises(ValueError, match=r"needs finger \d \((ring|index)\) joint_\d+ = .* "
                                         r"breaks '.* <= joint_\d+ <= .* rad'"):
        build_spring_station(scenario=scenario, loggers=False)


def test_hand_path_beyond_the_wam_is_refused_before_simulating():
    scenario = load_spring_scenario()
    station = build_spring_station(scenario=scenario, loggers=False)
    times = np.linspace(0.0, 2.0, 21)
    hands = station.initial_hand + np.outer(times / 2.0, [0.9, 0.0])  # 0.9 m sideways
    with pytest.raises(ValueError, match=r"t = \d+\.\d+ s .*(WAM joint \d = .* breaks|no WAM "
                                         r"inverse-kinematics solution)"):
        station.joint_reference_for_hand_path(times, hands)


def test_goal_outside_the_fcmap_is_refused_before_simulating():
    from hardware_sim.spring.experiment import run_spring_experiment

    # Both contacts low and far apart in height: the object cannot be balanced.
    scenario = load_spring_scenario(scenario_text="{regrasp: {goal: [0.03, 0.19]}}")
    with pytest.raises(ValueError, match=r"regrasp.goal = \[0.03, 0.19\] m is outside the "
                                         r"FCmap's feasible region .*refused before simulating"):
        run_spring_experiment(scenario)


@pytest.mark.parametrize("argv, message", [
    (["--scenario", "NoSuchScenario"], "scenario_name = 'NoSuchScenario' is not in"),
    (["--scenario-text", "{contact: {finger_friction: -1}}"], "contact.finger_friction = -1"),
    (["--scenario-text", "{regrasp: {goal: [0.03, 0.19]}}"], "refused before simulating"),
])
def test_cli_refuses_bad_input_with_one_line_and_writes_nothing(tmp_path, capsys, argv,
                                                                message):
    from drake_slide.app.cli import main

    out = tmp_path / "out"
    code = main(["spring-regrasp", "--out", str(out), *argv])
    err = capsys.readouterr().err
    assert code == 2, f"exit code {code} for bad input {argv}"
    assert message in err, f"stderr names the problem: {err!r}"
    assert not out.exists() or not any(out.iterdir()), "nothing half-written"
