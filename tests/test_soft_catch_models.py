"""Tests of the soft-catch models (models/palm_board.sdf, models/ball.sdf) and their contact."""

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_slide.resources import models_dir
from hardware_sim.common.models import make_parser
from hardware_sim.soft_catch import models
from hardware_sim.soft_catch.scenario import SoftCatchScenario


def test_committed_model_files_are_the_generator_output():
    for name, text in models.generate_models().items():
        assert (models_dir() / name).read_text() == text, \
            f"models/{name} differs: rerun python -m hardware_sim.regenerate_models"


@pytest.mark.parametrize("url, mass", [(models.PALM_URL, models.BOARD_MASS + 0.08),
                                       (models.BALL_URL, models.BALL_MASS)])
def test_models_load_with_valid_inertias(url, mass):
    plant = MultibodyPlant(0.001)
    (instance,) = make_parser(plant).AddModelsFromUrl(url)
    plant.Finalize()
    (index,) = plant.GetBodyIndices(instance)
    body = plant.get_body(index)
    assert body.default_spatial_inertia().IsPhysicallyValid()
    assert body.default_mass() == pytest.approx(mass, rel=1e-12)
    assert models.BALL_DIAMETER == pytest.approx(2.5 * 0.0254)  # Sec. 3.4
    assert models.BOARD_SIZE == pytest.approx(0.3048)  # 1 ft


def _board_and_ball(tilt_deg: float, drop: float):
    """A fixed board tilted about y and the ball ``drop`` above its centre (the
    soft-catch scenario's plant configuration)."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(SoftCatchScenario().plant_config, builder)
    parser = make_parser(plant)
    (palm,) = parser.AddModelsFromUrl(models.PALM_URL)
    (ball,) = parser.AddModelsFromUrl(models.BALL_URL)
    R = RollPitchYaw(0.0, math.radians(tilt_deg), 0.0)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("palm_board", palm),
                     RigidTransform(R, [0.0, 0.0, 1.0]))
    plant.Finalize()
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    surface = plant.GetFrameByName("palm_surface", palm).CalcPoseInWorld(context)
    normal = surface.rotation().col(2)
    body = plant.GetBodyByName("ball", ball)
    start = surface.translation() + (models.BALL_RADIUS + drop) * normal
    plant.SetFreeBodyPose(context, body, RigidTransform(start))
    simulator.Initialize()

    def run(duration: float):
        """(t, gap to the surface along the normal, position) every 1 ms."""
        rows = []
        t = simulator.get_context().get_time()
        for _ in range(int(round(duration / 0.001))):
            t += 0.001
            simulator.AdvanceTo(t)
            p = body.EvalPoseInWorld(context).translation()
            rows.append((t, (p - surface.translation()) @ normal - models.BALL_RADIUS, p))
        return rows

    return run, surface, normal


@pytest.mark.slow
def test_ball_rests_on_the_level_board_without_chattering():
    run, _, _ = _board_and_ball(0.0, 0.0)
    rows = run(0.5)
    gaps = np.array([g for _, g, _ in rows[-200:]])
    # Compliant sphere on a rigid plane: F = pi E delta^2 gives 0.56 mm under the ball's
    # weight; the 10 mm tetrahedral mesh of the ball's pressure field sinks it 0.77 mm.
    assert 0.3e-3 < -gaps.mean() < 1.5e-3
    assert gaps.std() < 1e-6, "the resting ball chatters"


@pytest.mark.slow
def test_ball_rolls_down_the_tilted_board_in_contact():
    tilt = 8.0
    run, surface, normal = _board_and_ball(tilt, 0.0)
    rows = run(0.5)
    gaps = np.array([g for _, g, _ in rows[100:]])
    assert np.all((gaps < 0.0) & (gaps > -2e-3)), "the ball left or sank into the board"
    # Rolling without slipping: a = g sin(theta) / (1 + I / (m r^2)) along the slope.
    t = np.array([r[0] for r in rows[100:]])
    down = np.array([1.0, 0.0, 0.0]) - normal[0] * normal
    down /= np.linalg.norm(down)
    s = np.array([r[2] @ down for r in rows[100:]])
    a = 2.0 * np.polyfit(t, s, 2)[0]
    k = models.BALL_INERTIA / (models.BALL_MASS * models.BALL_RADIUS**2)
    expected = 9.81 * math.sin(math.radians(tilt)) / (1.0 + k)
    assert abs(a) == pytest.approx(expected, rel=0.1)


@pytest.mark.slow
def test_ball_bounces_like_a_damped_pressure_ball():
    drop = 0.46  # impact at 3 m/s
    run, _, _ = _board_and_ball(0.0, drop)
    rows = run(0.8)
    gaps = np.array([g for _, g, _ in rows])
    first = int(np.argmax(gaps < 0.0))
    restitution = math.sqrt(max(gaps[first:].max(), 0.0) / drop)
    # Measured 0.50 (module docstring): the 1 ms lagged step dissipates on its own.
    assert 0.35 < restitution < 0.65
