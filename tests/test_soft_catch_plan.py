"""Tests of the soft-catch mathematics (planning/soft_catch_plan.py, thesis Sec. 3.4)."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from drake_slide.caf import ConstantAccelerationFilter
from hardware_sim.common.vision import DelayModel, expected_delay_moments
from hardware_sim.pinch.scenario import VisionConfig
from planning.catch.plan import (
    BallFlight,
    CatchInfeasible,
    FreeFlightDetector,
    FreeFlightFit,
    StopTrajectory,
    descent_crossing_time,
    palm_tilt,
    solve_catch_trajectory,
)

G = np.array([0.0, 0.0, -9.81])


def _random_case(seed: int):
    """A random end-point state and a ball above it closing on it in z."""
    rng = np.random.default_rng(seed)
    t_now = rng.uniform(0.0, 2.0)
    p_arm = rng.uniform([-1.0, -1.0, 0.5], [1.0, 1.0, 1.5])
    v_arm = rng.uniform(-1.0, 1.0, 3)
    gap = rng.uniform(0.02, 0.6)
    closing = rng.uniform(0.2, 4.0)
    p_ball = p_arm + np.array([*rng.uniform(-0.3, 0.3, 2), gap])
    v_ball = np.array([*rng.uniform(-1.5, 1.5, 2), v_arm[2] - closing])
    acceleration = G + rng.normal(0.0, 0.3, 3)  # a fitted, not exactly gravitational, flight
    ball = BallFlight.from_state(t=t_now, position=p_ball, velocity=v_ball,
                                 acceleration=acceleration)
    return t_now, p_arm, v_arm, ball


@pytest.mark.parametrize("seed", range(25))
def test_catch_solution_satisfies_all_twelve_conditions(seed):
    t_now, p_arm, v_arm, ball = _random_case(seed)
    catch = solve_catch_trajectory(t_now=t_now, p_arm=p_arm, v_arm=v_arm, ball=ball)
    residuals = catch.residuals(p_arm=p_arm, v_arm=v_arm, ball=ball)
    assert residuals.shape == (12,)
    # Closed form in doubles: residuals are rounding errors of O(1) quantities (m, m/s),
    # amplified at most by 1/Delta t^3 in the cubic's coefficients; 1e-9 is generous.
    np.testing.assert_allclose(residuals, 0.0, atol=1e-9,
                               err_msg="Eqs. (3.1)-(3.4) are not satisfied")
    assert catch.duration > 0.0
    # The unknowns' structure: x, y cubic, z quadratic (Sec. 3.4).
    assert catch.coefficients[3, 2] == 0.0


@pytest.mark.parametrize("seed", range(5))
def test_contact_interval_is_the_root_of_the_z_equations(seed):
    # Independent computation: for a trial Delta t, the z quadratic through the initial
    # position and velocity that matches the ball's velocity at t* + Delta t (3 of the 4 z
    # conditions) misses the ball's position by r(Delta t); Delta t solves r = 0.
    t_now, p_arm, v_arm, ball = _random_case(seed)

    def miss(dt):
        c2 = (ball.velocity(t_now + dt)[2] - v_arm[2]) / (2.0 * dt)
        return p_arm[2] + v_arm[2] * dt + c2 * dt * dt - ball.position(t_now + dt)[2]

    catch = solve_catch_trajectory(t_now=t_now, p_arm=p_arm, v_arm=v_arm, ball=ball)
    root = brentq(miss, 1e-6, 100.0, xtol=1e-14)
    assert catch.duration == pytest.approx(root, rel=1e-9)


@pytest.mark.parametrize("case, message", [
    ("below", "z_ball - z_arm = -0.1"),
    ("receding", "is not closing on the palm"),
    ("too close", "Delta t >= 0.01 s"),
])
def test_impossible_catches_are_refused_with_the_broken_condition(case, message):
    p_arm, v_arm = np.array([0.8, 0.0, 1.3]), np.zeros(3)
    position, velocity = {
        "below": ([0.8, 0.0, 1.2], [0.0, 0.0, -1.0]),
        "receding": ([0.8, 0.0, 1.5], [0.0, 0.0, 0.5]),
        "too close": ([0.8, 0.0, 1.301], [0.0, 0.0, -2.0]),
    }[case]
    ball = BallFlight.from_state(t=0.0, position=position, velocity=velocity, acceleration=G)
    with pytest.raises(CatchInfeasible, match=message):
        solve_catch_trajectory(t_now=0.0, p_arm=p_arm, v_arm=v_arm, ball=ball,
                               min_duration=0.01)


def test_bad_solver_input_names_the_argument():
    ball = BallFlight.from_state(t=0.0, position=[0, 0, 2], velocity=[0, 0, -1],
                                 acceleration=G)
    with pytest.raises(ValueError, match="p_arm"):
        solve_catch_trajectory(t_now=0.0, p_arm=[0.0, math.nan, 1.0], v_arm=np.zeros(3),
                               ball=ball)
    with pytest.raises(ValueError, match="v_arm has shape"):
        solve_catch_trajectory(t_now=0.0, p_arm=np.zeros(3), v_arm=np.zeros(2), ball=ball)
    assert issubclass(CatchInfeasible, ValueError)


def _caf_estimates(*, seed: int, release: float, p0, v0, duration: float):
    """CAF estimates at 500 Hz of a ball in free flight from ``release`` (held before),
    through 360 Hz frames with the Sec. 3.2.1 delays and marker noise (DelayModel)."""
    config = VisionConfig()
    delays = DelayModel(config, seed=seed, n_bodies=1)
    caf = ConstantAccelerationFilter(n=10, m=10, max_age=0.05)

    def truth(t):
        tau = max(t - release, 0.0)
        return np.asarray(p0) + np.asarray(v0) * tau + 0.5 * G * tau * tau

    frames = []
    for k in range(int(duration * config.rate) + 1):
        t_k = k / config.rate
        pose = np.concatenate([truth(t_k), np.zeros(3)]) + delays.noise(k)[0]
        frames.append((t_k + delays.delay(k), pose))
    frames.sort(key=lambda f: f[0])
    estimates, i = [], 0
    for tick in np.arange(0.0, duration, 0.002):
        while i < len(frames) and frames[i][0] <= tick:
            caf.add(*frames[i])
            i += 1
        if len(caf) >= 3:
            estimates.append((tick, caf.predict(tick).pose[:3]))
    return estimates, truth


@pytest.mark.parametrize("seed", range(3))
def test_free_flight_fit_recovers_the_parabola_from_delayed_noisy_estimates(seed):
    release, p0, v0 = 0.1, [1.0, 0.05, 1.35], [-0.5, -0.1, 1.1]
    estimates, truth = _caf_estimates(seed=seed, release=release, p0=p0, v0=v0,
                                      duration=0.4)
    latency = expected_delay_moments(VisionConfig())[0]
    fit = FreeFlightFit()
    for t, p in estimates:
        if t >= release + 0.04:  # the CAF window has left the hold
            fit.add(t - latency, p)
    flight = fit.flight()
    # 0.26 s of 500 Hz estimates with ~0.5 mm noise, delay jitter and spikes: the fitted
    # acceleration to 0.1 m/s^2 (measured bias ~0.05, from the jitter of the CAF's
    # receive-time stamps), which extrapolates to ~2 mm 0.1 s after the data: 3 mm.
    np.testing.assert_allclose(flight.acceleration(), G, atol=0.1,
                               err_msg="fitted free-flight acceleration")
    t_future = 0.5
    np.testing.assert_allclose(flight.position(t_future), truth(t_future), atol=3e-3,
                               err_msg="predicted ball position 0.1 s after the data")
    # At the end of the data the mean-delay compensation leaves < 1 mm (uncompensated,
    # the estimate lags by delay x speed = 0.78 ms x 1.8 m/s = 1.4 mm).
    np.testing.assert_allclose(flight.position(0.4), truth(0.4), atol=1e-3,
                               err_msg="fitted ball position at the newest estimate")
    np.testing.assert_allclose(flight.velocity(t_future), np.asarray(v0) + G * (t_future
                               - release), atol=0.03, err_msg="predicted ball velocity")


def test_free_flight_is_detected_after_the_release_and_not_while_held():
    release = 0.2
    estimates, _ = _caf_estimates(seed=4, release=release, p0=[1.0, 0.0, 1.3],
                                  v0=[0.0, 0.0, 1.0], duration=0.45)
    detector = FreeFlightDetector(threshold=6.0, window=30, ticks=3)
    detected = next((t for t, p in estimates if detector.add(t, p)), None)
    assert detected is not None, "free flight was never detected"
    # The 30-tick (60 ms) window must mostly hold flight samples: 30-70 ms after release.
    assert release + 0.02 < detected < release + 0.08


@pytest.mark.parametrize("mode", ["per_axis", "along_velocity"])
def test_stop_follows_equation_3_5(mode):
    v = np.array([0.5, -0.2, -2.4])
    stop = StopTrajectory(t_contact=1.0, position_contact=[0.8, 0.0, 1.2], velocity_contact=v,
                          d_stop=0.3, mode=mode)
    travel = stop.rest_position - stop.position_contact
    np.testing.assert_allclose(stop.velocity(stop.rest_time + 1e-9), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.sign(travel), np.sign(v), err_msg="stops along v")
    if mode == "per_axis":  # Eq. (3.5): |a_i| = v_i^2 / (2 d_stop), each axis d_stop
        np.testing.assert_allclose(np.abs(stop.decelerations), v**2 / 0.6, rtol=1e-12)
        np.testing.assert_allclose(np.abs(travel), 0.3, rtol=1e-12)
    else:  # one straight line of length d_stop, all axes stopping together
        assert np.linalg.norm(travel) == pytest.approx(0.3, rel=1e-12)
        np.testing.assert_allclose(stop.stop_durations, 0.6 / np.linalg.norm(v), rtol=1e-12)
    with pytest.raises(ValueError, match="d_stop"):
        StopTrajectory(t_contact=0.0, position_contact=np.zeros(3), velocity_contact=v,
                       d_stop=0.0)


def test_palm_tilt_raises_the_side_the_ball_is_on():
    # Ball at +x: tilt about +y negative (normal towards -x, the +x side up); at +y:
    # tilt about +x positive (normal towards -y).
    tilt = palm_tilt([0.02, 0.0], [0.0, 0.0], kp=2.0, kd=1.0, max_tilt=0.3)
    np.testing.assert_allclose(tilt, [0.0, -0.04, 0.0], atol=1e-15)
    tilt = palm_tilt([0.0, 0.02], [0.0, 0.1], kp=2.0, kd=1.0, max_tilt=0.3)
    np.testing.assert_allclose(tilt, [0.14, 0.0, 0.0], atol=1e-15)
    assert np.linalg.norm(palm_tilt([1.0, 1.0], [0.0, 0.0], kp=2.0, kd=0.0, max_tilt=0.2)) \
        == pytest.approx(0.2)
    with pytest.raises(ValueError, match="max_tilt"):
        palm_tilt([0.0, 0.0], [0.0, 0.0], kp=1.0, kd=1.0, max_tilt=2.0)


def test_descent_crossing_time_is_the_later_root():
    ball = BallFlight.from_state(t=0.0, position=[0, 0, 1.0], velocity=[0, 0, 2.0],
                                 acceleration=G)
    t = descent_crossing_time(ball, height=1.1, after=0.0)
    assert ball.position(t)[2] == pytest.approx(1.1, abs=1e-12)
    assert ball.velocity(t)[2] < 0.0
    assert descent_crossing_time(ball, height=5.0, after=0.0) is None
