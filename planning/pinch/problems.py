"""Seeded sets of regrasp problems for benchmarks, repeatability trials and tests."""

from __future__ import annotations

import math

import numpy as np

from drake_slide.params import PinchGraspParams
from drake_slide.pinch import gamma_max

__all__ = ["THESIS_GOAL", "THESIS_INIT", "random_grasp", "random_problems", "station_corrections",
           "trial_initial_grasps"]

# The one-shot example of Sec. 4.7.1: r_f^B [m, m, rad].
THESIS_INIT = np.array([-0.011, -0.022, math.radians(164.0)])
THESIS_GOAL = np.array([0.0, 0.0, math.radians(180.0)])


def random_grasp(rng: np.random.Generator, params: PinchGraspParams, *, around=None,
                 position_spread: float = 0.02, angle_spread_deg: float = 20.0,
                 gamma_fraction: float = 0.85) -> np.ndarray:
    """A random valid grasp r_f^B near ``around`` (default the thesis goal).

    Positions are uniform within +-position_spread per axis, angles within
    +-angle_spread_deg, rejected until the finger is within gamma_fraction of gamma_max
    and its pad centre on the plate.
    """
    centre = THESIS_GOAL if around is None else np.asarray(around, float)
    g_max = gamma_fraction * gamma_max(params)
    lx, ly = 0.5 * params.object_size
    for _ in range(1000):
        r = centre + np.array([
            rng.uniform(-position_spread, position_spread),
            rng.uniform(-position_spread, position_spread),
            math.radians(rng.uniform(-angle_spread_deg, angle_spread_deg)),
        ])
        if math.hypot(r[0], r[1]) <= g_max and abs(r[0]) <= lx and abs(r[1]) <= ly:
            return r
    raise ValueError(f"no valid grasp found around {centre} within the spreads given")


def random_problems(count: int, *, seed: int = 0, params: PinchGraspParams | None = None):
    """``count`` seeded (r_init, r_goal) pairs: random initial grasps to the thesis goal.

    Initial grasps are drawn like the thesis' manually placed starts (within 2.5 cm and
    20 deg of the goal [0, 0, 180 deg]); that is the problem the iterative experiments
    of Sec. 4.7 solve.
    """
    params = PinchGraspParams() if params is None else params
    rng = np.random.default_rng(seed)
    return [
        (random_grasp(rng, params, position_spread=0.025, angle_spread_deg=20.0),
         THESIS_GOAL.copy())
        for _ in range(count)
    ]


def trial_initial_grasps(count: int, *, seed: int = 0, params: PinchGraspParams | None = None,
                         position_spread: float = 0.003, angle_spread_deg: float = 3.0):
    """Initial grasps for repeatability trials (Sec. 4.7.3): the thesis' one-shot start
    r_init = [-0.011 m, -0.022 m, 164 deg] perturbed like a manual placement ("placed at
    approximately the same initial configuration"), uniform within the spreads."""
    params = PinchGraspParams() if params is None else params
    rng = np.random.default_rng(seed)
    return [
        random_grasp(rng, params, around=THESIS_INIT, position_spread=position_spread,
                     angle_spread_deg=angle_spread_deg, gamma_fraction=1.0)
        for _ in range(count)
    ]


def station_corrections() -> list:
    """The 203 corrections (median 6.2 mm and 2.9 deg) the station's iterative loop
    planned or tried after its first regrasp in the loop-compare grids of 25 Dec 2026
    (``station_corrections.json`` beside this module; its ``runs`` give the commands that
    produced them).

    Each is a dict: ``r_init`` (the true r_f^B before the plan: the loop planned from
    its motion-capture measurement, within the vision's error) and
    ``r_goal`` [m, m, rad], ``mu`` (the friction the loop planned with: its estimate, or
    the prior 0.16), ``run``, ``friction`` (the station's true friction), ``start``,
    ``plan`` (2 or 3: which plan of the loop) and ``fell_back`` (True for the 4 plans the
    loop tried at its estimate, found none and then made with the prior, which is also in
    the set). These are the problems on which the
    planner's slow "no" was found (README, "Planner, issue 11"); unlike the
    feasible-by-construction sets, nothing says each has a plan.
    """
    import json
    from importlib import resources

    doc = json.loads(resources.files("planning.pinch").joinpath(
        "station_corrections.json").read_text())
    goal = np.asarray(doc["goal"], float)
    return [dict(entry, r_init=np.asarray(entry["r_init"], float), r_goal=goal.copy())
            for entry in doc["problems"]]
