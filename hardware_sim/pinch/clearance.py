"""Object-to-arm clearance of a planned motion, checked before simulating.

The planner's 3R model knows the arm's joint limits and reach but not its volume: a
plan may fold the elbow until the plate, held 0.287 m beyond the wrist, passes through
the WAM's shoulder or upper arm (measured: with the planner's default elbow band,
starts within +-3 mm, +-3 deg of the thesis start are planned with joint 4 at 2.7-3.0
rad and the plate 7 cm inside the upper arm). On the station that knocks the object out
of the grasp (the first plan of an earlier planner version did: the object hit
``wam_link1`` during the approach and left the pads 6 s in). :class:`ClearanceChecker` poses the
station's own plant and scene graph (a private context) at sampled arm configurations
with the object where the plan puts it, and asks SceneGraph for the signed distances
between the object's collision geometry and the WAM links'.
"""

from __future__ import annotations

import math

import numpy as np

from hardware_sim.common.models import planar_wam_positions
from hardware_sim.pinch.station import Station, object_pose_in_grasp

__all__ = ["ClearanceChecker"]


class ClearanceChecker:
    """Signed distance between the object and the WAM's links for given poses."""

    def __init__(self, station: Station):
        plant = station.plant
        self._plant = plant
        self._context = station.diagram.CreateDefaultContext()
        self._plant_context = plant.GetMyMutableContextFromRoot(self._context)
        self._query_port = station.scene_graph.get_query_output_port()
        self._scene_context = station.scene_graph.GetMyContextFromRoot(self._context)
        self._wam = station.models.wam
        self._object_body = station.object_body
        self._pad = station.hand_frame
        # plan_closest results by plan (identity), so a plan is checked once however many
        # users (the station planner, the executor) ask.
        self._plan_cache: dict = {}
        self._object_geometries = set(plant.GetCollisionGeometriesForBody(self._object_body))
        self._arm_geometries = {}
        for index in plant.GetBodyIndices(self._wam):
            body = plant.get_body(index)
            for geometry in plant.GetCollisionGeometriesForBody(body):
                self._arm_geometries[geometry] = body.name()

    def distance(self, q_wam, r_f_B, *, max_distance: float = 0.1) -> tuple[float, str | None]:
        """(distance [m], WAM body name) of the closest link to the object, for the arm at
        ``q_wam`` (7) and the object at relative pose ``r_f_B`` in the grasp; (inf, None)
        when nothing is within ``max_distance``. Negative distances are penetrations."""
        plant = self._plant
        plant.SetPositions(self._plant_context, self._wam, np.asarray(q_wam, float))
        X_WF = self._pad.CalcPoseInWorld(self._plant_context)
        plant.SetFreeBodyPose(self._plant_context, self._object_body,
                              object_pose_in_grasp(X_WF, np.asarray(r_f_B, float)))
        query = self._query_port.Eval(self._scene_context)
        best, name = math.inf, None
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(max_distance):
            if pair.id_A in self._object_geometries:
                other = pair.id_B
            elif pair.id_B in self._object_geometries:
                other = pair.id_A
            else:
                continue
            link = self._arm_geometries.get(other)
            if link is not None and pair.distance < best:
                best, name = float(pair.distance), link
        return best, name

    def closest(self, times, q_wam, r_f_B, *, max_distance: float = 0.1):
        """The closest approach over samples: (distance, WAM body, time).

        ``q_wam`` (N, 7) and ``r_f_B`` (N, 3) at ``times`` (N)."""
        best = (math.inf, None, None)
        for t, q, r in zip(times, q_wam, r_f_B):
            d, name = self.distance(q, r, max_distance=max_distance)
            if d < best[0]:
                best = (d, name, float(t))
        return best


    def plan_closest(self, plan, *, dt: float = 0.01, max_distance: float = 0.1):
        """Closest object-to-arm approach along a plan, the object at the plan's r_f^B(t):
        (distance [m], WAM body, time on the plan's clock); (inf, None, None) when nothing
        came within ``max_distance``. Computed once per (plan, dt, max_distance)."""
        key = (id(plan), float(dt), float(max_distance))
        cached = self._plan_cache.get(key)
        if cached is not None and cached[0] is plan:
            return cached[1]
        t0, t1 = plan.joint_q.start_time(), plan.joint_q.end_time()
        times = np.append(np.arange(t0, t1, dt), t1)
        q = planar_wam_positions(np.array([plan.joint_q.value(t)[:, 0] for t in times]))
        r = np.array([plan.r_f_B.value(t)[:, 0] for t in times])
        result = self.closest(times - t0, q, r, max_distance=max_distance)
        self._plan_cache[key] = (plan, result)
        return result
