"""The station-corrections problem set (planning.pinch.problems.station_corrections): the
corrections the station's loop planned after its first regrasp, shipped with the
package for ``drake-slide bench --only planner.station_corrections``."""

import math

import numpy as np

from drake_slide.params import PinchGraspParams
from hardware_sim.pinch.regrasp import station_arm
from planning.pinch.problems import THESIS_GOAL, station_corrections
from planning.pinch.regrasp_program import PlannerConfig, RegraspProblem


def test_every_station_correction_is_a_problem_the_planner_accepts():
    problems = station_corrections()
    assert len(problems) == 203
    assert sum(p["fell_back"] for p in problems) == 4
    arm = station_arm()
    for p in problems:
        assert np.allclose(p["r_goal"], THESIS_GOAL)
        assert 0.12 <= p["mu"] <= 0.23  # estimates of 0.13..0.21, or the prior 0.16
        assert p["plan"] in (2, 3) and p["friction"] in (0.13, 0.15, 0.17, 0.19, 0.21)
        # Bad input would raise here (off the plate, beyond gamma_max, degenerate).
        RegraspProblem(p["r_init"], p["r_goal"], params=PinchGraspParams(mu=p["mu"]),
                       arm=arm, config=PlannerConfig())
    # After a first regrasp toward the goal (median 6.2 mm and 2.9 deg away; the
    # estimate-only loop, without feedback, misses its first regrasp by up to 41 deg).
    r = np.array([p["r_init"] for p in problems])
    assert np.median(np.hypot(r[:, 0], r[:, 1])) < 0.010
    assert np.degrees(np.abs(r[:, 2] - math.pi)).max() < 45.0
