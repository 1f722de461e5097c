"""Tests of the typed parameter tables (thesis Tables 4.1, 4.2, 5.1) and their YAML I/O."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from drake_slide.params import (
    ArmLimits,
    PinchGraspParams,
    SpringGraspParams,
    dump_params,
    load_params,
)

# Table 4.2, copied from the thesis (spec/thesis.md, "Parameter values for the two-fingered
# grasp system"); the moment constant c = 0.63 is App. B.2.2's.
TABLE_4_2 = dict(
    object_mass=0.049,
    object_size=[0.12, 0.09],
    object_inertia=2.78e-4,
    plane_tilt=0.0,
    gravity=9.8,
    gripper_arm_length=0.17,
    spring_location=0.05,
    spring_load=-7.0,
    measured_mu=0.34,
    mu=0.16,
    patch_radius=0.0254,
    link_lengths=[0.552, 0.303, 0.287],
    moment_constant=0.63,
)
# Table 4.1 (joints 1, 4, 6) plus the WAM manual's position stops (spec/hardware-facts.md).
TABLE_4_1 = dict(
    velocity_min=[-2.0, -5.0, -20.0],
    velocity_max=[2.0, 5.0, 20.0],
    acceleration_min=[-12.0, -80.0, -100.0],
    acceleration_max=[12.0, 80.0, 100.0],
    position_min=[-2.6, -0.9, -1.6],
    position_max=[2.6, 3.1, 1.6],
)
# Table 5.1, "optimal" and "initial guess" columns.
TABLE_5_1 = dict(
    mu=0.2502,
    stiffness_1=[[152.06, 0.0], [0.0, 101.1]],
    stiffness_2=[[150.23, 0.0], [0.0, 105.94]],
    rest_point_1=[-0.0255, 0.0397],
    rest_point_2=[0.0006, 0.0412],
)
TABLE_5_1_INITIAL = dict(
    mu=0.24,
    stiffness_1=[[150.0, 0.0], [0.0, 100.0]],
    stiffness_2=[[150.0, 0.0], [0.0, 100.0]],
    rest_point_1=[-0.025, 0.04],
    rest_point_2=[0.0, 0.04],
)


def _assert_fields_equal(params, expected: dict, label: str) -> None:
    """Exact equality (the defaults are the printed table values, no arithmetic)."""
    names = {f.name for f in dataclasses.fields(params)}
    assert names == set(expected), f"{label}: fields {sorted(names)} vs table {sorted(expected)}"
    for name, value in expected.items():
        actual = getattr(params, name)
        np.testing.assert_array_equal(
            np.asarray(actual), np.asarray(value, dtype=float), err_msg=f"{label}.{name}"
        )


@pytest.mark.parametrize(
    "params, expected, label",
    [
        (PinchGraspParams(), TABLE_4_2, "Table 4.2"),
        (ArmLimits(), TABLE_4_1, "Table 4.1"),
        (SpringGraspParams(), TABLE_5_1, "Table 5.1 optimal"),
        (SpringGraspParams.initial_guess(), TABLE_5_1_INITIAL, "Table 5.1 initial guess"),
    ],
)
def test_defaults_are_the_thesis_tables(params, expected, label):
    _assert_fields_equal(params, expected, label)


def test_derived_pinch_quantities():
    """f_g = -m g cos(alpha) (Sec. 4.6.1), M = diag(m, m, I) and g (Eq. 4.13)."""
    tilted = PinchGraspParams(plane_tilt=0.3)
    np.testing.assert_allclose(
        tilted.out_of_plane_gravity, -0.049 * 9.8 * np.cos(0.3), rtol=1e-15, err_msg="f_g"
    )
    np.testing.assert_array_equal(tilted.mass_matrix, np.diag([0.049, 0.049, 2.78e-4]))
    np.testing.assert_allclose(
        tilted.gravity_wrench, [0.0, -0.049 * 9.8 * np.sin(0.3), 0.0], rtol=1e-15,
        err_msg="in-plane gravity wrench g = [0, -m g sin(alpha), 0]",
    )


MODIFIED = [
    PinchGraspParams(object_mass=0.1, object_size=np.array([0.2, 0.1]), spring_load=-9.5,
                     plane_tilt=0.25, link_lengths=np.array([0.5, 0.3, 0.2])),
    ArmLimits().scaled(0.5),
    SpringGraspParams(stiffness_1=np.array([[120.0, 5.0], [5.0, 90.0]]),
                      rest_point_2=np.array([0.001, 0.05])),
]


@pytest.mark.parametrize("params", [PinchGraspParams(), ArmLimits(), SpringGraspParams()]
                         + MODIFIED, ids=lambda p: type(p).__name__)
def test_yaml_round_trip(params, tmp_path):
    """dump -> load gives the same values (from text and from a file)."""
    text = dump_params(params)
    from_text = load_params(type(params), data=text)
    path = tmp_path / "params.yaml"
    path.write_text(text)
    from_file = load_params(type(params), filename=path)
    for loaded, how in ((from_text, "data"), (from_file, "file")):
        for field in dataclasses.fields(params):
            np.testing.assert_array_equal(
                np.asarray(getattr(loaded, field.name)), np.asarray(getattr(params, field.name)),
                err_msg=f"{type(params).__name__}.{field.name} after YAML round trip ({how})",
            )


def test_yaml_partial_override_keeps_other_defaults():
    loaded = load_params(PinchGraspParams, data="mu: 0.2\nobject_size: [0.1, 0.08]\n")
    assert loaded.mu == 0.2
    np.testing.assert_array_equal(loaded.object_size, [0.1, 0.08])
    assert loaded.object_mass == TABLE_4_2["object_mass"]


def test_yaml_child_name():
    data = "pinch:\n  spring_load: -8.0\n"
    assert load_params(PinchGraspParams, data=data, child_name="pinch").spring_load == -8.0


@pytest.mark.parametrize(
    "schema, data, key",
    [
        (PinchGraspParams, "object_mas: 0.05\n", "object_mas"),
        (ArmLimits, "velocity_limit: [1, 2, 3]\n", "velocity_limit"),
        (SpringGraspParams, "mu: 0.2\nstiffness_3: [[1, 0], [0, 1]]\n", "stiffness_3"),
    ],
)
def test_yaml_unknown_key_raises_naming_it(schema, data, key):
    # Checked before pydrake's loader: a ValueError naming the key and the valid fields.
    with pytest.raises(ValueError, match=f"'{key}' is not a field of {schema.__name__}"):
        load_params(schema, data=data)


def test_load_params_needs_exactly_one_source():
    with pytest.raises(ValueError, match="exactly one"):
        load_params(PinchGraspParams)
    with pytest.raises(ValueError, match="exactly one"):
        load_params(PinchGraspParams, data="mu: 0.2", filename="x.yaml")


@pytest.mark.parametrize(
    "schema, data, field",
    [
        (PinchGraspParams, "object_size: [0.1, 0.2, 0.3]", "object_size"),
        (PinchGraspParams, "link_lengths: [[0.5, 0.3, 0.2]]", "link_lengths"),
        (PinchGraspParams, "object_mass: -0.1", "object_mass"),
        (PinchGraspParams, "mu: .nan", "mu"),
        (SpringGraspParams, "stiffness_1: [[1, 2], [2, 1]]", "stiffness_1"),
        (SpringGraspParams, "rest_point_2: [0.1]", "rest_point_2"),
        (ArmLimits, "velocity_min: [3, -5, -20]", "velocity_min"),
        (ArmLimits, "position_max: [2.6, 3.1]", "position_max"),
    ],
)
def test_yaml_bad_values_raise_value_error(schema, data, field):
    with pytest.raises(ValueError, match=field):
        load_params(schema, data=data)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(object_mass=0.0), "object_mass"),
        (dict(object_mass=-1.0), "object_mass"),
        (dict(object_inertia=0.0), "object_inertia"),
        (dict(patch_radius=-0.01), "patch_radius"),
        (dict(gripper_arm_length=0.0), "gripper_arm_length"),
        (dict(spring_location=0.0), "spring_location"),
        (dict(spring_location=0.2), "spring_location"),  # beyond the arm length L = 0.17 m
        (dict(mu=0.0), "mu"),
        (dict(gravity=-9.8), "gravity"),
        (dict(spring_load=0.0), "spring_load"),  # must press (negative, thesis sign)
        (dict(plane_tilt=np.pi / 2), "plane_tilt"),
        (dict(object_size=np.array([0.12, 0.0])), "object_size"),
        (dict(object_size=np.array([0.12, 0.09, 0.01])), "object_size"),
        (dict(link_lengths=np.array([0.5, -0.3, 0.2])), "link_lengths"),
        (dict(link_lengths=np.array([0.5, 0.3])), "link_lengths"),
        (dict(object_size=np.array([np.inf, 0.09])), "object_size"),
    ],
)
def test_pinch_params_validation(kwargs, field):
    with pytest.raises(ValueError, match=field):
        PinchGraspParams(**kwargs)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(velocity_min=np.array([-2.0, 5.0, -20.0])), "velocity_min"),  # min == max
        (dict(acceleration_max=np.array([12.0, -90.0, 100.0])), "acceleration_min"),
        (dict(position_min=np.array([3.0, -0.9, -1.6])), "position_min"),
        (dict(velocity_max=np.array([2.0, 5.0])), "velocity_max"),
        (dict(velocity_min=np.array([0.5, -5.0, -20.0])), "velocity"),  # cannot stop
        (dict(acceleration_min=np.array([-12.0, np.nan, -100.0])), "acceleration_min"),
    ],
)
def test_arm_limits_validation(kwargs, field):
    with pytest.raises(ValueError, match=field):
        ArmLimits(**kwargs)


def test_arm_limits_scaled():
    half = ArmLimits().scaled(0.5)
    np.testing.assert_array_equal(half.velocity_max, [1.0, 2.5, 10.0])
    np.testing.assert_array_equal(half.acceleration_min, [-6.0, -40.0, -50.0])
    np.testing.assert_array_equal(half.position_max, TABLE_4_1["position_max"])
    with pytest.raises(ValueError, match="factor"):
        ArmLimits().scaled(1.5)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(stiffness_1=np.array([[1.0, 2.0], [2.0, 1.0]])), "stiffness_1"),  # indefinite
        (dict(stiffness_2=np.array([[100.0, 0.0], [0.0, 0.0]])), "stiffness_2"),  # singular
        (dict(stiffness_2=np.array([[100.0, 30.0], [0.0, 100.0]])), "stiffness_2"),  # asym.
        (dict(stiffness_1=np.eye(3)), "stiffness_1"),
        (dict(rest_point_1=np.array([0.0, 0.0, 0.0])), "rest_point_1"),
        (dict(mu=-0.1), "mu"),
    ],
)
def test_spring_params_validation(kwargs, field):
    with pytest.raises(ValueError, match=field):
        SpringGraspParams(**kwargs)
