"""The replay camera framing (hardware_sim/common/meshcat.py), without a browser."""

import math

import numpy as np
import pytest
from pydrake.geometry import Meshcat

from hardware_sim.common.meshcat import MESHCAT_FOV_DEG, frame_camera


@pytest.fixture(scope="module")
def meshcat():
    return Meshcat()


def test_every_point_and_its_pad_lies_inside_the_field_of_view(meshcat):
    rng = np.random.default_rng(3)
    for _ in range(20):
        points = rng.normal([0.8, 0.0, 1.0], 0.2, size=(30, 3))
        direction = rng.normal(size=3)
        pad = 0.05
        camera, target = frame_camera(meshcat, points, view_direction=direction, pad=pad)
        view = (target - camera) / np.linalg.norm(target - camera)
        np.testing.assert_allclose(np.cross(view, -direction / np.linalg.norm(direction)),
                                   0.0, atol=1e-12, err_msg="camera not on the view ray")
        for p in points:
            to_p = p - camera
            distance = np.linalg.norm(to_p)
            # The angle to the point plus the angle the pad sphere subtends round it.
            angle = math.acos(np.clip(to_p @ view / distance, -1, 1)) + math.asin(pad / distance)
            assert angle <= math.radians(0.5 * MESHCAT_FOV_DEG) + 1e-9, \
                f"point {p} ({math.degrees(angle):.1f} deg off axis) is outside the view"


def test_one_point_is_looked_at_from_a_short_distance(meshcat):
    camera, target = frame_camera(meshcat, [0.9, -0.1, 0.9], pad=0.1, margin=1.0)
    np.testing.assert_allclose(target, [0.9, -0.1, 0.9], err_msg="target is not the point")
    expected = 0.1 / math.sin(math.radians(0.5 * MESHCAT_FOV_DEG))
    assert np.linalg.norm(camera - target) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("kwargs, message", [
    ({"points": np.zeros((0, 3))}, "points: shape"),
    ({"points": np.zeros((4, 2))}, "points: shape"),
    ({"points": [np.nan, 0.0, 0.0]}, "points: 1 entries are not finite"),
    ({"points": [0.0, 0.0, 0.0], "view_direction": (0.0, 0.0, 0.0)}, "view_direction"),
    ({"points": [0.0, 0.0, 0.0], "pad": -0.1}, "pad = -0.1 breaks"),
    ({"points": [0.0, 0.0, 0.0], "margin": 0.5}, "margin = 0.5 breaks"),
])
def test_bad_input_names_the_argument(meshcat, kwargs, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        frame_camera(meshcat, **kwargs)
