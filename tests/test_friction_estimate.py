"""Tests of the friction estimate from an executed regrasp (planning/pinch/friction_estimate.py)."""

import dataclasses
import math

import numpy as np
import pytest

from drake_slide.params import PinchGraspParams
from drake_slide.pinch_sim import HandMotion, simulate_pinch
from hardware_sim.pinch.hand_motion import velocity_pulse_hand_motion
from planning.pinch.friction_estimate import (
    FrictionEstimatorConfig,
    SlideObservation,
    estimate_friction,
    params_with_estimate,
)
from planning.pinch.plan import hermite

# Per-sample noise of the simulated measurement of r_f^B (the station's vision: 0.5 mm
# per axis, ~0.3 deg) [m, m, rad].
NOISE = np.array([5e-4, 5e-4, math.radians(0.3)])
HOLD_BEFORE, RISE, FALL, HOLD_AFTER = 0.05, 0.04, 0.2, 0.05


def _observation(true_mu: float, *, peak_speed: float, seed: int,
                 r0=(-0.004, -0.008, math.pi - 0.1)) -> tuple[SlideObservation, np.ndarray]:
    """Data of the analytic simulator at ``true_mu`` (the "world"): a sharp hand pulse,
    hand sampled every 1 ms, r_f^B measured every 1 ms with seeded noise."""
    pulse = velocity_pulse_hand_motion(start=[0.6, 0.1, 0.3], direction=[0.6, 0.8],
                                       peak_speed=peak_speed, rise_time=RISE, fall_time=FALL,
                                       hold_before=HOLD_BEFORE, hold_after=HOLD_AFTER)
    world_hand = HandMotion.from_trajectory(hermite(pulse.t, pulse.pose, pulse.velocity))
    sim = simulate_pinch(world_hand, np.asarray(r0, float), PinchGraspParams(), mu=true_mu,
                         settle_time=0.2, onset_hold_speed=1e-4)
    assert sim.success, sim.reason
    rng = np.random.default_rng(seed)
    measured = sim.r_f_B + rng.normal(0.0, 1.0, sim.r_f_B.shape) * NOISE
    t_hand = np.append(pulse.t, pulse.t[-1] + np.arange(1, 201) * 1e-3)
    q_hand = np.vstack([pulse.pose, np.tile(pulse.pose[-1], (200, 1))])
    v_hand = np.vstack([pulse.velocity, np.zeros((200, 3))])
    observation = SlideObservation(
        t_hand=t_hand, q_hand=q_hand, v_hand=v_hand, t_measured=sim.t,
        r_f_B_measured=measured, phase_times=[HOLD_BEFORE, RISE + FALL, HOLD_AFTER])
    return observation, sim.final_r_f_B


@pytest.mark.slow
@pytest.mark.parametrize("true_mu", [0.13, 0.19])
def test_estimate_recovers_the_simulated_friction_from_noisy_data(true_mu):
    observation, _ = _observation(true_mu, peak_speed=0.6, seed=int(true_mu * 100))
    estimate = estimate_friction(observation, params=PinchGraspParams())  # prior 0.16
    assert estimate.identifiable, estimate.reason
    # 3 %: the data are the simulator's own (1 ms motion knots, replayed at 10 ms) with
    # 0.5 mm / 0.3 deg noise; the slide is ~5-15 mm.
    assert estimate.mu == pytest.approx(true_mu, rel=0.03), estimate.summary()
    # The fit's own uncertainty is honest where the model is the world: the truth within
    # 4 sigma_fit; the reported sigma_mu adds the model floor (3 % of mu) to it.
    assert abs(estimate.mu - true_mu) < 4 * estimate.sigma_fit + 1e-4, estimate.summary()
    assert estimate.sigma_fit < 0.1 * true_mu, estimate.summary()
    assert estimate.sigma_mu == pytest.approx(math.hypot(estimate.sigma_fit,
                                                         0.03 * estimate.mu))
    used = params_with_estimate(PinchGraspParams(), estimate)
    assert used.mu == estimate.mu


@pytest.mark.slow
def test_a_prior_at_which_the_model_loses_the_grasp_is_bracketed_upward():
    # A fast pulse at true 0.21: replayed at the prior 0.16 the model slides off the
    # plate, which the data contradict (the world kept the grasp), so mu is above the
    # prior; stepping it up finds where the model keeps the grasp and the fit goes on.
    observation, _ = _observation(0.21, peak_speed=1.2, seed=21)
    plain = estimate_friction(observation, params=PinchGraspParams(),
                              config=FrictionEstimatorConfig(bracket_steps=0))
    assert not plain.identifiable and "lost the grasp" in plain.reason
    estimate = estimate_friction(observation, params=PinchGraspParams())
    assert estimate.identifiable, estimate.reason
    assert estimate.mu == pytest.approx(0.21, rel=0.03), estimate.summary()
    assert estimate.replays[0][2] is None  # the prior's replay lost the grasp


@pytest.mark.slow
def test_sticking_only_data_are_reported_not_identifiable():
    # 0.1 m/s in 40 ms: peak 4.7 m/s^2, a third of the sticking limit: no slip at all.
    observation, final = _observation(0.17, peak_speed=0.1, seed=3)
    estimate = estimate_friction(observation, params=PinchGraspParams())
    assert not estimate.identifiable, estimate.summary()
    assert "too short" in estimate.reason or "sticking" in estimate.reason, estimate.reason
    assert estimate.mu_to_use == PinchGraspParams().mu
    assert params_with_estimate(PinchGraspParams(), estimate).mu == PinchGraspParams().mu
    np.testing.assert_allclose(estimate.r_end[:2], final[:2], atol=3e-4,
                               err_msg="the observed end is the median of the noisy samples")


def test_bad_observation_is_refused_with_the_argument_named():
    with pytest.raises(ValueError, match="t_hand"):
        SlideObservation(t_hand=[0.0, 0.0, 1.0], q_hand=np.zeros((3, 3)),
                         v_hand=np.zeros((3, 3)), t_measured=[0.0], r_f_B_measured=np.zeros((1, 3)),
                         phase_times=[0.1, 0.1, 0.1])
    with pytest.raises(ValueError, match="fit_axes"):
        FrictionEstimatorConfig(fit_axes=(3,))
    with pytest.raises(ValueError, match="mu_bounds"):
        FrictionEstimatorConfig(mu_bounds=(0.3, 0.1))
    with pytest.raises(ValueError, match="replay_stop_speed = 0"):
        FrictionEstimatorConfig(replay_stop_speed=0.0)
    with pytest.raises(ValueError, match="max_relative_step = -0.1"):
        FrictionEstimatorConfig(max_relative_step=-0.1)
    with pytest.raises(ValueError, match="model_mu_floor = 1.5"):
        FrictionEstimatorConfig(model_mu_floor=1.5)


def test_params_with_estimate_keeps_the_prior_without_an_estimate():
    params = PinchGraspParams()
    assert params_with_estimate(params, None) is params
    changed = dataclasses.replace(params, mu=0.2)
    assert changed.mu == 0.2 and params.mu == 0.16


def test_a_replay_over_its_evaluation_budget_is_stopped_and_reported():
    # The same data fit in a few replays of ~1-3k hand evaluations each; a budget of 200
    # stops every replay (a stiff slide on the station ran for more than 15 minutes): the
    # estimate is reported not identifiable, naming the budget, and nothing hangs.
    observation, _ = _observation(0.19, peak_speed=0.6, seed=19)
    config = FrictionEstimatorConfig(max_replay_evaluations=200, bracket_steps=1)
    estimate = estimate_friction(observation, params=PinchGraspParams(), config=config)
    assert not estimate.identifiable
    assert "max_replay_evaluations = 200" in estimate.reason, estimate.reason
    assert all(final is None for _, _, final, _ in estimate.replays)
    with pytest.raises(ValueError, match="max_replay_evaluations"):
        FrictionEstimatorConfig(max_replay_evaluations=0)
