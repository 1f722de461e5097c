"""Tests of the constant acceleration filter (thesis Sec. 3.3)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_slide.caf import CafPrediction, ConstantAccelerationFilter, wrap_angle

# A quadratic is reproduced exactly up to rounding. Times are ~500 s (ulp 1e-13 s),
# poses ~1 with rates ~10/s and the centred 3x3 solve has condition ~1e3 for irregular
# windows, so errors are ~1e-12; 1e-9 is the brief's "exact" with room for n = 3.
EXACT_ATOL = 1e-9
# Stored angles are re-expressed as newest + wrap(angle - newest): a few roundings.
STORE_ATOL = 1e-14


def _quadratic(seed: int):
    """Random quadratic 6-DOF trajectory p(t) = c0 + c1 (t - t0) + c2 (t - t0)^2."""
    rng = np.random.default_rng(seed)
    coeffs = rng.uniform(-1, 1, (3, 6)) * np.array([[1.0], [10.0], [50.0]])
    coeffs[0, 3:] = rng.uniform(-2.5, 2.5, 3)  # angles start away from +-pi
    coeffs[1:, 3:] *= 0.1  # and stay away within the window
    t0 = 500.0

    def unwrapped(t):
        tau = np.asarray(t, dtype=float)[..., None] - t0
        return coeffs[0] + coeffs[1] * tau + coeffs[2] * tau**2

    return unwrapped, coeffs, t0


def _irregular_times(seed: int, count: int):
    rng = np.random.default_rng(seed)
    return 500.0 + np.cumsum(rng.uniform(0.2e-3, 6e-3, count))


def _angle_error(a, b):
    return wrap_angle(np.asarray(a) - np.asarray(b))


@pytest.mark.parametrize("n, m", [(3, 3), (5, 8), (10, 10), (10, 20)])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_recovers_a_quadratic_from_irregular_times(n, m, seed):
    trajectory, coeffs, t0 = _quadratic(seed)
    times = _irregular_times(seed, m + 4)
    filt = ConstantAccelerationFilter(n=n, m=m)
    for t in times:
        assert filt.add(t, trajectory(t))
    assert len(filt) == m
    for t_query in (times[-1] + 2.78e-3, times[-1] - 1e-3, times[-1] + 0.02):
        prediction = filt.predict(t_query)
        truth = trajectory(t_query)
        np.testing.assert_allclose(prediction.pose[:3], truth[:3], rtol=0, atol=EXACT_ATOL,
                                   err_msg=f"positions at t = {t_query}")
        np.testing.assert_allclose(_angle_error(prediction.pose[3:], truth[3:]), 0,
                                   atol=EXACT_ATOL, err_msg=f"angles at t = {t_query}")
        assert np.all((-math.pi < prediction.pose[3:]) & (prediction.pose[3:] <= math.pi))
    fit = filt.fit()
    t_query = times[-1] + 1e-3
    np.testing.assert_allclose(fit.velocity(t_query), coeffs[1] + 2 * coeffs[2] * (t_query - t0),
                               atol=1e-6, err_msg="fitted velocity (derivative: ~1/h error "
                               "amplification of the 1e-12 fit error)")
    np.testing.assert_allclose(fit.acceleration(), 2 * coeffs[2], atol=1e-4,
                               err_msg="fitted acceleration (~1/h^2 amplification)")
    np.testing.assert_allclose(fit.pose(t_query), filt.predict(t_query).pose, atol=EXACT_ATOL,
                               err_msg="fit().pose agrees with predict()")
    assert fit.samples == n


def test_fits_the_available_samples_before_the_buffer_fills():
    trajectory, _, _ = _quadratic(3)
    filt = ConstantAccelerationFilter(n=10)
    for t in _irregular_times(3, 4):
        filt.add(t, trajectory(t))
    t_query = filt.newest_time + 1e-3
    np.testing.assert_allclose(filt.predict(t_query).pose[:3], trajectory(t_query)[:3],
                               atol=EXACT_ATOL, err_msg="4 samples define the quadratic")
    assert filt.fit().samples == 4


@settings(max_examples=40, deadline=None)
@given(order=st.permutations(list(range(16))), m=st.sampled_from([10, 16, 20]))
def test_out_of_order_insertion_equals_sorted_insertion(order, m):
    trajectory, _, _ = _quadratic(4)
    times = _irregular_times(4, 16)
    sorted_filter = ConstantAccelerationFilter(n=10, m=m)
    shuffled_filter = ConstantAccelerationFilter(n=10, m=m)
    for t in times:
        sorted_filter.add(t, trajectory(t))
    for i in order:
        shuffled_filter.add(times[i], trajectory(times[i]))
    t_sorted, p_sorted = sorted_filter.samples()
    t_shuffled, p_shuffled = shuffled_filter.samples()
    np.testing.assert_array_equal(t_shuffled, t_sorted, err_msg="same m newest receive times")
    np.testing.assert_allclose(p_shuffled, p_sorted, rtol=0, atol=STORE_ATOL,
                               err_msg="same stored poses")
    t_query = times[-1] + 2e-3
    np.testing.assert_allclose(shuffled_filter.predict(t_query).pose,
                               sorted_filter.predict(t_query).pose, rtol=0, atol=1e-12,
                               err_msg="same prediction")


def test_sample_older_than_a_full_buffer_is_dropped():
    filt = ConstantAccelerationFilter(n=3, m=4)
    for t in (1.0, 2.0, 3.0, 4.0):
        assert filt.add(t, np.full(6, t))
    assert filt.add(0.5, np.zeros(6)) is False
    assert filt.add(2.5, np.full(6, 2.5)) is True  # evicts t = 1.0
    np.testing.assert_array_equal(filt.samples()[0], [2.0, 2.5, 3.0, 4.0])
    assert filt.add(5.0, np.full(6, 5.0)) is True
    np.testing.assert_array_equal(filt.samples()[0], [2.5, 3.0, 4.0, 5.0])


def test_duplicate_receive_time_replaces_the_sample():
    """Newest arrival wins, so the stored times stay distinct and the fit regular."""
    filt = ConstantAccelerationFilter(n=3)
    for t, x in ((1.0, 0.0), (2.0, 1.0), (3.0, 4.0), (3.0, 9.0), (3.0, 4.0), (2.0, 1.0)):
        filt.add(t, [x, 0, 0, 0, 0, 0])
    times, poses = filt.samples()
    np.testing.assert_array_equal(times, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(poses[:, 0], [0.0, 1.0, 4.0])
    np.testing.assert_allclose(filt.predict(4.0).pose[0], 9.0, atol=EXACT_ATOL,
                               err_msg="x = (t - 1)^2 through the three samples")


@pytest.mark.parametrize("gap", [2.2e-16, 1e-7])
def test_numerically_degenerate_window_raises(gap):
    """Two of three times closer than ~1e-6 of the window: the fit would amplify rounding
    by > 1e6, so it refuses (gap 1e-7 has det/(M00 M11 M22) ~ 2e-14, nonzero)."""
    filt = ConstantAccelerationFilter(n=3)
    for t in (0.0, 1.0, 1.0 + gap):
        filt.add(t, np.zeros(6))
    with pytest.raises(ValueError, match="at least 3 distinct times"):
        filt.predict(2.0)


def test_close_but_regular_window_is_accepted():
    """A 1e-4 relative gap (e.g. two packets 0.3 us apart in a 2.8 ms window) still fits."""
    filt = ConstantAccelerationFilter(n=3)
    for t in (0.0, 1.0, 1.0 + 1e-4):
        filt.add(t, [t * t, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(filt.predict(2.0).pose[0], 4.0, atol=1e-6,
                               err_msg="x = t^2; conditioning ~1e8 costs ~8 digits")


@pytest.mark.parametrize("coordinate", [3, 4, 5])
@pytest.mark.parametrize("rate", [4.0, -4.0])
def test_angle_wraps_across_pi(coordinate, rate):
    """An angle moving through +-pi at 4 rad/s is fitted as one smooth track."""
    times = _irregular_times(5, 10)
    t_cross = times[5]  # the crossing is inside the window

    def angle(t):
        return math.pi * np.sign(rate) + rate * (t - t_cross) + 3.0 * (t - t_cross) ** 2

    filt = ConstantAccelerationFilter()
    for t in times:
        pose = np.zeros(6)
        pose[coordinate] = wrap_angle(angle(t))
        filt.add(t, pose)
    raw = np.array([p[coordinate] for p in filt.samples()[1]])
    assert np.ptp(wrap_angle(raw)) > math.pi, "the raw samples do jump by 2 pi"
    for t_query in (times[-1] + 3e-3, times[2]):
        predicted = filt.predict(t_query).pose[coordinate]
        assert -math.pi < predicted <= math.pi
        np.testing.assert_allclose(_angle_error(predicted, angle(t_query)), 0.0,
                                   atol=EXACT_ATOL, err_msg="prediction across the wrap")


def test_spinning_object_keeps_the_stored_track_bounded():
    filt = ConstantAccelerationFilter()
    times = np.arange(2000) / 360.0
    for t in times:  # 30 rad/s for 5.5 s: ~26 revolutions
        filt.add(t, [0, 0, 0, 0, 0, wrap_angle(30.0 * t)])
    stored = filt.samples()[1][:, 5]
    assert np.all(np.abs(stored) < 2 * math.pi), stored
    t_query = times[-1] + 2e-3
    np.testing.assert_allclose(_angle_error(filt.predict(t_query).pose[5], 30.0 * t_query), 0,
                               atol=EXACT_ATOL, err_msg="linear spin is a quadratic")


def test_wrap_angle_range():
    np.testing.assert_allclose(wrap_angle([math.pi, -math.pi, 3 * math.pi, 0.5]),
                               [math.pi, math.pi, math.pi, 0.5], atol=1e-15,
                               err_msg="(-pi, pi]")


@pytest.mark.parametrize("max_age, age, stale", [(0.05, 0.049, False), (0.05, 0.051, True),
                                                 (0.01, 0.02, True), (0.05, -0.01, False)])
def test_stale_flag(max_age, age, stale):
    filt = ConstantAccelerationFilter(n=3, max_age=max_age)
    for t in (0.0, 0.01, 0.02):
        filt.add(t, np.full(6, 0.1))
    prediction = filt.predict(0.02 + age)
    assert isinstance(prediction, CafPrediction)
    assert prediction.stale is stale
    np.testing.assert_allclose(prediction.age, age, atol=1e-15, err_msg="age")
    np.testing.assert_allclose(prediction.pose, 0.1, atol=EXACT_ATOL,
                               err_msg="a stale prediction still extrapolates")


@pytest.mark.parametrize("count", [0, 1, 2])
def test_fewer_than_three_samples_raise(count):
    filt = ConstantAccelerationFilter()
    for i in range(count):
        filt.add(float(i), np.zeros(6))
    with pytest.raises(ValueError, match=f"holds {count} samples, breaks 'samples >= 3'"):
        filt.predict(1.0)


@pytest.mark.parametrize(
    "t, pose, match",
    [
        (math.nan, np.zeros(6), "t_receive = nan breaks 'finite'"),
        (math.inf, np.zeros(6), "t_receive = inf breaks 'finite'"),
        (0.0, [0, 0, 0, math.nan, 0, 0], r"pose = .* breaks 'all entries finite' .*\(3,\)"),
        (0.0, [math.inf, 0, 0, 0, 0, 0], "pose = .* breaks 'all entries finite'"),
        (0.0, [1e308, 1e308, 0, 0, 0, math.inf], "pose = .* breaks 'all entries finite'"),
        (0.0, np.zeros(5), r"pose has shape \(5,\), expected \(6\)"),
        (0.0, np.zeros((2, 6)), r"pose has shape \(2, 6\), expected \(6\)"),
        ("now", np.zeros(6), "t_receive = 'now', pose = .* are not a number"),
        (0.0, ["x", 0, 0, 0, 0, 0], "t_receive = 0.0, pose = .* are not a number"),
    ],
)
def test_add_rejects_bad_input(t, pose, match):
    filt = ConstantAccelerationFilter()
    with pytest.raises(ValueError, match=match):
        filt.add(t, pose)
    assert len(filt) == 0, "a rejected sample is not stored"


def test_add_accepts_huge_finite_values():
    """The one-sum finiteness shortcut must not reject finite entries whose sum overflows."""
    filt = ConstantAccelerationFilter(n=3)
    assert filt.add(0.0, [1e308, 1e308, 0, 0, 0, 0])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(n=2), "n = 2 breaks 'integer n >= 3'"),
        (dict(n=3.5), "n = 3.5 breaks"),
        (dict(n=10, m=9), "m = 9 breaks 'integer m >= n = 10'"),
        (dict(max_age=0.0), "max_age = 0.0 breaks 'max_age > 0'"),
        (dict(max_age=math.nan), "max_age = nan breaks 'finite'"),
    ],
)
def test_constructor_rejects_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ConstantAccelerationFilter(**kwargs)


def test_predict_rejects_non_finite_query():
    filt = ConstantAccelerationFilter(n=3)
    for t in (0.0, 1.0, 2.0):
        filt.add(t, np.zeros(6))
    with pytest.raises(ValueError, match="t_query = nan breaks 'finite'"):
        filt.predict(math.nan)
    with pytest.raises(ValueError, match="t_query = None is not a number"):
        filt.predict(None)


def test_clear_empties_the_buffer():
    filt = ConstantAccelerationFilter(n=3)
    for t in (0.0, 1.0, 2.0):
        filt.add(t, np.zeros(6))
    filt.clear()
    assert len(filt) == 0
    with pytest.raises(ValueError, match="holds 0 samples"):
        filt.predict(3.0)


# ---------------------------------------------------------------------------------------
# Delayed 360 Hz stream queried at 500 Hz (Sec. 3.2.1 delays, Sec. 3.3.2 rates)
# ---------------------------------------------------------------------------------------


def _smooth_motion(t):
    """A smooth 6-DOF motion; yaw spins through +-pi at 2 rad/s."""
    t = np.asarray(t, dtype=float)[..., None]
    amplitude = np.array([0.2, 0.15, 0.1, 0.4, 0.3, 0.0])
    omega = 2 * np.pi * np.array([0.8, 0.6, 1.1, 0.5, 0.7, 0.0])
    pose = amplitude * np.sin(omega * t + np.arange(6.0))
    pose[..., 5] = wrap_angle(3.0 - 2.0 * t[..., 0])
    return pose


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_prediction_beats_newest_raw_sample_under_random_delay(seed):
    """Capture at 360 Hz, delay N(0.2, 0.05) ms + N(0.065, 1.3) ms clipped at 0 (Sec. 3.2.1)
    plus 0.5 % spikes of +20 ms, receive-time stamps, queries at 500 Hz."""
    rng = np.random.default_rng(seed)
    duration = 2.0
    t_capture = np.arange(0.0, duration, 1 / 360)
    delay = (np.clip(rng.normal(0.2e-3, 0.05e-3, t_capture.size), 0, None)
             + np.clip(rng.normal(0.065e-3, 1.3e-3, t_capture.size), 0, None))
    spikes = rng.random(t_capture.size) < 0.005
    delay[spikes] += 20e-3
    t_receive = t_capture + delay
    poses = _smooth_motion(t_capture)
    arrival = np.argsort(t_receive, kind="stable")

    filt = ConstantAccelerationFilter(n=10, m=10)
    queries = np.arange(0.05, duration, 1 / 500)
    caf_errors, raw_errors = np.empty((queries.size, 6)), np.empty((queries.size, 6))
    next_arrival, newest = 0, None
    for i, t_query in enumerate(queries):
        while next_arrival < arrival.size and t_receive[arrival[next_arrival]] <= t_query:
            k = arrival[next_arrival]
            filt.add(t_receive[k], poses[k])
            newest = poses[k]
            next_arrival += 1
        truth = _smooth_motion(t_query)
        for errors, estimate in ((caf_errors, filt.predict(t_query).pose), (raw_errors, newest)):
            errors[i] = estimate - truth
            errors[i, 3:] = wrap_angle(errors[i, 3:])
    caf_rms = np.sqrt(np.mean(caf_errors**2, axis=0))
    raw_rms = np.sqrt(np.mean(raw_errors**2, axis=0))
    # Seeds 0-4 give ratios 0.41-0.59 per coordinate; 0.75 still demands a clear gain.
    assert np.all(caf_rms < 0.75 * raw_rms), (caf_rms / raw_rms, spikes.sum())


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fast_paths_equal_add_and_predict(seed):
    """add_values / predict_values / copy (the station's hot path) give add / predict's
    numbers exactly, out-of-order and duplicate samples included."""
    rng = np.random.default_rng(seed)
    slow, fast = ConstantAccelerationFilter(n=8, m=10), ConstantAccelerationFilter(n=8, m=10)
    times = 500.0 + np.cumsum(rng.uniform(0.2e-3, 6e-3, 40))
    times[[7, 20]] = times[[5, 17]]  # exact duplicates
    rng.shuffle(times[25:32])  # out of order
    for t in times:
        pose = rng.uniform(-3.5, 3.5, 6)
        assert slow.add(t, pose) == fast.add_values(float(t), pose.tolist())
        if len(slow) >= 3:
            prediction = slow.predict(t + 1e-3)
            values, age = fast.predict_values(float(t) + 1e-3)
            assert prediction.pose.tolist() == values and prediction.age == age
        clone = fast.copy()
        np.testing.assert_array_equal(clone.samples()[1], fast.samples()[1])
        clone.add_values(float(t) + 1.0, [0.0] * 6)  # the copy shares no buffer
        assert len(clone) != len(fast) or clone.newest_time != fast.newest_time
    for a, b in zip(slow.samples(), fast.samples(), strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("t, pose", [(float("nan"), [0.0] * 6), (1.0, [0.0] * 5),
                                     (1.0, [0.0] * 5 + [math.inf]), (1.0, ["a"] * 6)])
def test_add_values_rejects_what_add_rejects(t, pose):
    with pytest.raises(ValueError):
        ConstantAccelerationFilter().add_values(t, pose)
