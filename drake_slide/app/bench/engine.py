"""Benchmarks of the execution engines (``drake-slide bench --only 'engine.*'``).

Every entry runs the same 8 seeded trials (:func:`hardware_sim.pinch.trials.run_trial`,
a short-horizon configuration: 1 iteration -- plan on the station's 3R model, approach,
execute, settle -- with a fast approach, as in the tests), through
:func:`hardware_sim.common.engine.run_tasks`:

* ``engine.local_scaling``: wall time on a local pool of 2 worker processes, beside the
  same trials run one after another in this process (``workers=1``). Target: 2 workers
  >= 1.8x faster, i.e. median <= baseline / 1.8.
* ``engine.dask_scaling``: the same on an embedded Dask LocalCluster of 2 workers,
  beside a LocalCluster of 1 worker. Same target.
* ``engine.dask_overhead``: Dask's per-task overhead in percent of a trial's wall time,
  on a 1-worker LocalCluster (tasks run one after another): (time from the first result
  to the last - the in-worker wall times of the later trials) / 7 / mean trial wall --
  scheduling, (de)serialisation and result transfer. The one-time start-up (cluster,
  worker imports; before the first result) is reported beside it, and the whole-run
  overhead (wall - sum of trial walls) in percent of the trials' walls. Baseline: the
  same for the trials run in this process. Target <= 5 %.

Each scaling entry alternates 1- and 2-worker runs, three times each (once with
``--quick``), and compares the medians: the machine's speed drifts by up to ~30 % over
minutes. The machine's 2 cores are shared, so scaling numbers are a lower bound of what
an idle machine gives: ``cpu_count``, the load average at the start, and the trials' CPU
time over their wall time (< 1 when other processes take the cores) are reported beside
them. ``--quick``
runs 8 station holds of 0.5 s (:func:`~hardware_sim.pinch.trials.run_hold`: build the
station, simulate with motion capture and CAF; no planning) instead, with the same
targets (the overhead target then holds against a task ~10x shorter than a trial).
"""

from __future__ import annotations

import os
import time

import numpy as np

from drake_slide.app.bench.harness import BenchResult, register
from hardware_sim.common.engine import Engine, Task, run_tasks

__all__ = ["TRIAL_TEXT", "bench_tasks"]

# The short-horizon trial: one iteration with a fast approach (tests/test_trials.py).
TRIAL_TEXT = "{executor: {approach_max_velocity: 2.0, approach_max_acceleration: 6.0}}"
TRIALS = 8
SEED = 3
REPEATS = 3  # alternating 1- and 2-worker runs per scaling entry (1 with --quick)

_RUNS: dict[tuple, dict] = {}


def bench_tasks(quick: bool):
    """The function and the tasks every engine entry runs."""
    from hardware_sim.pinch.trials import run_hold, run_trial

    if quick:
        return run_hold, [Task(f"hold{i}", dict(seed=i, duration=0.5))
                          for i in range(TRIALS)]
    return run_trial, [Task(f"trial{i}", dict(index=i, seed=SEED, iterations=1,
                                              scenario_text=TRIAL_TEXT))
                       for i in range(TRIALS)]


def _run(kind: str, workers: int, quick: bool, repeat: int = 0) -> dict:
    """Wall time of the bench tasks on an engine (cached per configuration and repeat)."""
    key = (kind, workers, quick, repeat)
    if key not in _RUNS:
        function, tasks = bench_tasks(quick)
        load = os.getloadavg()[0]
        finished = []  # (time, task key) of each result, as it arrives
        start = time.perf_counter()
        outcomes = run_tasks(function, tasks, engine=Engine(kind, workers=workers),
                             progress=lambda outcome, done, total: finished.append(
                                 (time.perf_counter(), outcome.task.key)))
        wall = time.perf_counter() - start
        failed = [o.task.key for o in outcomes if not o.ok]
        if failed:
            raise RuntimeError(f"bench tasks failed on {kind} x {workers}: {failed}")
        walls = np.array([o.result["wall_time_s"] for o in outcomes])
        cpus = np.array([o.result.get("cpu_time_s", np.nan) for o in outcomes])
        by_key = {o.task.key: o.result["wall_time_s"] for o in outcomes}
        # With one worker the tasks run one after another: from the first result to the
        # last the worker should be busy with the later tasks only; the rest is the
        # per-task overhead (scheduling, (de)serialisation, result transfer). Before the
        # first result: start-up (cluster, worker imports) and the first task.
        steady = ((finished[-1][0] - finished[0][0] - sum(by_key[k] for _, k in finished[1:]))
                  / max(len(finished) - 1, 1))
        startup = finished[0][0] - start - by_key[finished[0][1]]
        _RUNS[key] = {"wall": wall, "task_walls": walls, "task_cpu": cpus,
                      "steady_overhead": steady, "startup": startup,
                      "load": load, "numbers": [o.result.get("final_error_true_mm_mm_deg",
                                                             o.result.get("object_estimate"))
                                                for o in outcomes]}
    return _RUNS[key]


def _scaling(name: str, kind: str, baseline_kind: str, quick: bool) -> BenchResult:
    # The machine's speed drifts by up to ~30 % over minutes (shared host): the 1- and
    # 2-worker runs alternate, REPEATS times each, and the ratio is of the medians.
    repeats = 1 if quick else REPEATS
    ones, twos = [], []
    for r in range(repeats):
        ones.append(_run(baseline_kind, 1, quick, r))
        twos.append(_run(kind, 2, quick, r))
    one_walls = np.array([run["wall"] for run in ones])
    two_walls = np.array([run["wall"] for run in twos])
    one_wall, two_wall = float(np.median(one_walls)), float(np.median(two_walls))
    one, two = ones[0], twos[0]
    same = all(run["numbers"] == one["numbers"] for run in ones + twos)
    startup_one = float(np.median([run["startup"] for run in ones]))
    startup_two = float(np.median([run["startup"] for run in twos]))
    return BenchResult(
        name=name,
        description=f"{len(one['task_walls'])} {'station holds' if quick else 'trials'} "
                    f"on {Engine(kind, workers=2).describe()}, wall s",
        unit="s", median=two_wall, p25=float(np.percentile(two_walls, 25)),
        p75=float(np.percentile(two_walls, 75)),
        baseline_name=f"the same on {Engine(baseline_kind, workers=1).describe()}",
        baseline_median=one_wall, baseline_p25=float(np.percentile(one_walls, 25)),
        baseline_p75=float(np.percentile(one_walls, 75)),
        limit=one_wall / 1.8, repeats=repeats,
        extra={"speedup (1 worker / 2 workers, medians)": round(one_wall / two_wall, 2),
               "speedup of each alternating pair": [round(float(a / b), 2) for a, b in
                                                    zip(one_walls, two_walls, strict=True)],
               "speedup without the start-up (pool/cluster start, worker imports)": round(
                   (one_wall - startup_one) / (two_wall - startup_two), 2),
               "start-up [s] (1 worker, 2 workers)": (round(startup_one, 2),
                                                      round(startup_two, 2)),
               "same numbers with 1 and 2 workers, every repeat": same,
               "mean trial wall [s] (1 worker, 2 workers)": (
                   round(float(np.mean([r["task_walls"].mean() for r in ones])), 2),
                   round(float(np.mean([r["task_walls"].mean() for r in twos])), 2)),
               "trial CPU / wall (1 worker, 2 workers)": (
                   round(float(np.nanmean(one["task_cpu"] / one["task_walls"])), 2),
                   round(float(np.nanmean(two["task_cpu"] / two["task_walls"])), 2)),
               "cpu_count, 1-min load average at start": (os.cpu_count(),
                                                          round(one["load"], 2))},
    )


@register("engine.local_scaling", "8 short trials, local pool of 2 vs 1 worker "
          "(target 2 workers >= 1.8x)")
def bench_local_scaling(quick: bool) -> BenchResult:
    return _scaling("engine.local_scaling", "local", "local", quick)


@register("engine.dask_scaling", "8 short trials, Dask LocalCluster of 2 vs 1 worker "
          "(target 2 workers >= 1.8x)")
def bench_dask_scaling(quick: bool) -> BenchResult:
    return _scaling("engine.dask_scaling", "dask", "dask", quick)


@register("engine.dask_overhead", "Dask per-task overhead in % of a trial's wall "
          "(target <= 5 %)")
def bench_dask_overhead(quick: bool) -> BenchResult:
    def overhead(run):
        return 100.0 * run["steady_overhead"] / run["task_walls"].mean()

    dask_run, local_run = _run("dask", 1, quick), _run("local", 1, quick)
    ours, theirs = overhead(dask_run), overhead(local_run)
    return BenchResult(
        name="engine.dask_overhead",
        description="per-task overhead of a 1-worker LocalCluster in % of the mean task "
                    "wall: (time from the first result to the last - the later tasks' "
                    "in-worker walls) / (tasks - 1)",
        unit="%", median=ours, p25=ours, p75=ours,
        baseline_name="the same for the trials run in this process",
        baseline_median=theirs, baseline_p25=theirs, baseline_p75=theirs,
        limit=5.0, repeats=1,
        extra={"Dask overhead per task [s]": round(dask_run["steady_overhead"], 3),
               "one-time start-up: cluster, worker imports [s]": round(
                   dask_run["startup"], 2),
               "start-up + per-task overhead over the whole run, % of the tasks' walls": round(
                   100.0 * (dask_run["wall"] - dask_run["task_walls"].sum())
                   / dask_run["task_walls"].sum(), 1),
               "mean task wall [s]": round(float(dask_run["task_walls"].mean()), 2),
               "same numbers as in this process": dask_run["numbers"] ==
               local_run["numbers"]},
    )
