"""Tests of the execution engines (hardware_sim/common/engine.py): local pool and Dask."""

import functools
import os

import pytest

from hardware_sim.common.engine import Engine, Task, run_tasks
from hardware_sim.pinch.trials import run_hold

pytest.importorskip("distributed")

SEEDS = (0, 1, 2, 3)
BAD_SCENARIO = "{contact: {friction: -0.1}}"


def _hold_tasks(seeds=SEEDS, **extra):
    return [Task(key=f"hold{s}", kwargs=dict(seed=s, duration=0.03, **extra)) for s in seeds]


def _numbers(outcomes):
    return [(o.result["object_estimate"], o.result["r_f_B_true"]) for o in outcomes]


@pytest.fixture(scope="module")
def in_process():
    return run_tasks(run_hold, _hold_tasks(), engine=Engine("local", workers=1))


@pytest.mark.slow
def test_seeds_change_the_vision_estimate(in_process):
    estimates = [tuple(o.result["object_estimate"]) for o in in_process]
    assert len(set(estimates)) == len(SEEDS), "the seed did not change the noisy estimate"


@pytest.mark.slow
@pytest.mark.parametrize("engine", [Engine("dask", workers=2), Engine("local", workers=2)],
                         ids=["dask-localcluster-2", "local-pool-2"])
def test_same_seed_same_numbers_whatever_the_engine(in_process, engine):
    seen = []
    outcomes = run_tasks(run_hold, _hold_tasks(), engine=engine,
                         progress=lambda outcome, done, total: seen.append((done, total)))
    assert all(o.ok for o in outcomes), [o.error for o in outcomes]
    assert [o.task.key for o in outcomes] == [f"hold{s}" for s in SEEDS]
    assert _numbers(outcomes) == _numbers(in_process), f"{engine.describe()} changed numbers"
    assert seen == [(k, len(SEEDS)) for k in range(1, len(SEEDS) + 1)]


@pytest.mark.slow
@pytest.mark.parametrize("engine", [Engine("dask", workers=2), Engine("local", workers=1)],
                         ids=["dask", "in-process"])
def test_failed_task_is_reported_with_inputs_retried_once_and_the_others_complete(engine):
    tasks = [*_hold_tasks((5,)), Task(key="bad", kwargs=dict(seed=6, duration=0.03,
                                                              scenario_text=BAD_SCENARIO))]
    messages = []
    good, bad = run_tasks(run_hold, tasks, engine=engine, report=messages.append)
    assert good.ok and good.attempts == 1
    assert not bad.ok and bad.attempts == 2, "a failed task is submitted exactly twice"
    assert "contact.friction" in bad.error
    assert len(messages) == 2, messages
    assert all("task bad with inputs" in m and BAD_SCENARIO in m for m in messages), messages
    assert messages[0].endswith("retrying") and messages[1].endswith("giving up")


@pytest.mark.parametrize("engine", [Engine("dask", workers=1), Engine("local", workers=2)],
                         ids=["dask", "local-pool"])
def test_a_dying_worker_is_reported_and_retried_once(engine):
    # The task kills its own worker process (os._exit), as a crash of pydrake would.
    messages = []
    (outcome,) = run_tasks(functools.partial(os._exit, 3), [Task("crash", {})],
                           engine=engine, report=messages.append)
    assert not outcome.ok and outcome.attempts == 2, outcome
    # Besides the two task reports, only a teardown note may come (a nanny still
    # restarting the killed worker when the cluster closes; see engine._close_cluster).
    task = [m for m in messages if "did not close cleanly" not in m]
    assert len(task) == 2 and "task crash with inputs {}" in task[0], messages
    assert len(messages) - len(task) <= 1, messages


def test_unreachable_scheduler_is_one_line_error():
    engine = Engine("dask", scheduler="tcp://127.0.0.1:9", connect_timeout=1.0)
    with pytest.raises(ValueError, match=r"^scheduler = 'tcp://127.0.0.1:9': no Dask "
                                         r"scheduler answered within 1 s") as info:
        run_tasks(run_hold, _hold_tasks((0,)), engine=engine)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("engine, message", [
    (Engine("ray"), "engine = 'ray' breaks 'one of local, dask'"),
    (Engine("local", workers=0), "workers = 0 breaks 'an integer >= 1'"),
    (Engine("local", scheduler="tcp://x:1"), "needs engine 'dask'"),
])
def test_bad_engine_is_refused(engine, message):
    with pytest.raises(ValueError, match=message):
        run_tasks(run_hold, _hold_tasks((0,)), engine=engine)
