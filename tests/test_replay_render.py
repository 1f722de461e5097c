"""The saved Meshcat replays open on the hand and the object (issue 10, item 3).

Each station writes a short replay (``replay.html``, Meshcat's ``StaticHtml``) with its
camera framed by ``hardware_sim.common.meshcat``; the page is rendered in headless
Chromium (SwiftShader WebGL) to a PNG. Before writing, the test paints the hand's
geometry pure green and the object's pure magenta (``meshcat.SetProperty(path, "color",
...)``; no other geometry in the scenes has those hues) and then counts the pixels of each
hue in the central part of the picture: a blank page, a page whose WebGL failed, or a
camera that shows the whole arm from afar (Meshcat's default, measured below) fails.

Measured on a 640 x 480 render (percent of the whole picture, in the central box):
pinch station gripper 2.05, plate 0.97; soft catch (0.65 s) palm 3.2, ball 0.16. The same
scenes with Meshcat's default camera (no framing; soft catch run 0.75 s): gripper 0.009,
plate 0.004, palm 0.016, ball 0.013. The thresholds sit between (hand 0.5, plate 0.3,
ball 0.04).
"""

import os
import shutil
import signal
import subprocess

import numpy as np
import pytest
from matplotlib.colors import rgb_to_hsv
from matplotlib.image import imread
from pydrake.geometry import Meshcat

from hardware_sim.common.meshcat import geometry_paths, write_replay
from hardware_sim.pinch.scenario import load_scenario
from hardware_sim.pinch.station import run
from hardware_sim.soft_catch.scenario import load_soft_catch_scenario
from hardware_sim.soft_catch.station import build_soft_catch_station, simulate_soft_catch
from hardware_sim.spring.scenario import load_spring_scenario
from hardware_sim.spring.station import run_spring_station

CHROMIUM = shutil.which("chromium")
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (Debian package "
                       "'chromium'; .ci/run installs it with apt when run as root)"),
]

WIDTH, HEIGHT = 640, 480
# The central box: the middle 70 % of the width and of the height.
CENTRAL = 0.7
GREEN = (0.0, 1.0, 0.0, 1.0)
MAGENTA = (1.0, 0.0, 1.0, 1.0)


def _render(html, png, tmp_path) -> np.ndarray:
    """Render ``html`` in headless Chromium to ``png``; the picture as RGB in [0, 1].

    Chromium 156's headless screenshot with ``--virtual-time-budget`` hangs now and then
    before it draws (measured on this 2-core machine on the soft-catch page: 4 of 14 runs
    never wrote the picture in 60 s, the others took 2-5 s; it failed a CI run).
    ``--run-all-compositor-stages-before-draw`` made 22 of 22 runs finish; as a second
    guard an attempt that has not finished in 45 s is killed (with its child processes)
    and run again with a fresh profile, at most three attempts.
    """
    failures = []
    for attempt in range(3):
        png.unlink(missing_ok=True)
        profile = tmp_path / f"chromium-profile-{png.stem}-{attempt}"
        command = [
            CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
            "--no-first-run", "--disable-background-networking",
            "--disable-component-update", "--disable-sync", "--use-gl=swiftshader",
            "--enable-unsafe-swiftshader", "--run-all-compositor-stages-before-draw",
            f"--user-data-dir={profile}", "--virtual-time-budget=3000",
            f"--window-size={WIDTH},{HEIGHT}", "--hide-scrollbars", f"--screenshot={png}",
            html.resolve().as_uri(),
        ]
        process = subprocess.Popen(command, stdout=subprocess.DEVNULL,
                                   stderr=subprocess.PIPE, text=True,
                                   start_new_session=True)
        try:
            _, stderr = process.communicate(timeout=45)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.communicate()
            failures.append(f"attempt {attempt + 1}: no picture after 45 s")
            continue
        if process.returncode == 0 and png.exists():
            break
        failures.append(f"attempt {attempt + 1}: exit {process.returncode}: "
                        f"{stderr[-1500:]}")
    else:
        pytest.fail("chromium did not render the replay: " + "; ".join(failures))
    image = imread(png)
    assert image.shape[:2] == (HEIGHT, WIDTH), f"screenshot is {image.shape}"
    return image[..., :3].astype(float)


def _hue_masks(rgb: np.ndarray) -> dict[str, np.ndarray]:
    """Pixels of the painted hues (shaded by the scene's lights, so by hue: the grey
    background and the white and black arm have saturation < 0.15)."""
    hsv = rgb_to_hsv(np.clip(rgb, 0.0, 1.0))
    hue, coloured = 360.0 * hsv[..., 0], (hsv[..., 1] > 0.3) & (hsv[..., 2] > 0.15)
    return {"green": coloured & (np.abs(hue - 120.0) < 35.0),
            "magenta": coloured & (np.abs(hue - 300.0) < 35.0)}


def _central(mask: np.ndarray) -> float:
    """Fraction of the whole picture covered by ``mask`` inside the central box."""
    h, w = mask.shape
    dy, dx = int(0.5 * (1 - CENTRAL) * h), int(0.5 * (1 - CENTRAL) * w)
    return float(mask[dy:h - dy, dx:w - dx].sum()) / mask.size


def _paint(meshcat, plant, scene_graph, hand, obj) -> None:
    for model, colour in ((hand, GREEN), (obj, MAGENTA)):
        for path in geometry_paths(meshcat, plant, scene_graph, model):
            meshcat.SetProperty(path, "color", list(colour))


def _check_render(rgb, *, name, hand_min, object_min) -> None:
    grey = rgb.mean(axis=2)
    assert grey.std() > 0.03, f"{name}: the page is blank (grey-level std {grey.std():.4f})"
    masks = _hue_masks(rgb)
    hand, obj = _central(masks["green"]), _central(masks["magenta"])
    assert hand >= hand_min, (f"{name}: the hand covers {100 * hand:.3f} % of the picture in "
                              f"the central box, below {100 * hand_min:g} %: not in view")
    assert obj >= object_min, (f"{name}: the object covers {100 * obj:.3f} % of the picture "
                               f"in the central box, below {100 * object_min:g} %: not in view")


def test_pinch_replay_opens_on_the_gripper_and_the_plate(tmp_path):
    html = tmp_path / "pinch" / "replay.html"
    scenario = load_scenario(scenario_text="{simulation_duration: 0.05, visualization: "
                             f"{{replay_html: '{html}'}}}}")
    meshcat = Meshcat()
    station, simulator = run(scenario=scenario, meshcat=meshcat)
    camera, target = station.frame_replay_camera(simulator.get_context())
    pad = station.hand_frame.CalcPoseInWorld(
        station.plant_context(simulator.get_context())).translation()
    assert np.linalg.norm(target - pad) < 0.15, "the camera does not look at the pads"
    assert np.linalg.norm(camera - target) < 1.0, "the camera is not close to the hand"
    _paint(meshcat, station.plant, station.scene_graph, station.models.gripper,
           station.models.object)
    write_replay(meshcat, html)
    rgb = _render(html, tmp_path / "pinch.png", tmp_path)
    _check_render(rgb, name="pinch replay", hand_min=0.005, object_min=0.003)


def test_soft_catch_replay_opens_on_the_palm_and_the_ball(tmp_path):
    html = tmp_path / "catch" / "replay.html"
    # Through the first contact (0.57 s) and the start of the palming.
    scenario = load_soft_catch_scenario(scenario_text="{simulation_duration: 0.65}")
    meshcat = Meshcat()
    station = build_soft_catch_station(scenario=scenario, meshcat=meshcat)
    result = simulate_soft_catch(station)
    assert np.isfinite(result.contact_time), "the ball never reached the palm"
    _paint(meshcat, station.plant, station.scene_graph, station.models.palm,
           station.models.ball)
    write_replay(meshcat, html)
    rgb = _render(html, tmp_path / "catch.png", tmp_path)
    _check_render(rgb, name="soft-catch replay", hand_min=0.005, object_min=0.0004)


def test_spring_replay_opens_on_the_hand_and_the_object(tmp_path):
    html = tmp_path / "spring" / "replay.html"
    scenario = load_spring_scenario(scenario_text="{simulation_duration: 0.05}")
    meshcat = Meshcat()
    station, simulator = run_spring_station(scenario=scenario, meshcat=meshcat)
    camera, target = station.frame_replay_camera(simulator.get_context())
    obj = station.plant.GetBodyByName("extruded_object", station.models.object)
    centre = obj.EvalPoseInWorld(station.plant.GetMyContextFromRoot(
        simulator.get_context())).translation()
    assert np.linalg.norm(target - centre) < 0.2, "the camera does not look at the object"
    assert np.linalg.norm(camera - target) < 1.5, "the camera is not close to the hand"
    _paint(meshcat, station.plant, station.scene_graph, station.models.hand,
           station.models.object)
    write_replay(meshcat, html)
    rgb = _render(html, tmp_path / "spring.png", tmp_path)
    _check_render(rgb, name="spring replay", hand_min=0.005, object_min=0.003)
