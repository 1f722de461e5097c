"""The extruded object of Sec. 5.7 (our definition): geometry, normals, dn/dp, distances."""

import numpy as np
import pytest
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

from drake_slide.extruded_object import ExtrudedObject
from drake_slide.params import dump_params, load_params

# Central differences with step 1e-6 m on the smooth sides: error ~1e-10 relative.
FD_STEP = 1e-6
FD_RTOL = 1e-6
# Thesis' travel distances S -> G are quoted to 0.1 mm; our flares are rounded to 1e-3 /m.
TRAVEL_ATOL = 0.05e-3
HEIGHTS = [0.02, 0.055, 0.1, 0.13, 0.169, 0.195]


@pytest.mark.parametrize("finger", [1, 2])
@pytest.mark.parametrize("y", HEIGHTS)
def test_normal_is_unit_inward_and_perpendicular(finger, y):
    obj = ExtrudedObject()
    n = obj.normal(finger, y)
    tangent = (obj.contact_point(finger, y + FD_STEP) - obj.contact_point(finger, y - FD_STEP))
    np.testing.assert_allclose(np.linalg.norm(n), 1.0, atol=1e-12, err_msg="unit normal")
    np.testing.assert_allclose(n @ tangent / np.linalg.norm(tangent), 0.0, atol=1e-9,
                               err_msg="normal perpendicular to the side")
    inside = obj.contact_point(finger, y) + 1e-3 * n
    x_left, x_right = obj.side_x(1, y), obj.side_x(2, y)
    assert x_left < inside[0] < x_right, "the normal points into the object (Eq. 5.2)"
    np.testing.assert_allclose(obj.tangent_down(finger, y) @ n, 0.0, atol=1e-12,
                               err_msg="sliding tangent is tangential")
    assert obj.tangent_down(finger, y)[1] < 0


@pytest.mark.parametrize("finger", [1, 2])
@pytest.mark.parametrize("y", HEIGHTS)
def test_normal_derivative_matches_finite_differences(finger, y):
    """dn/dy and dn^B/dp^B applied to the surface tangent, against central differences."""
    obj = ExtrudedObject()
    numeric = (obj.normal(finger, y + FD_STEP) - obj.normal(finger, y - FD_STEP)) / (2 * FD_STEP)
    np.testing.assert_allclose(obj.normal_y_derivative(finger, y), numeric, rtol=FD_RTOL,
                               atol=1e-9, err_msg="dn/dy")
    tangent = np.array([obj.side_slope(finger, y), 1.0])  # dp/dy along the side
    np.testing.assert_allclose(obj.normal_jacobian_B(finger, y) @ tangent, numeric,
                               rtol=FD_RTOL, atol=1e-9, err_msg="dn/dp^B along the surface")
    slope = (obj.side_x(finger, y + FD_STEP) - obj.side_x(finger, y - FD_STEP)) / (2 * FD_STEP)
    np.testing.assert_allclose(obj.side_slope(finger, y), slope, rtol=FD_RTOL, atol=1e-9,
                               err_msg="dx/dy")


def test_geometry_accepts_autodiff():
    """The planners differentiate the geometry with AutoDiffXd: gradients match dn/dy."""
    obj = ExtrudedObject()
    y = InitializeAutoDiff(np.array([0.07, 0.15]))[:, 0]
    for finger in (1, 2):
        n = obj.normal(finger, y)
        values = ExtractValue(n.ravel()).reshape(n.shape)
        np.testing.assert_allclose(values, obj.normal(finger, np.array([0.07, 0.15])),
                                   rtol=1e-14, err_msg="AutoDiff value")
        grad = ExtractGradient(n.ravel()).reshape(2, 2, 2)  # [sample, coordinate, variable]
        for k, yk in enumerate((0.07, 0.15)):
            np.testing.assert_allclose(grad[k, :, k], obj.normal_y_derivative(finger, yk),
                                       rtol=1e-12, err_msg="AutoDiff dn/dy")


def test_batched_geometry_matches_per_finger_methods():
    obj = ExtrudedObject()
    heights = np.array([[0.06, 0.18], [0.12, 0.03]])
    points, normals, dn = obj.contact_geometry(heights)
    for i in range(2):
        np.testing.assert_allclose(points[:, i], obj.contact_point(i + 1, heights[:, i]),
                                   rtol=1e-14, err_msg="points")
        np.testing.assert_allclose(normals[:, i], obj.normal(i + 1, heights[:, i]),
                                   rtol=1e-14, err_msg="normals")
        np.testing.assert_allclose(dn[:, i], obj.normal_y_derivative(i + 1, heights[:, i]),
                                   rtol=1e-12, err_msg="dn/dy")


def test_travel_distances_match_the_thesis():
    """S -> G along the sides: 114.2 mm and 136.3 mm (Sec. 5.7.3.2)."""
    obj = ExtrudedObject()
    start, goal = (0.1684, 0.169), (0.055, 0.035)
    np.testing.assert_allclose(obj.arc_length(1, start[0], goal[0]), 0.1142, atol=TRAVEL_ATOL,
                               err_msg="finger 1 travel")
    np.testing.assert_allclose(obj.arc_length(2, start[1], goal[1]), 0.1363, atol=TRAVEL_ATOL,
                               err_msg="finger 2 travel")
    for finger, (a, b) in ((1, (goal[0], start[0])), (2, (goal[1], start[1]))):
        y = np.linspace(a, b, 20001)
        numeric = np.trapezoid(np.sqrt(1 + obj.side_slope(finger, y) ** 2), y)
        np.testing.assert_allclose(obj.arc_length(finger, a, b), numeric, rtol=1e-8,
                                   err_msg="closed-form arc length")


def test_centroid_and_area_of_the_outline():
    obj = ExtrudedObject()
    assert obj.area() > 0
    com = obj.center_of_mass()
    left, right = obj.base_half_widths()
    assert -left < com[0] < right and 0 < com[1] < obj.side_height
    # A uniform-width box (no flare, flat cap) has its centroid at half height.
    box = ExtrudedObject(left_flare=0.0, right_flare=0.0, cap_height=1e-9)
    np.testing.assert_allclose(box.center_of_mass(), [0.0, box.side_height / 2], atol=1e-6,
                               err_msg="box centroid")
    np.testing.assert_allclose(box.area(), 2 * box.waist_half_width * box.side_height,
                               rtol=1e-6, err_msg="box area")


def test_external_contacts_are_the_base_ends():
    obj = ExtrudedObject()
    points, normals = obj.external_contacts()
    np.testing.assert_allclose(points[:, 1], 0.0, err_msg="on the table")
    np.testing.assert_allclose(points[:, 0], [obj.side_x(1, 0.0), obj.side_x(2, 0.0)],
                               err_msg="base ends")
    np.testing.assert_allclose(normals, [[0.0, 1.0], [0.0, 1.0]], err_msg="table normal")


def test_yaml_round_trip_and_validation():
    obj = ExtrudedObject(waist_height=0.12)
    again = load_params(ExtrudedObject, data=dump_params(obj))
    assert again == obj
    with pytest.raises(ValueError, match="waist_half_width"):
        ExtrudedObject(waist_half_width=-0.01)
    with pytest.raises(ValueError, match="finger"):
        obj.normal(3, 0.1)


@pytest.mark.parametrize("y", [-0.01, 0.001, 0.25, float("nan")])
def test_contact_heights_off_the_side_are_rejected(y):
    with pytest.raises(ValueError, match="y_f1"):
        ExtrudedObject().check_contact_height(1, y)
