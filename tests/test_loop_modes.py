"""Loop modes of the regrasp job (issue 14): option parsing, defaults, bad input."""

import numpy as np
import pytest

from drake_slide.app.cli import build_parser
from drake_slide.params import PinchGraspParams
from hardware_sim.pinch.regrasp import LOOP_MODES, scenario_for_loop
from hardware_sim.pinch.scenario import load_scenario
from planning.pinch.friction_estimate import FrictionEstimate
from planning.pinch.iterate import _combined_params


def test_regrasp_and_trials_default_to_the_open_loop():
    parser = build_parser()
    for command in ("regrasp", "trials"):
        assert parser.parse_args([command]).loop == "open"
        assert parser.parse_args([command, "--loop", "both"]).loop == "both"
    with pytest.raises(SystemExit):
        parser.parse_args(["regrasp", "--loop", "closed"])


def test_feedback_is_off_by_default_and_on_only_for_the_feedback_loops():
    scenario = load_scenario()
    assert not scenario.feedback.enabled
    for loop in LOOP_MODES:
        wanted = loop in ("feedback", "both")
        assert scenario_for_loop(scenario, loop).feedback.enabled == wanted, loop
    assert not scenario.feedback.enabled, "the caller's scenario must not change"
    with pytest.raises(ValueError, match="loop = 'x' is not one of"):
        scenario_for_loop(scenario, "x")


def _estimate(mu, sigma, identifiable=True):
    z = np.zeros(3)
    return FrictionEstimate(identifiable, "", 0.16, mu, sigma, z, z, z, None, None, [], 0.0)


def test_estimates_combine_by_inverse_variance_and_unidentifiable_ones_are_ignored():
    params = PinchGraspParams()
    assert _combined_params(params, []) is params
    assert _combined_params(params, [_estimate(0.3, 0.01, identifiable=False)]) is params
    combined = _combined_params(params, [_estimate(0.17, 0.001), _estimate(0.20, 0.002)])
    # weights 1e6 and 2.5e5: (0.17 * 4 + 0.20) / 5 = 0.176
    assert combined.mu == pytest.approx(0.176, rel=1e-12)
    assert combined.moment_constant == params.moment_constant
