"""Benchmarks of the constant acceleration filter (thesis Sec. 3.3); imported by the registry.

``caf.predict`` times one prediction *including the least-squares fit* (the fit cache is
cleared before every call, as if a new sample had just arrived) against per-coordinate
``numpy.polyfit`` + ``numpy.polyval`` on the same buffer, in the same run. The target is
10 us at n = 10 (the thesis' C++ took 0.1 ms, Sec. 3.3.1). The cached-fit prediction and
the 360 Hz add + predict pair are reported as extras.
"""

from __future__ import annotations

import numpy as np

from drake_slide.app.bench import harness as bench
from drake_slide.caf import ConstantAccelerationFilter, wrap_angle


def _stream(n: int, seed: int = 7):
    """A filter holding n samples of a smooth 6-DOF motion received at ~360 Hz, jittered."""
    rng = np.random.default_rng(seed)
    times = 1234.5 + np.arange(n) / 360.0 + rng.normal(0.0, 2e-4, n)
    omega = np.array([3.0, 2.0, 4.0, 5.0, 1.5, 7.0])

    def pose(t):
        return np.concatenate([0.3 * np.sin(omega[:3] * t), wrap_angle(omega[3:] * t)])

    filt = ConstantAccelerationFilter(n=n)
    for t in times:
        filt.add(t, pose(t))
    return filt, pose


@bench.register("caf.predict", "CAF fit + predict of a 6-DOF pose, n = m = 10 (Sec. 3.3)")
def bench_caf_predict(quick: bool) -> bench.BenchResult:
    n = 10
    filt, pose = _stream(n)
    t_query = filt.newest_time + 1.5e-3
    times, poses = filt.samples()  # the same buffer for the baseline
    t_ref = times[-1]

    def ours():
        filt._fit = None  # force the fit: benchmark the cold path, not the cache
        return filt.predict(t_query)

    def baseline():
        out = np.array([
            np.polyval(np.polyfit(times - t_ref, poses[:, j], 2), t_query - t_ref)
            for j in range(6)
        ])
        out[3:] = wrap_angle(out[3:])
        return out

    difference = float(np.max(np.abs(ours().pose - baseline())))
    repeats, calls = (3, 200) if quick else (9, 2000)
    result = bench.compare(
        name="caf.predict",
        description="CAF fit + predict of a 6-DOF pose, n = m = 10 (Sec. 3.3)",
        run=ours,
        baseline=baseline,
        baseline_name="per-coordinate numpy.polyfit + numpy.polyval, same buffer",
        unit="us",
        scale=1e6,
        calls_per_repeat=calls,
        repeats=repeats,
        limit=10.0,
        extra={"max |CAF - polyfit| over the pose": f"{difference:.2e}"},
    )

    warm = [bench.time_calls(lambda: filt.predict(t_query), calls) * 1e6
            for _ in range(repeats)]
    stream_time = [filt.newest_time]

    def add_and_predict():
        stream_time[0] += 1.0 / 360.0
        filt.add(stream_time[0], pose(stream_time[0]))
        return filt.predict(stream_time[0] + 1e-3)

    # add_and_predict also evaluates pose() outside the filter; subtract its cost so the
    # extra reports the filter's share only.
    sample_cost = np.median([bench.time_calls(lambda: pose(stream_time[0]), calls) * 1e6
                             for _ in range(repeats)])
    streamed = np.median([bench.time_calls(add_and_predict, calls) * 1e6
                          for _ in range(repeats)]) - sample_cost
    result.extra["predict with cached fit (us, median)"] = f"{np.median(warm):.2f}"
    result.extra["add + predict at 360 Hz, filter only (us, median)"] = f"{streamed:.2f}"
    return result
