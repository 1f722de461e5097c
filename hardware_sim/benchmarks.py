"""Benchmarks of the simulated station (``drake-slide bench --only 'station.*'``).

* ``station.rtf``: wall seconds per simulated second of the whole station (controller,
  motion capture, CAF, loggers) holding the object in the patch-contact grasp, beside
  the same-run baseline: the bare plant stepped alone (same models, contact and initial
  state; no controller, sensor, filter or loggers) driven open loop by a replay of the
  torques the station's controller commanded. The replay reproduces the station's
  motion (checked: final states agree), so both runs do the same contact work and the
  difference is what the controller, vision and CAF cost. Target <= 1 s/s, i.e. a
  real-time factor >= 1.
* ``station.overhead``: that difference in percent of the bare plant's time, in
  process CPU time (other processes on a shared machine inflate wall time; the wall
  number is reported beside it). Target <= 10 %.
* ``station.rtf_sliding``: the same pair during a sharp hand motion that makes the
  object slide between the pads.

Both runs of a pair restart from the same settled state on every repeat and alternate,
so machine noise hits both.
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.trajectories import PiecewisePolynomial

from drake_slide.bench import BenchResult, compare, register
from hardware_sim.scenario import Scenario, load_scenario
from hardware_sim.station import build_bare_plant, build_station

__all__ = ["StationTimer"]


class StationTimer:
    """The station and its replay baseline, both restarted from one settled state."""

    def __init__(self, scenario: Scenario, *, horizon: float, settle: float = 0.1,
                 prepare=None):
        """``prepare(station, simulator)`` may set a reference before the timed runs."""
        self.horizon = float(horizon)
        self.station = build_station(scenario=scenario)
        self.station_sim = self.station.create_simulator()
        self.station_sim.AdvanceTo(settle)
        if prepare is not None:
            prepare(self.station, self.station_sim)
        context = self.station_sim.get_context()
        self._station_saved = context.Clone()
        plant_context = self.station.plant_context(context)
        x0 = self.station.plant.GetPositionsAndVelocities(plant_context)
        # One untimed station run records the torques the baseline replays.
        self.station_sim.AdvanceTo(settle + self.horizon)
        torque_log = self.station.loggers["wam_torque"].FindLog(context)
        times, torques = torque_log.sample_times(), torque_log.data()
        keep = times >= settle - 1e-12
        self.station_final = self.station.plant.GetPositionsAndVelocities(plant_context).copy()
        replay = PiecewisePolynomial.ZeroOrderHold(
            np.append(times[keep], times[keep][-1] + 1.0),
            np.hstack([torques[:, keep], torques[:, keep][:, -1:]]))
        self.bare, self.bare_plant, models = build_bare_plant(scenario=scenario,
                                                              replay_torque=replay)
        bare_context = self.bare.CreateDefaultContext()
        bare_context.SetTime(settle)
        self.bare_plant.SetPositionsAndVelocities(
            self.bare_plant.GetMyMutableContextFromRoot(bare_context), x0)
        self.bare_sim = Simulator(self.bare, bare_context)
        self.bare_sim.Initialize()
        self._bare_saved = bare_context.Clone()
        self.cpu = {"station": [], "bare": []}

    def _advance(self, simulator, saved, key: str) -> None:
        context = simulator.get_context()
        context.SetTimeStateAndParametersFrom(saved)
        simulator.Initialize()
        start = time.process_time()
        simulator.AdvanceTo(saved.get_time() + self.horizon)
        self.cpu[key].append(time.process_time() - start)

    def run_station(self) -> None:
        self._advance(self.station_sim, self._station_saved, "station")

    def run_bare(self) -> None:
        self._advance(self.bare_sim, self._bare_saved, "bare")

    def replay_mismatch(self) -> float:
        """Largest |state difference| between the station and its replay after a run."""
        context = self.bare_plant.GetMyContextFromRoot(self.bare_sim.get_context())
        return float(np.max(np.abs(self.bare_plant.GetPositionsAndVelocities(context)
                                   - self.station_final)))

    def cpu_per_second(self, key: str) -> float:
        return float(np.median(self.cpu[key]) / self.horizon)


def _pair(name: str, description: str, timer: StationTimer, quick: bool) -> BenchResult:
    return compare(
        name=name,
        description=description,
        run=timer.run_station,
        baseline=timer.run_bare,
        baseline_name="bare plant replaying the station's torques (no controller, vision, "
                      "CAF)",
        unit="s",
        scale=1.0 / timer.horizon,
        repeats=2 if quick else 5,
        limit=1.0,
    )


def _describe(result: BenchResult, timer: StationTimer) -> BenchResult:
    config = timer.station.scenario
    cpu_station, cpu_bare = timer.cpu_per_second("station"), timer.cpu_per_second("bare")
    result.extra.update({
        "real-time factor (wall)": round(1.0 / result.median, 3),
        "bare-plant real-time factor (wall)": round(1.0 / result.baseline_median, 3),
        "real-time factor (CPU time)": round(1.0 / cpu_station, 3),
        "overhead over the bare plant, CPU time [%]": round(
            100 * (cpu_station / cpu_bare - 1), 1),
        "time step [s], pad resolution hint [m]": (config.plant_config.time_step,
                                                   config.contact.pad_resolution_hint),
        "replay state mismatch": f"{timer.replay_mismatch():.2e}",
    })
    return result


_TIMERS: dict[bool, StationTimer] = {}


def _hold_timer(quick: bool) -> StationTimer:
    if quick not in _TIMERS:
        _TIMERS[quick] = StationTimer(load_scenario(), horizon=0.3 if quick else 1.0)
    return _TIMERS[quick]


@register("station.rtf", "station real-time factor with patch contact (target RTF >= 1)")
def bench_station_rtf(quick: bool) -> BenchResult:
    timer = _hold_timer(quick)
    result = _pair("station.rtf", f"station holding the grasp, wall s per simulated s "
                   f"({timer.horizon:g} s runs)", timer, quick)
    return _describe(result, timer)


@register("station.overhead", "controller + vision + CAF cost over the bare plant "
          "(target <= 10 %)")
def bench_station_overhead(quick: bool) -> BenchResult:
    timer = _hold_timer(quick)
    if not timer.cpu["station"]:
        _pair("station.rtf", "", timer, quick)
    station = np.array(timer.cpu["station"])
    bare = np.array(timer.cpu["bare"])
    n = min(len(station), len(bare))
    ratios = 100.0 * (station[:n] / bare[:n] - 1.0)
    wall = 100.0 * (timer.cpu_per_second("station") / timer.cpu_per_second("bare") - 1.0)
    return BenchResult(
        name="station.overhead",
        description="station CPU time over the bare plant's (replay), in percent",
        unit="%",
        median=float(np.median(ratios)),
        p25=float(np.percentile(ratios, 25)),
        p75=float(np.percentile(ratios, 75)),
        baseline_name="bare plant (0 % by definition)",
        baseline_median=0.0,
        baseline_p25=0.0,
        baseline_p75=0.0,
        limit=10.0,
        repeats=n,
        extra={"overhead of the medians [%]": round(wall, 1),
               "station CPU s per simulated s": round(timer.cpu_per_second("station"), 4),
               "bare plant CPU s per simulated s": round(timer.cpu_per_second("bare"), 4)},
    )
