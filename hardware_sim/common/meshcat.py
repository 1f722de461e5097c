"""Meshcat for every station: the visualizer, the camera framing and the saved HTML replay.

A recorded station run is saved with :func:`write_replay` (Meshcat's self-contained
``StaticHtml``). Meshcat's default camera looks at the world origin from a few metres
away, which shows the whole WAM small and the hand and object as a few pixels; the
stations therefore call :func:`frame_camera` (or :func:`frame_trajectories`) with the
positions the hand and the object took during the run before writing the replay, so that
the page opens on them. The camera pose is part of Meshcat's scene state, so it is
stored in the HTML (and moves a live browser's view too).

A station with a ``plant_state`` logger frames its run like this (after
``PublishRecording``, before ``write_replay``)::

    states = station.loggers["plant_state"].FindLog(root_context).data()
    frame_trajectories(meshcat, plant, states, [fingertip_1, fingertip_2, object_body],
                       pad=0.06, view_direction=(1.0, -0.4, 0.5))
    write_replay(meshcat, out_dir / "replay.html")

or, with positions it already has (any (N, 3) array, world frame, metres)::

    frame_camera(meshcat, np.vstack([hand_positions, object_positions]), pad=0.06)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.multibody.tree import ModelInstanceIndex

from drake_slide.atomic import atomic_path

__all__ = [
    "DEFAULT_VIEW_DIRECTION",
    "MESHCAT_FOV_DEG",
    "add_meshcat",
    "frame_camera",
    "frame_positions",
    "frame_trajectories",
    "geometry_paths",
    "write_replay",
]

# Meshcat's default perspective camera: vertical field of view [deg].
MESHCAT_FOV_DEG = 75.0
# From the target towards the camera, in the world (z up): in front of and above the
# hand, looking back towards the WAM's base at about 35 deg down.
DEFAULT_VIEW_DIRECTION = (1.0, -1.2, 1.1)


def add_meshcat(builder, scene_graph, meshcat: Meshcat | None, visual):
    """Add a MeshcatVisualizer (illustration role) when ``meshcat`` is given or ``visual``
    (a scenario's visualization config: ``meshcat``, ``replay_html``,
    ``publish_period``) asks for one; returns (meshcat, visualizer), both None if not."""
    if meshcat is None and (visual.meshcat or visual.replay_html):
        meshcat = Meshcat()
    if meshcat is None:
        return None, None
    visualizer = MeshcatVisualizer.AddToBuilder(
        builder, scene_graph, meshcat,
        MeshcatVisualizerParams(publish_period=visual.publish_period, role=Role.kIllustration))
    return meshcat, visualizer


def write_replay(meshcat: Meshcat, path: str | Path) -> Path:
    """Write Meshcat's self-contained HTML replay to ``path`` atomically (with the camera
    as last set, e.g. by :func:`frame_camera`)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(meshcat.StaticHtml())
    return path


def frame_camera(meshcat: Meshcat, points, *, view_direction=DEFAULT_VIEW_DIRECTION,
                 pad: float = 0.05, margin: float = 1.25, fov_deg: float = MESHCAT_FOV_DEG
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Point Meshcat's camera at ``points`` (world, z up; shape (3,) or (N, 3)) [m].

    The target T is the centre of the points' bounding box; the camera sits on the ray
    from T along ``view_direction``, at the distance where a sphere of radius
    ``margin * (r + pad)`` about T just fills the vertical field of view ``fov_deg``
    (r: the points' largest distance from T; ``pad`` [m] covers the size of the bodies
    round the tracked points). Returns (camera, target) in the world [m]. Bad input
    raises a one-line ``ValueError`` naming the argument.
    """
    p = np.asarray(points, dtype=float)
    if p.ndim == 1:
        p = p.reshape(1, -1)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] == 0:
        raise ValueError(f"points: shape {np.shape(points)} is not (3,) or (N, 3) with N >= 1")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"points: {int(np.sum(~np.isfinite(p)))} entries are not finite")
    direction = np.asarray(view_direction, dtype=float)
    norm = float(np.linalg.norm(direction)) if direction.shape == (3,) else math.nan
    if not norm > 1e-9:
        raise ValueError(f"view_direction = {view_direction!r} must be a non-zero 3-vector")
    if not pad >= 0.0:
        raise ValueError(f"pad = {pad!r} breaks 'pad >= 0 m'")
    if not margin >= 1.0:
        raise ValueError(f"margin = {margin!r} breaks 'margin >= 1'")
    if not 1.0 <= fov_deg <= 170.0:
        raise ValueError(f"fov_deg = {fov_deg!r} breaks '1 <= fov_deg <= 170'")
    target = 0.5 * (p.min(axis=0) + p.max(axis=0))
    radius = margin * (float(np.max(np.linalg.norm(p - target, axis=1))) + pad)
    radius = max(radius, 1e-3)
    distance = radius / math.sin(math.radians(0.5 * fov_deg))
    camera = target + distance * direction / norm
    meshcat.SetCameraPose(camera, target)
    return camera, target


def frame_positions(plant, states, frames: Sequence, *, samples: int = 200) -> np.ndarray:
    """World positions [m] of ``frames`` (Frame or Body objects of ``plant``) at up to
    ``samples`` columns, evenly spread, of ``states`` (a logged plant state: the rows are
    the plant's positions, then optionally its velocities). Shape (K * len(frames), 3)."""
    data = np.asarray(states, dtype=float)
    nq = plant.num_positions()
    if data.ndim != 2 or data.shape[0] < nq or data.shape[1] == 0:
        raise ValueError(f"states: shape {data.shape} has fewer than nq = {nq} rows or no "
                         "columns")
    if samples < 1:
        raise ValueError(f"samples = {samples} breaks 'samples >= 1'")
    frames = [f.body_frame() if hasattr(f, "body_frame") else f for f in frames]
    columns = np.unique(np.linspace(0, data.shape[1] - 1, min(samples, data.shape[1]))
                        .round().astype(int))
    context = plant.CreateDefaultContext()
    out = []
    for k in columns:
        plant.SetPositions(context, data[:nq, k])
        out.extend(f.CalcPoseInWorld(context).translation() for f in frames)
    return np.array(out)


def frame_trajectories(meshcat: Meshcat, plant, states, frames: Sequence, *,
                       samples: int = 200, **camera) -> tuple[np.ndarray, np.ndarray]:
    """:func:`frame_camera` on the positions that ``frames`` took over ``states`` (see
    :func:`frame_positions`); ``camera`` is passed on (``view_direction``, ``pad``, ...)."""
    return frame_camera(meshcat, frame_positions(plant, states, frames, samples=samples),
                        **camera)


def geometry_paths(meshcat: Meshcat, plant, scene_graph, model_instance: ModelInstanceIndex,
                   *, prefix: str = "visualizer") -> list[str]:
    """The Meshcat paths of the illustration geometries of ``model_instance``'s bodies as
    :func:`add_meshcat`'s visualizer draws them (``<prefix>/<frame>/<geometry>``, Drake's
    ``::`` scopes as ``/``), e.g. to colour or hide them with ``meshcat.SetProperty``.
    Raises ``ValueError`` for a path Meshcat does not have (nothing published yet)."""
    inspector = scene_graph.model_inspector()
    paths = []
    for body in plant.GetBodyIndices(model_instance):
        frame = plant.GetBodyFrameIdOrThrow(body)
        frame_path = inspector.GetName(frame).replace("::", "/")
        for geometry in inspector.GetGeometries(frame, Role.kIllustration):
            path = f"{prefix}/{frame_path}/{inspector.GetName(geometry).replace('::', '/')}"
            if not meshcat.HasPath(path):
                raise ValueError(f"model_instance: Meshcat has no path {path!r} (publish the "
                                 "diagram first)")
            paths.append(path)
    return paths
