"""Benchmarks of the chapter-5 Allegro spring station (``drake-slide bench --only 'spring*'``).

* ``spring_station.rtf``: wall seconds per simulated second of the whole spring station
  (333 Hz hand controller, 500 Hz WAM controller and reference, motion capture, CAF,
  loggers) holding the default grasp, beside the same-run baseline: the bare plant
  (same models, contact and initial state, no controllers, sensor or loggers) with its
  actuation fixed at the torques the station's controllers hold at the start. Both
  restart from the same state on every repeat and alternate. Target <= 1 s/s (a
  real-time factor >= 1).
* ``spring_regrasp.default_wall``: wall time of the default ``drake-slide
  spring-regrasp`` (identification run, identification, planning, execution, figures),
  in-process, once. Target <= 120 s. Baseline: the same identification and planning on
  the quasistatic model's synthetic recording (no station), i.e. what the physics adds.
  ``--quick`` shortens both station runs (no target).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator

from drake_slide.app.bench.harness import BenchResult, compare, register
from hardware_sim.spring.scenario import load_spring_scenario
from hardware_sim.spring.station import build_spring_bare_plant, build_spring_station

__all__ = []


def _rtf_pair(horizon: float):
    scenario = load_spring_scenario()
    station = build_spring_station(scenario=scenario, loggers=False)
    simulator = station.create_simulator()
    saved = simulator.get_context().Clone()
    context = simulator.get_mutable_context()
    torque_hand = station.diagram.GetOutputPort("hand.torque_commanded").Eval(context)
    torque_wam = station.diagram.GetOutputPort("wam.torque_commanded").Eval(context)
    bare, plant, models = build_spring_bare_plant(scenario=scenario)
    bare_sim = Simulator(bare)
    bare_context = bare_sim.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(bare_context)
    plant.get_actuation_input_port(models.hand).FixValue(plant_context, torque_hand)
    plant.get_actuation_input_port(models.wam).FixValue(plant_context, torque_wam)
    bare_saved = bare_context.Clone()

    keep = (station, bare, plant)  # the simulators do not own their diagrams

    def run_station():
        assert keep
        context.SetTimeStateAndParametersFrom(saved)
        simulator.Initialize()
        simulator.AdvanceTo(horizon)

    def run_bare():
        bare_context.SetTimeStateAndParametersFrom(bare_saved)
        bare_sim.Initialize()
        bare_sim.AdvanceTo(horizon)

    return run_station, run_bare


@register("spring_station.rtf", "spring station real-time factor (target RTF >= 1)")
def bench_spring_station_rtf(quick: bool) -> BenchResult:
    horizon = 0.2 if quick else 0.5
    run_station, run_bare = _rtf_pair(horizon)
    return compare(
        name="spring_station.rtf",
        description=f"spring station holding the grasp, wall s per simulated s ({horizon:g} s)",
        run=run_station, baseline=run_bare,
        baseline_name="bare plant, actuation fixed (no controllers, vision, CAF)",
        unit="s", scale=1.0 / horizon, repeats=3 if quick else 5,
        limit=None if quick else 1.0)


@register("spring_regrasp.default_wall",
          "default `drake-slide spring-regrasp` wall time (target <= 120 s)")
def bench_spring_regrasp_wall(quick: bool) -> BenchResult:
    from drake_slide.params import SpringGraspParams
    from planning.spring.fcmap import SpringRegraspConfig, compute_fcmap, most_robust_curve
    from planning.spring.identify import identify_spring_parameters, make_synthetic_trajectory
    from planning.spring.regrasp import plan_spring_regrasp

    text = "{}"
    if quick:
        text = "{identification: {travel: 0.03, duration: 1.0, samples: 500}, " \
               "regrasp: {sticking_time: 0.5, sliding_time: 3.0}}"
    outcome = {}

    def station_run():
        # The command as a user runs it (a fresh interpreter: imports included).
        with tempfile.TemporaryDirectory() as out:
            done = subprocess.run(
                [sys.executable, "-m", "drake_slide.app.cli", "spring-regrasp", "--out",
                 str(Path(out) / "run"), "--json", "--scenario-text", text],
                capture_output=True, text=True, check=False)
            outcome["code"] = done.returncode

    def model_run():
        scenario = load_spring_scenario(scenario_text=text)
        ident = scenario.identification
        trajectory = make_synthetic_trajectory(seed=0, samples=ident.samples,
                                               duration=ident.duration, travel=ident.travel,
                                               initial_heights=ident.initial_heights,
                                               truth=SpringGraspParams())
        fit = identify_spring_parameters(trajectory)
        run = scenario.regrasp
        config = SpringRegraspConfig(fingers=fit.parameters, start=run.start, goal=run.goal,
                                     sticking_time=run.sticking_time,
                                     sliding_time=run.sliding_time, grid_size=run.grid_size)
        fcmap = compute_fcmap(config)
        plan_spring_regrasp(config, fcmap=fcmap, curve=most_robust_curve(config, fcmap))

    result = compare(
        name="spring_regrasp.default_wall",
        description="default drake-slide spring-regrasp (both station runs, identification, "
                    "planning, figures), wall s",
        run=station_run, baseline=model_run,
        baseline_name="identification + planning on the quasistatic model's synthetic data",
        unit="s", repeats=1, warmup=False, limit=None if quick else 120.0)
    result.extra["exit_code"] = outcome.get("code")
    return result


_ = np
