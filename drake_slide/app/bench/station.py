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

* ``regrasp.default_wall``: wall time of the default ``drake-slide regrasp`` (the
  thesis regrasp, 3 iterations on the station, figures and replay.html written to a
  temporary folder), run once in-process (process start-up and imports excluded, about
  2 s). Target <= 120 s. Baseline: the same 3 iterations, same planner, on the
  analytic executor (``planning.pinch.iterate.AnalyticExecutor``, true mu 0.17). One repeat
  each: a run takes most of a minute. ``--quick`` runs 1 iteration (no target).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tempfile
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.trajectories import PiecewisePolynomial

from drake_slide.app.bench.harness import BenchResult, compare, register
from hardware_sim.common.controller import joint_reference
from hardware_sim.pinch.hand_motion import plan_from_hand_motion, velocity_pulse_hand_motion
from hardware_sim.pinch.models import exact_arm3r
from hardware_sim.pinch.scenario import Scenario, load_scenario
from hardware_sim.pinch.station import build_bare_plant, build_station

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


_TIMERS: dict[tuple, StationTimer] = {}
_WALL: dict[bool, BenchResult] = {}


def _hold_timer(quick: bool) -> StationTimer:
    key = ("hold", quick)
    if key not in _TIMERS:
        _TIMERS[key] = StationTimer(load_scenario(), horizon=0.3 if quick else 1.0)
    return _TIMERS[key]


def _slide_reference(station, simulator) -> None:
    """Make the next run a sharp hand motion that slides the object (Sec. 4.1 style)."""
    scenario = station.scenario
    t0 = simulator.get_context().get_time()
    angle = math.radians(120.0)
    motion = velocity_pulse_hand_motion(
        start=station.hand_pose(simulator.get_context()),
        direction=[math.cos(angle), math.sin(angle)], peak_speed=0.5, rise_time=0.04,
        fall_time=0.04, hold_before=0.02, hold_after=0.2)
    plan = plan_from_hand_motion(motion, r_f_B=scenario.initial.grasp.r_f_B,
                                 arm=exact_arm3r())
    q_now = station.controller.reference.value(t0)[:, 0]
    station.controller.set_reference(joint_reference(
        t0=t0, q_now=q_now, q_start=q_now, approach_duration=0.0, joint_q=plan.joint_q,
        hold=q_now))


@register("station.rtf", "station real-time factor with patch contact (target RTF >= 1)")
def bench_station_rtf(quick: bool) -> BenchResult:
    timer = _hold_timer(quick)
    result = _pair("station.rtf", f"station holding the grasp, wall s per simulated s "
                   f"({timer.horizon:g} s runs)", timer, quick)
    _WALL[quick] = result
    return _describe(result, timer)


@register("station.rtf_sliding", "station real-time factor while the object slides")
def bench_station_rtf_sliding(quick: bool) -> BenchResult:
    key = ("slide", quick)
    if key not in _TIMERS:
        _TIMERS[key] = StationTimer(load_scenario(scenario_name="Centered"), horizon=0.3,
                                    prepare=_slide_reference)
    timer = _TIMERS[key]
    result = _pair("station.rtf_sliding", "station during a sharp hand motion (the object "
                   "slides ~mm), wall s per simulated s (0.3 s runs)", timer, quick)
    return _describe(result, timer)


@register("station.overhead", "controller + vision + CAF cost over the bare plant "
          "(target <= 10 %)")
def bench_station_overhead(quick: bool) -> BenchResult:
    timer = _hold_timer(quick)
    if quick not in _WALL:
        _WALL[quick] = _pair("station.rtf", "", timer, quick)
    wall = _WALL[quick]
    station = np.array(timer.cpu["station"])
    bare = np.array(timer.cpu["bare"])
    n = min(len(station), len(bare))
    ratios = 100.0 * (station[:n] / bare[:n] - 1.0)
    return BenchResult(
        name="station.overhead",
        description="station CPU time over the bare plant's (torque replay), in percent",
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
        extra={"overhead in wall time [%]": round(
                   100.0 * (wall.median / wall.baseline_median - 1.0), 1),
               "station CPU s per simulated s": round(timer.cpu_per_second("station"), 4),
               "bare plant CPU s per simulated s": round(timer.cpu_per_second("bare"), 4)},
    )


@register("regrasp.default_wall", "default `drake-slide regrasp` wall time (target <= 120 s)")
def bench_regrasp_default_wall(quick: bool) -> BenchResult:
    from hardware_sim.pinch.regrasp import StationPlanner
    from planning.pinch.iterate import AnalyticExecutor, iterate_regrasp
    from planning.pinch.problems import THESIS_GOAL, THESIS_INIT

    iterations = 1 if quick else 3
    outcome = {}

    def station_run():
        # The command as a user runs it (a fresh interpreter: imports included).
        with tempfile.TemporaryDirectory() as out:
            done = subprocess.run(
                [sys.executable, "-m", "drake_slide.app.cli", "regrasp", "--out", out,
                 "--quiet", "--json", "--iterations", str(iterations)],
                capture_output=True, text=True, check=False)
            if done.returncode != 0:
                raise RuntimeError(f"drake-slide regrasp exited with {done.returncode}: "
                                   f"{done.stderr.strip().splitlines()[-1:]}")
            outcome["station"] = json.loads(done.stdout)

    def analytic_run():
        report = iterate_regrasp(AnalyticExecutor(THESIS_INIT), THESIS_GOAL,
                                 iterations=iterations, planner=StationPlanner())
        outcome["analytic"] = report.summary()

    result = compare(
        name="regrasp.default_wall",
        description=f"default drake-slide regrasp ({iterations} iteration(s) on the station, "
                    "figures, replay), wall s",
        run=station_run, baseline=analytic_run,
        baseline_name=f"the same {iterations} iteration(s) on the analytic executor",
        unit="s", repeats=1, warmup=False, limit=None if quick else 120.0)
    station = outcome["station"]
    result.extra.update({
        "final error, station [mm, mm, deg]": [round(v, 2) for v in
                                               station["final_error_true_mm_mm_deg"]],
        "final error, analytic executor [mm, mm, deg]": [
            round(v, 2) for v in outcome["analytic"]["final_error_mm_mm_deg"]],
        "station sim time [s]": round(station["timing_s"]["sim_total"], 2),
        "planning time [s]": round(station["timing_s"]["planning_total"], 2),
        "figures + replay [s]": round(station["timing_s"]["outputs"], 2),
    })
    return result
