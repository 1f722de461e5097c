"""Where multi-run work runs: a local process pool or a Dask cluster, one interface.

A multi-run job (trials, sweeps) is a list of :class:`Task` s, each a key and the
keyword arguments of one call of a top-level, importable function (``function`` must
pickle by reference; the arguments must be plain picklable data: numbers, strings,
lists, dicts -- never a pydrake plant, diagram or context, which do not pickle). The
function builds whatever it needs (a station) inside the worker and returns plain
data. :func:`run_tasks` runs the tasks on an :class:`Engine`:

* ``Engine("local", workers=W)``: ``W`` worker processes of this machine
  (``concurrent.futures.ProcessPoolExecutor``, forkserver start on Linux, spawn
  elsewhere), or this process when ``W == 1``;
* ``Engine("dask", scheduler="tcp://host:8786")``: an existing Dask cluster (started
  with the ``dask scheduler`` / ``dask worker`` command-line tools; every worker needs
  this package installed), or, with no address, an embedded
  ``dask.distributed.LocalCluster`` of ``W`` single-threaded worker processes.

Results depend only on a task's arguments, never on the engine, the number of workers
or the order of completion. ``progress(outcome, done, total)`` is called as each task
finishes. A task that raises, or whose worker dies, is reported (``report(message)``,
with the task's key and arguments) and submitted once more; a task that fails twice
ends as a failed :class:`TaskOutcome` and the others complete.

An unreachable scheduler is a ``ValueError`` after ``connect_timeout`` seconds.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import multiprocessing
import sys
import time
import traceback
from collections.abc import Callable, Sequence

__all__ = ["ENGINES", "Engine", "Task", "TaskOutcome", "run_tasks"]

ENGINES = ("local", "dask")


@dataclasses.dataclass(frozen=True)
class Task:
    """One call ``function(**kwargs)``; ``key`` names it in reports (unique per run)."""

    key: str
    kwargs: dict


@dataclasses.dataclass
class TaskOutcome:
    """How a task ended: its ``result`` (plain data) or, after every attempt failed,
    ``error`` (one line) and ``traceback``; ``attempts`` counts submissions."""

    task: Task
    result: object = None
    error: str | None = None
    traceback: str | None = None
    attempts: int = 1
    # Seconds from the task's (last) submission to its result, seen by this process.
    wall_time: float = 0.0

    @property
    def ok(self) -> bool:
        return self.error is None


@dataclasses.dataclass
class Engine:
    """Which engine runs the tasks, and with how many workers.

    ``kind`` is ``"local"`` or ``"dask"``; ``workers`` >= 1 is the number of worker
    processes of a local pool or an embedded LocalCluster (ignored for an existing
    Dask cluster, whose workers are its own); ``scheduler`` is the address of an
    existing Dask scheduler (``dask`` only; None for an embedded LocalCluster);
    ``connect_timeout`` [s] bounds the wait for that scheduler; ``retries`` is how many
    times a failed task is submitted again (1).
    """

    kind: str = "local"
    workers: int = 1
    scheduler: str | None = None
    connect_timeout: float = 5.0
    retries: int = 1

    def validate(self) -> None:
        if self.kind not in ENGINES:
            raise ValueError(f"engine = {self.kind!r} breaks 'one of {', '.join(ENGINES)}'")
        if isinstance(self.workers, bool) or not isinstance(self.workers, int) \
                or self.workers < 1:
            raise ValueError(f"workers = {self.workers!r} breaks 'an integer >= 1'")
        if self.scheduler is not None and self.kind != "dask":
            raise ValueError(f"scheduler = {self.scheduler!r} needs engine 'dask' "
                             f"(engine = {self.kind!r})")
        if self.scheduler is not None and not str(self.scheduler).strip():
            raise ValueError("scheduler = '' breaks 'a Dask scheduler address, e.g. "
                             "tcp://host:8786'")
        if not self.connect_timeout > 0:
            raise ValueError(f"connect_timeout = {self.connect_timeout!r} breaks '> 0 s'")
        if self.retries not in (0, 1, 2, 3):
            raise ValueError(f"retries = {self.retries!r} breaks 'an integer in [0, 3]'")

    def describe(self) -> str:
        if self.kind == "local":
            return (f"local pool of {self.workers} worker process(es)" if self.workers > 1
                    else "this process")
        if self.scheduler:
            return f"Dask cluster at {self.scheduler}"
        return f"embedded Dask LocalCluster of {self.workers} worker(s)"


def _inputs(task: Task) -> str:
    return f"task {task.key} with inputs {task.kwargs!r}"


def _one_line(error: BaseException) -> str:
    text = f"{type(error).__name__}: {error}".strip()
    return text.splitlines()[0] if text else type(error).__name__


def run_tasks(function: Callable, tasks: Sequence[Task], *, engine: Engine,
              progress: Callable | None = None,
              report: Callable[[str], None] | None = None) -> list[TaskOutcome]:
    """Run ``function(**task.kwargs)`` for every task on ``engine``; the outcomes are
    returned in the order of ``tasks`` (see the module notes)."""
    engine.validate()
    keys = [t.key for t in tasks]
    if len(set(keys)) != len(keys):
        raise ValueError("tasks: keys must be unique")
    if report is None:
        def report(message):
            print(message, file=sys.stderr)
    if not tasks:
        return []
    runner = _run_dask if engine.kind == "dask" else _run_local
    outcomes = runner(function, list(tasks), engine, progress, report)
    return [outcomes[k] for k in keys]


class _Tracker:
    """Counts attempts, decides retries and reports; shared by the engines."""

    def __init__(self, tasks, engine, progress, report):
        self.tasks = {t.key: t for t in tasks}
        self.attempts = {t.key: 0 for t in tasks}
        self.submitted_at: dict[str, float] = {}
        self.outcomes: dict[str, TaskOutcome] = {}
        self.engine, self.progress, self.report = engine, progress, report

    def submitting(self, key: str) -> None:
        self.attempts[key] += 1
        self.submitted_at[key] = time.perf_counter()

    def _finish(self, outcome: TaskOutcome) -> None:
        self.outcomes[outcome.task.key] = outcome
        if self.progress is not None:
            self.progress(outcome, len(self.outcomes), len(self.tasks))

    def succeeded(self, key: str, result) -> None:
        self._finish(TaskOutcome(task=self.tasks[key], result=result,
                                 attempts=self.attempts[key],
                                 wall_time=time.perf_counter() - self.submitted_at[key]))

    def failed(self, key: str, error: BaseException, trace: str | None = None) -> bool:
        """Report a failed attempt; True when the task should be submitted again."""
        task = self.tasks[key]
        again = self.attempts[key] <= self.engine.retries
        self.report(f"{_inputs(task)} failed on attempt {self.attempts[key]} "
                    f"({_one_line(error)}); " + ("retrying" if again else "giving up"))
        if not again:
            self._finish(TaskOutcome(
                task=task, error=_one_line(error),
                traceback=trace or "".join(traceback.format_exception(error)),
                attempts=self.attempts[key],
                wall_time=time.perf_counter() - self.submitted_at[key]))
        return again


# --- local --------------------------------------------------------------------------

def _pool_context():
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


def _run_local(function, tasks, engine, progress, report) -> dict[str, TaskOutcome]:
    tracker = _Tracker(tasks, engine, progress, report)
    if engine.workers == 1:
        for task in tasks:
            while True:
                tracker.submitting(task.key)
                try:
                    result = function(**task.kwargs)
                except Exception as error:  # reported with the inputs, retried once
                    if tracker.failed(task.key, error):
                        continue
                else:
                    tracker.succeeded(task.key, result)
                break
        return tracker.outcomes
    pending = [t.key for t in tasks]
    while pending:
        # A worker that dies breaks the whole pool (BrokenProcessPool for every task in
        # flight): those tasks count an attempt each and go to a fresh pool.
        with concurrent.futures.ProcessPoolExecutor(
                max_workers=min(engine.workers, len(pending)),
                mp_context=_pool_context()) as pool:
            futures = {}
            for key in pending:
                tracker.submitting(key)
                futures[pool.submit(function, **tracker.tasks[key].kwargs)] = key
            pending = []
            for future in concurrent.futures.as_completed(futures):
                key = futures[future]
                try:
                    result = future.result()
                except Exception as error:
                    if tracker.failed(key, error):
                        pending.append(key)
                else:
                    tracker.succeeded(key, result)
            # Keep the submission order for the retries.
            order = {t.key: i for i, t in enumerate(tasks)}
            pending.sort(key=order.__getitem__)
    return tracker.outcomes


# --- dask ---------------------------------------------------------------------------

def _import_distributed():
    try:
        import distributed
    except ImportError as error:
        raise ValueError("engine = 'dask' needs dask.distributed: pip install "
                         "'drake-slide[dask]'") from error
    return distributed


def _connect(engine: Engine):
    """A Dask client and the cluster it owns (None for an existing scheduler)."""
    import logging

    import dask

    distributed = _import_distributed()
    if engine.scheduler:
        address = str(engine.scheduler).strip()
        if "://" not in address:
            address = "tcp://" + address
        _probe(address, engine.connect_timeout)
        try:
            client = distributed.Client(address, timeout=engine.connect_timeout,
                                        set_as_default=False)
        except Exception as error:  # OSError, TimeoutError, or a peer that is not Dask
            raise ValueError(
                f"scheduler = {address!r}: no Dask scheduler answered within "
                f"{engine.connect_timeout:g} s ({_one_line(error)})") from None
        return client, None
    # A task whose worker dies is reported to us at once (KilledWorker) and retried
    # once by us, like any failed task, instead of the scheduler's silent 3 retries.
    # The workers' statistical profiler samples every task's Python stack every 10 ms
    # while holding the GIL; on station runs (pure Python controllers) it cost 10-35 %
    # of each task's wall time (``drake-slide bench --only engine.dask_scaling``).
    # worker-saturation 1.0: a worker holds only the task it runs (Dask's default 1.1
    # rounds up to two per single-threaded worker, so at the end of a sweep one worker
    # could sit idle while the other still had a task queued).
    # Quieter housekeeping (monitoring only: event-loop health ticks 20 ms -> 1 s,
    # system monitor 0.5 -> 5 s, memory monitor 0.1 -> 5 s) and glibc's own malloc trim
    # instead of the nanny's MALLOC_TRIM_THRESHOLD_=65536. On 2 cores shared by the
    # scheduler, 2 nannies and 2 workers, the bench tasks' 2-worker speed-up was 1.84-1.87x
    # in 4 of 4 alternating pairs with these against 1.62-1.87x with the defaults (20 Dec
    # 2026, same script); the bench entry itself still varies 1.5-1.85x per pair
    # (``drake-slide bench --only engine.dask_scaling``), so the gain is within the noise.
    with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                          "distributed.scheduler.worker-saturation": 1.0,
                          "distributed.worker.profile.enabled": False,
                          "distributed.admin.tick.interval": "1s",
                          "distributed.admin.system-monitor.interval": "5s",
                          "distributed.worker.memory.monitor-interval": "5s",
                          "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_":
                              None}):
        cluster = distributed.LocalCluster(
            n_workers=engine.workers, threads_per_worker=1, processes=True,
            dashboard_address=":0", silence_logs=logging.ERROR)
        client = distributed.Client(cluster, set_as_default=False)
    return client, cluster


def _probe(address: str, timeout: float) -> None:
    """Fail fast (refused, unknown host, no answer within ``timeout``) before Dask's own
    connection retries, which take several times ``timeout``."""
    import socket

    from distributed.comm import get_address_host_port

    if not address.startswith(("tcp://", "tls://")):
        return
    try:
        host, port = get_address_host_port(address)
    except ValueError as error:
        raise ValueError(f"scheduler = {address!r} breaks 'an address like "
                         f"tcp://host:8786' ({_one_line(error)})") from None
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as error:
        raise ValueError(f"scheduler = {address!r}: no Dask scheduler answered within "
                         f"{timeout:g} s ({_one_line(error)})") from None


def _run_dask(function, tasks, engine, progress, report) -> dict[str, TaskOutcome]:
    distributed = _import_distributed()
    tracker = _Tracker(tasks, engine, progress, report)
    client, cluster = _connect(engine)
    try:
        run_id = f"{getattr(function, '__name__', 'task')}-{time.time_ns():x}"

        def submit(key):
            tracker.submitting(key)
            return client.submit(function, **tracker.tasks[key].kwargs, pure=False,
                                 key=f"{run_id}-{key}-attempt{tracker.attempts[key]}")

        keys, first = {}, []
        for task in tasks:
            future = submit(task.key)
            keys[future.key] = task.key
            first.append(future)
        queue = distributed.as_completed(first, loop=client.loop)
        del first
        for future in queue:
            key = keys[future.key]
            if future.status == "finished":
                tracker.succeeded(key, future.result())
            else:
                try:
                    error = future.exception()
                    trace = "".join(traceback.format_tb(future.traceback()))
                except Exception as lost:  # the future was cancelled or lost
                    error, trace = lost, None
                if tracker.failed(key, error, trace):
                    again = submit(key)
                    keys[again.key] = key
                    queue.add(again)
            future.release()
    finally:
        client.close()
        if cluster is not None:
            _close_cluster(cluster, report)
    return tracker.outcomes


def _close_cluster(cluster, report) -> None:
    """Close the local cluster; an error while tearing it down is reported, not raised
    (the outcomes are complete by then). Seen (25 Dec, a loaded machine): after a task
    killed its worker twice, the nanny was still restarting it when the cluster closed,
    and distributed's Nanny.kill raised "AssertionError: can only join a started
    process" out of cluster.close()."""
    try:
        cluster.close()
    except Exception as error:  # noqa: BLE001 - teardown only; reported below
        if report is not None:
            report(f"the local Dask cluster did not close cleanly ({_one_line(error)}); "
                   "its processes end with this one")
