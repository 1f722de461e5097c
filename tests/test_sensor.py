"""Tests of the motion capture and the CAF estimator (hardware_sim/vision.py, Sec. 3.2-3.3)."""

import dataclasses
import math

import numpy as np
import pytest

from hardware_sim.common.vision import ESTIMATE_LAYOUT, DelayModel, expected_delay_moments, pose6
from hardware_sim.pinch.executor import StationExecutor, VisionStaleError
from hardware_sim.pinch.hand_motion import minimum_jerk_hand_motion, plan_from_hand_motion
from hardware_sim.pinch.models import exact_arm3r
from hardware_sim.pinch.scenario import VisionConfig, load_scenario
from hardware_sim.pinch.station import build_station


def _delays(config: VisionConfig, n: int, seed: int = 0):
    model = DelayModel(config, seed=seed, n_bodies=2)
    return (np.array([model.delay(k) for k in range(n)]),
            np.array([model.spiked(k) for k in range(n)]))


def test_delay_statistics_match_the_configured_distribution():
    config = VisionConfig()  # Sec. 3.2.1 defaults
    n = 100_000
    delays, spiked = _delays(config, n)
    mean, std = expected_delay_moments(config)
    # Sampling error of the mean is std / sqrt(n) = 4.5 us; allow 5 of those.
    assert abs(delays.mean() - mean) < 5 * std / math.sqrt(n), (delays.mean(), mean)
    # The spiky mixture makes the std's sampling error larger; 3 % is > 5 sigma here.
    assert delays.std() == pytest.approx(std, rel=0.03)
    assert np.all(delays >= 0), "a frame arrived before it was captured"
    p = config.spike_probability
    assert abs(spiked.mean() - p) < 5 * math.sqrt(p * (1 - p) / n), "spike rate"
    big = delays[spiked]
    assert big.max() <= config.spike_delay_max + 0.02 and big.min() >= config.spike_delay_min
    # Negative network draws are clipped to zero: Phi(-0.065 / 1.3) = 48 % of the frames
    # see only the processing delay.
    processing_only = _processing_only_fraction(config, n)
    assert processing_only == pytest.approx(0.4801, abs=0.01)


def _processing_only_fraction(config: VisionConfig, n: int) -> float:
    """Fraction of frames whose network draw was clipped, from a network-only model."""
    network_only = dataclasses.replace(config, processing_delay_mean=0.0,
                                       processing_delay_std=0.0, spike_probability=0.0)
    delays, _ = _delays(network_only, n)
    return float(np.mean(delays == 0.0))


def test_delay_draws_are_a_pure_function_of_seed_and_frame():
    config = VisionConfig()
    a = DelayModel(config, seed=3, n_bodies=2)
    b = DelayModel(config, seed=3, n_bodies=2)
    c = DelayModel(config, seed=4, n_bodies=2)
    order = [5000, 3, 4097, 3]  # across blocks, repeated, out of order
    assert [a.delay(k) for k in order] == [b.delay(k) for k in reversed(order)][::-1]
    np.testing.assert_array_equal(a.noise(42), b.noise(42))
    assert a.delay(42) != c.delay(42)


@pytest.fixture(scope="module")
def held_station():
    """The Default station held still for 0.3 s, with every frame the sensor produced."""
    scenario = load_scenario(scenario_text="{vision: {spike_probability: 0.2}}")
    station = build_station(scenario=scenario)
    simulator = station.create_simulator()
    frames = {}
    for k in range(1, 151):  # at the control ticks: the output holds one tick's frames
        simulator.AdvanceTo(k * 0.002)
        for frame in station.diagram.GetOutputPort("mocap.frames_captured").Eval(
                simulator.get_context()):
            frames[frame.index] = frame
    return station, simulator, frames


@pytest.mark.slow
def test_frames_are_captured_at_the_camera_rate_with_the_model_delays(held_station):
    station, simulator, frames = held_station
    rate = station.scenario.vision.rate
    model = station.sensor.delay_model
    indices = sorted(frames)
    assert len(indices) > 0.9 * 0.28 * rate
    for k in indices:
        frame = frames[k]
        assert frame.t_sample == pytest.approx(k / rate, abs=1e-12)
        assert frame.t_arrival - frame.t_sample == pytest.approx(model.delay(k), abs=1e-12)
    # Spikes make later frames overtake earlier ones: arrival order != capture order.
    arrivals = np.array([frames[k].t_arrival for k in indices])
    assert np.any(np.diff(arrivals) < 0), "no out-of-order arrival with 20 % spikes"


@pytest.mark.parametrize("sampled", [True, False])
@pytest.mark.slow
def test_frame_poses_are_the_true_poses_at_capture_plus_noise(sampled):
    # Both plant output modes: they order the plant's step and the state holds differently.
    scenario = load_scenario(
        scenario_text=f"{{plant_config: {{use_sampled_output_ports: {str(sampled).lower()}}}}}")
    station = build_station(scenario=scenario)
    simulator = station.create_simulator()
    frames = {}
    for k in range(1, 41):  # at the control ticks (the sensor's output is one tick's frames)
        simulator.AdvanceTo(k * 0.002)
        for frame in station.diagram.GetOutputPort("mocap.frames_captured").Eval(
                simulator.get_context()):
            frames[frame.index] = frame
    assert len(frames) > 20
    log = station.loggers["plant_state"].FindLog(simulator.get_context())
    times, states = log.sample_times(), log.data()
    plant = station.plant
    context = plant.CreateDefaultContext()
    dt = station.scenario.plant_config.time_step
    model = station.sensor.delay_model
    hand_frame = station.hand_frame
    for k in sorted(frames):
        frame = frames[k]
        # A logger sample at t_i holds the state valid on (t_i - dt, t_i].
        i = int(np.searchsorted(times, math.ceil(frame.t_sample / dt - 1e-9) * dt - 1e-9))
        plant.SetPositions(context, states[: plant.num_positions(), i])
        truth = np.array([pose6(station.object_body.EvalPoseInWorld(context)),
                          pose6(hand_frame.CalcPoseInWorld(context))])
        np.testing.assert_allclose(frame.poses, truth + model.noise(k), atol=1e-9,
                                   err_msg=f"frame {k} is not the state at capture + noise")


@pytest.mark.slow
def test_estimator_consumes_arrivals_in_order_and_keeps_the_newest_raw_sample(held_station):
    station, simulator, frames = held_station
    log = station.loggers["object.estimate"].FindLog(simulator.get_context())
    data = log.data()
    t_query = data[ESTIMATE_LAYOUT["t_query"]]
    raw_arrival = data[ESTIMATE_LAYOUT["raw_t_arrival"]]
    raw_sample = data[ESTIMATE_LAYOUT["raw_t_sample"]]
    seen = np.isfinite(raw_arrival)
    assert np.all(raw_arrival[seen] <= t_query[seen] + 1e-12), "used a sample before arrival"
    # The newest *received* sample is sometimes an old capture (a spiked frame).
    assert np.any(np.diff(raw_sample[seen]) < 0)
    assert np.all(data[ESTIMATE_LAYOUT["stale"]][t_query > 0.05] == 0.0)


@pytest.fixture(scope="module")
def moving_run():
    """A smooth 0.1 m hand move at up to 0.47 m/s with the object sticking."""
    scenario = load_scenario()
    executor = StationExecutor(scenario=scenario)
    motion = minimum_jerk_hand_motion(start=scenario.initial.hand.pose,
                                      delta=[-0.06, 0.08, 0.0], duration=0.4,
                                      hold_before=0.02, hold_after=0.0)
    plan = plan_from_hand_motion(motion, r_f_B=scenario.initial.grasp.r_f_B, arm=exact_arm3r())
    result = executor.execute(plan)
    return executor, result


@pytest.mark.slow
def test_caf_estimate_is_closer_to_the_truth_than_the_newest_raw_sample(moving_run):
    executor, result = moving_run
    station = executor.station
    context = executor.simulator.get_context()
    data = station.loggers["object.estimate"].FindLog(context).data()
    times, states = (station.loggers["plant_state"].FindLog(context).sample_times(),
                     station.loggers["plant_state"].FindLog(context).data())
    t0 = result.station_time_plan_start
    t_query = data[ESTIMATE_LAYOUT["t_query"]]
    window = (t_query > t0 + 0.05) & (t_query < t0 + 0.4)
    plant = station.plant
    fk = plant.CreateDefaultContext()
    caf, raw = [], []
    for j in np.nonzero(window)[0]:
        i = int(np.searchsorted(times, t_query[j] - 1e-9))
        plant.SetPositions(fk, states[: plant.num_positions(), i])
        truth = station.object_body.EvalPoseInWorld(fk).translation()[:2]
        caf.append(data[ESTIMATE_LAYOUT["pose"], j][:2] - truth)
        raw.append(data[ESTIMATE_LAYOUT["raw_pose"], j][:2] - truth)
    rms_caf = float(np.sqrt(np.mean(np.square(caf))))
    rms_raw = float(np.sqrt(np.mean(np.square(raw))))
    assert rms_caf < rms_raw, f"CAF RMS {rms_caf * 1e3:.3f} mm vs raw {rms_raw * 1e3:.3f} mm"


@pytest.mark.slow
def test_no_vision_for_max_age_is_flagged_stale_and_extrapolated():
    # The executor waits executor.max_stale_wait for fresh data: 50 ms here, so that a
    # measurement at 0.2 s is still inside the occlusion when it gives up.
    scenario = load_scenario(scenario_text="{vision: {occlusions: [{start: 0.1, end: 0.25}]}, "
                             "executor: {max_stale_wait: 0.05}}")
    executor = StationExecutor(scenario=scenario)
    executor._advance(0.2)  # 100 ms into the occlusion
    estimate = executor.station.diagram.GetOutputPort("object.estimate").Eval(
        executor.simulator.get_context())
    assert estimate[ESTIMATE_LAYOUT["stale"]] == 1.0
    assert estimate[ESTIMATE_LAYOUT["age"]] > scenario.filter.max_age
    assert np.all(np.isfinite(estimate[ESTIMATE_LAYOUT["pose"]])), "no extrapolated pose"
    with pytest.raises(VisionStaleError, match="max_age"):
        executor.measure_relative_pose()  # waits 50 ms (to 0.25 s): still occluded
    executor._advance(0.3)
    r = executor.measure_relative_pose()  # fresh data again
    np.testing.assert_allclose(r[:2], scenario.initial.grasp.r_f_B[:2], atol=3e-3)


@pytest.mark.slow
def test_estimator_state_survives_a_context_copy_and_restart():
    """Restarting from a cloned context reproduces the estimates bit for bit (the
    estimator writes its abstract state only when it changes; copies share it)."""
    scenario = load_scenario(scenario_text="{filter: {estimate_hand: true}}")
    station = build_station(scenario=scenario, loggers=False)
    simulator = station.create_simulator()
    simulator.AdvanceTo(0.1)
    context = simulator.get_mutable_context()
    saved = context.Clone()
    saved_bank = station.estimator.GetMyContextFromRoot(saved).get_abstract_state(0).get_value()
    saved_samples = [f.samples() for f in saved_bank.filters]
    estimator_context = station.estimator.GetMyContextFromRoot(context)
    ports = [station.estimator.GetOutputPort(f"{name}.estimate") for name in ("object", "hand")]
    simulator.AdvanceTo(0.2)
    first = [port.Eval(estimator_context).copy() for port in ports]
    # The copy is untouched.
    for f, (times, poses) in zip(saved_bank.filters, saved_samples, strict=True):
        np.testing.assert_array_equal(f.samples()[0], times)
        np.testing.assert_array_equal(f.samples()[1], poses)
    context.SetTimeStateAndParametersFrom(saved)
    simulator.Initialize()
    simulator.AdvanceTo(0.2)
    second = [port.Eval(estimator_context).copy() for port in ports]
    for a, b in zip(first, second, strict=True):
        assert a[ESTIMATE_LAYOUT["samples"]] >= 3
        np.testing.assert_array_equal(a, b)


@pytest.mark.slow
def test_an_averaged_measurement_at_rest_is_closer_to_the_truth_than_the_caf_estimate():
    """executor.measure_window: the raw frames of a hold averaged, against the truth of the
    plant (which the frames' noise was drawn around); the CAF's instantaneous estimate is
    the baseline, measured the same number of times on the same seed."""
    errors = {}
    for window in (0.0, 0.25):
        scenario = load_scenario(scenario_text=f"{{executor: {{measure_window: {window}}}}}")
        executor = StationExecutor(scenario=scenario)
        rows = []
        for _ in range(6):
            executor._advance(executor.time + 0.05)
            measured = executor.measure_relative_pose()
            rows.append(measured - executor.true_relative_pose())
        errors[window] = np.array(rows)
        if window:
            # 0.25 s at 360 Hz is 90 frames; the 2 ms hold steps see most of them.
            assert executor.last_averaged_frames >= 60, executor.last_averaged_frames
    rms = {w: np.sqrt(np.mean(np.square(e), axis=0)) for w, e in errors.items()}
    # Measured (25 Dec 2026): CAF 0.40 / 0.72 mm / 0.21 deg RMS, averaged 0.06 / 0.08 mm /
    # 0.03 deg (marker noise 0.5 mm, 0.29 deg; sqrt(81) = 9).
    assert np.all(np.abs(errors[0.25][:, :2]) < 0.3e-3), errors[0.25]
    assert np.all(rms[0.25] < rms[0.0] / 3), rms


@pytest.mark.slow
def test_an_averaged_measurement_in_a_dropout_falls_back_to_the_caf_and_its_stale_wait():
    scenario = load_scenario(scenario_text="{vision: {occlusions: [{start: 0.1, end: 0.6}]}, "
                             "executor: {max_stale_wait: 0.05, measure_window: 0.2}}")
    executor = StationExecutor(scenario=scenario)
    executor._advance(0.15)
    with pytest.raises(VisionStaleError, match="max_age"):
        executor.measure_relative_pose()  # no frame in the 0.2 s hold, then 50 ms stale
    assert executor.last_averaged_frames == 0
