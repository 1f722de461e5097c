"""Simulator and scene set-up shared by the stations."""

from __future__ import annotations

from pydrake.geometry import CollisionFilterDeclaration, GeometrySet, SceneGraph
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator

__all__ = ["create_simulator", "exclude_collisions_within"]


def exclude_collisions_within(plant: MultibodyPlant, scene_graph: SceneGraph,
                              instances) -> None:
    """Exclude collisions among all bodies of the model ``instances`` (the robot's own
    links and hand), so that only the manipulated object collides with them."""
    geometries = GeometrySet()
    for instance in instances:
        for index in plant.GetBodyIndices(instance):
            geometries.Add(plant.GetCollisionGeometriesForBody(plant.get_body(index)))
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(geometries))


def create_simulator(diagram, controller=None) -> Simulator:
    """A simulator on a fresh default context of ``diagram``, as fast as possible (no
    real-time pacing), with ``controller.prime(context)`` applied first when given (it
    writes the controller's initial reference into the context)."""
    simulator = Simulator(diagram)
    simulator.set_target_realtime_rate(0.0)
    if controller is not None:
        controller.prime(simulator.get_mutable_context())
    simulator.Initialize()
    return simulator
