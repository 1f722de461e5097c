"""Tests of the station's SDFormat models (models/*.sdf, hardware_sim/models.py)."""

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ForceElementIndex, PrismaticSpring
from reference import wam_dh_frames

from drake_slide.params import PinchGraspParams
from drake_slide.resources import models_dir
from hardware_sim.common import model_sources as wam_sources
from hardware_sim.common.models import PLANAR_HOLD, WAM_URL, make_parser, planar_wam_positions
from hardware_sim.pinch import model_sources
from hardware_sim.pinch.models import (
    EXACT_LINK_LENGTHS,
    GRIPPER_URL,
    OBJECT_URL,
    add_station_models,
    exact_arm3r,
)
from planning.pinch.arm3r import Arm3R

PLANE_HEIGHT = 0.9



@pytest.fixture(scope="module")
def station_plant():
    plant = MultibodyPlant(0.001)
    models = add_station_models(plant, plane_height=PLANE_HEIGHT)
    plant.Finalize()
    return plant, models


@pytest.mark.parametrize("url", [WAM_URL, GRIPPER_URL, OBJECT_URL])
def test_every_model_loads_alone_and_has_valid_inertias(url):
    plant = MultibodyPlant(0.001)
    (instance,) = make_parser(plant).AddModelsFromUrl(url)
    plant.Finalize()
    bodies = [plant.get_body(i) for i in plant.GetBodyIndices(instance)]
    assert bodies, f"{url} has no bodies"
    for body in bodies:
        inertia = body.default_spatial_inertia()
        assert inertia.IsPhysicallyValid(), f"{body.name()} of {url} has an invalid inertia"
        assert body.default_mass() > 0, f"{body.name()} of {url} has no mass"


def test_committed_model_files_are_the_generator_output():
    # The numbers in models/*.sdf are derived in the generators; a hand edit of a file
    # (or a generator change without regenerating) would silently diverge.
    models = {**wam_sources.generate_models(), **model_sources.generate_models()}
    for name, text in models.items():
        committed = (models_dir() / name).read_text()
        assert committed == text, (
            f"models/{name} differs from the generator: rerun python -m "
            "hardware_sim.regenerate_models")


@pytest.mark.parametrize("seed", range(4))
def test_planar_wam_matches_the_3r_model_with_exact_dh_lengths(station_plant, seed):
    plant, models = station_plant
    rng = np.random.default_rng(seed)
    q146 = rng.uniform([-1.5, 0.3, -1.2], [1.5, 2.5, 1.2])
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, models.wam, planar_wam_positions(q146))
    arm = exact_arm3r()
    # The joint-6 axis passes through link 6's origin (DH frame 6 origin, on the z5 axis).
    X_W6 = plant.GetBodyByName("wam_link6", models.wam).EvalPoseInWorld(context)
    np.testing.assert_allclose(X_W6.translation()[:2], arm.wrist_position(q146), atol=1e-9,
                               err_msg="joint-6 axis point differs from Arm3R")
    # Joint 6 rotates about z of DH frame 5 (link 5's frame).
    axis6 = plant.GetBodyByName("wam_link5", models.wam).EvalPoseInWorld(
        context).rotation().matrix()[:, 2]
    np.testing.assert_allclose(np.abs(axis6[2]), 1.0, atol=1e-12,
                               err_msg="joint-6 axis is not vertical in the planar pose")
    X_WF = plant.GetFrameByName("pad_center", models.gripper).CalcPoseInWorld(context)
    pose = arm.forward_kinematics(q146)
    np.testing.assert_allclose(X_WF.translation()[:2], pose[:2], atol=1e-9,
                               err_msg="pad centre differs from the Arm3R finger frame")
    yaw = RollPitchYaw(X_WF.rotation()).yaw_angle()
    assert abs(math.remainder(yaw - pose[2], 2 * math.pi)) < 1e-9, "finger frame angle"
    np.testing.assert_allclose(X_WF.rotation().matrix()[:, 2], [0, 0, 1], atol=1e-12,
                               err_msg="pad normal is not vertical")
    assert X_WF.translation()[2] == pytest.approx(PLANE_HEIGHT, abs=1e-12), "plane height"
    # Independent check of the link frames against the DH table.
    frames = wam_dh_frames(planar_wam_positions(q146))
    for i in range(1, 8):
        X = plant.GetBodyByName(f"wam_link{i}", models.wam).EvalPoseInWorld(context)
        expected = RigidTransform([0, 0, PLANE_HEIGHT]).GetAsMatrix4() @ frames[i]
        np.testing.assert_allclose(X.GetAsMatrix4(), expected, atol=1e-12,
                                   err_msg=f"wam_link{i} is not DH frame {i}")


def test_exact_and_table_link_lengths():
    # The pad centre is 0.287 m from the joint-6 axis, exactly Table 4.2's L3.
    assert EXACT_LINK_LENGTHS[2] == pytest.approx(0.287, abs=1e-15)
    # Table 4.2 rounds the DH-derived lengths to the millimetre: agree to < 0.5 mm.
    table = PinchGraspParams().link_lengths
    np.testing.assert_array_less(np.abs(np.array(EXACT_LINK_LENGTHS[:2]) - table[:2]), 5e-4,
                                 err_msg="Table 4.2 vs DH link lengths")
    assert Arm3R().finger_frame_angle == pytest.approx(model_sources.FINGER_FRAME_YAW), \
        "pad_center orientation must follow planning/arm3r.py's finger frame"


def test_wam_limits_masses_and_coms_follow_the_sources(station_plant):
    plant, models = station_plant
    manual_limits = [(-2.6, 2.6), (-2.0, 2.0), (-2.8, 2.8), (-0.9, 3.1), (-4.76, 1.24),
                     (-1.6, 1.6), (-3.0, 3.0)]
    libbarrett_masses = [10.7677, 3.8749, 1.8023, 2.1727, 0.35656, 0.40916, 0.07548]
    for i in range(1, 8):
        joint = plant.GetJointByName(f"wam_joint{i}", models.wam)
        np.testing.assert_allclose(
            [joint.position_lower_limits()[0], joint.position_upper_limits()[0]],
            manual_limits[i - 1], err_msg=f"joint {i} limits (manual Table 6)")
        body = plant.GetBodyByName(f"wam_link{i}", models.wam)
        assert body.default_mass() == pytest.approx(libbarrett_masses[i - 1]), f"link {i}"
        com = body.default_spatial_inertia().get_com()
        np.testing.assert_allclose(com, wam_sources.LINK_COMS[i - 1], atol=1e-12,
                                   err_msg=f"link {i} COM (libbarrett, DH frame)")
    # The planar configuration is inside the limits.
    for joint, value in zip((2, 3, 5), PLANAR_HOLD, strict=True):
        lo, hi = manual_limits[joint - 1]
        assert lo < value < hi, f"planar q{joint} = {value} outside the manual's limits"
    # The link-1 cylinder reproduces libbarrett's published link-1 diagonal Ixx, Iyy
    # (about the COM).
    spatial = plant.GetBodyByName("wam_link1", models.wam).default_spatial_inertia()
    moments = np.diag(spatial.Shift(spatial.get_com()).CalcRotationalInertia()
                      .CopyToFullMatrix3())
    np.testing.assert_allclose(moments[:2], [0.13488, 0.11328], rtol=0.01,
                               err_msg="link 1 inertia vs libbarrett")


def test_gripper_mass_pads_and_spring_force_match_appendix_b(station_plant):
    plant, models = station_plant
    params = PinchGraspParams()
    bodies = [plant.get_body(i) for i in plant.GetBodyIndices(models.gripper)]
    total = sum(b.default_mass() for b in bodies)
    assert total == pytest.approx(0.25, abs=1e-12), "gripper mass (Fig. 4.8: 0.25 kg)"
    # Pad discs of radius a.
    assert model_sources.PAD_RADIUS == params.patch_radius
    # Spring + weight of the moving finger-1 parts press L_S |S| / L at the design gap
    # (joint coordinate 0, the top pad face a plate thickness above the bottom pad's).
    springs = [plant.get_force_element(ForceElementIndex(i))
               for i in range(plant.num_force_elements())]
    springs = [s for s in springs if isinstance(s, PrismaticSpring)]
    assert len(springs) == 1, "one spring on the finger-1 slide"
    spring = springs[0]
    context = plant.CreateDefaultContext()
    slide = plant.GetJointByName("finger1_slide", models.gripper)
    assert slide.get_translation(context) == 0.0
    spring_force = -spring.stiffness() * (0.0 - spring.nominal_position())  # along +z
    moving = sum(plant.GetBodyByName(n, models.gripper).default_mass()
                 for n in ("top_pad_carrier", "top_pad"))
    pad_force = -spring_force + moving * 9.81  # downward on the object [N]
    expected = params.spring_location * abs(params.spring_load) / params.gripper_arm_length
    assert pad_force == pytest.approx(expected, rel=1e-12), "f_N1 = L_S S / L (Eq. B.1)"
    # "Constant-ish": 1 mm of gap changes it by < 1.5 %.
    assert spring.stiffness() * 1e-3 / expected < 0.015
    # The top pad tilts freely about its face centre (App. B: the hinge is at the pad).
    hinge = plant.GetJointByName("finger1_hinge", models.gripper)
    assert hinge.type_name() == "universal"
    X_pad = plant.GetBodyByName("top_pad", models.gripper).EvalPoseInWorld(context)
    X_carrier = plant.GetBodyByName("top_pad_carrier", models.gripper).EvalPoseInWorld(context)
    np.testing.assert_allclose(X_pad.translation(), X_carrier.translation(), atol=1e-15)
    com = plant.GetBodyByName("top_pad", models.gripper).default_spatial_inertia().get_com()
    np.testing.assert_allclose(com, 0.0, atol=1e-15, err_msg="pad mass lumped at its hinge")


def test_object_keeps_table_4_2_inertia_and_is_valid(station_plant):
    plant, models = station_plant
    params = PinchGraspParams()
    body = plant.GetBodyByName("object", models.object)
    assert body.default_mass() == pytest.approx(params.object_mass)
    moments = np.diag(body.default_rotational_inertia().CopyToFullMatrix3())
    assert moments[2] == pytest.approx(params.object_inertia, rel=1e-12), "Izz (Table 4.2)"
    # A uniform 0.12 x 0.09 plate has only 9.2e-5: the choice needs out-of-plane mass.
    uniform = params.object_mass * (0.12**2 + 0.09**2) / 12
    assert uniform < 0.5 * params.object_inertia
    assert moments[0] + moments[1] >= moments[2], "triangle inequality"
    assert body.default_spatial_inertia().IsPhysicallyValid()


def test_every_model_file_has_a_generator():
    from hardware_sim.regenerate_models import generate_all

    generated = {name for name in generate_all() if name.endswith(".sdf")}  # + .obj meshes
    files = {path.name for path in models_dir().glob("*.sdf")}
    assert generated == files, (f"models without a generator: {sorted(files - generated)}; "
                                f"generated but missing: {sorted(generated - files)}")
