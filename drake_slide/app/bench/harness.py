"""Benchmark registry and runner behind ``drake-slide bench``.

A benchmark is a function registered with :func:`register`. It builds its inputs,
times the project's implementation *and* a baseline in the same run (alternating, so
machine noise hits both), and returns a :class:`BenchResult`. Timings are reported as
medians with the 25th-75th percentile spread; targets are checked against medians.
Benchmarks are never run as timed tests.
"""

from __future__ import annotations

import dataclasses
import fnmatch
import time
from collections.abc import Callable

import numpy as np

__all__ = ["BenchResult", "collect", "compare", "register", "run_benchmarks", "time_calls"]


@dataclasses.dataclass
class BenchResult:
    """One benchmark's numbers: target and baseline medians, spread, ratio, pass/fail."""

    name: str
    description: str
    unit: str
    median: float
    p25: float
    p75: float
    baseline_name: str
    baseline_median: float
    baseline_p25: float
    baseline_p75: float
    limit: float | None
    repeats: int
    extra: dict = dataclasses.field(default_factory=dict)
    # The statistic the limit applies to: "median", or e.g. "p95" with its value in
    # limit_value (a target on the tail, like the planner's replans p95 <= 2 s).
    limit_statistic: str = "median"
    limit_value: float | None = None

    @property
    def ratio(self) -> float:
        """Baseline median over target median (> 1 means we are faster)."""
        return self.baseline_median / self.median if self.median > 0 else float("inf")

    @property
    def passed(self) -> bool | None:
        if self.limit is None:
            return None
        value = self.median if self.limit_statistic == "median" else self.limit_value
        return value is not None and bool(value <= self.limit)

    def to_dict(self) -> dict:
        out = dataclasses.asdict(self)
        out["ratio"] = self.ratio
        out["passed"] = self.passed
        return out


def register(name: str, description: str):
    """Mark ``func(quick: bool) -> BenchResult`` as the benchmark ``name``.

    Marking has no side effect: :func:`collect` finds the marked functions of the modules
    that :mod:`drake_slide.app.bench.catalog` lists explicitly.
    """

    def decorator(func):
        func.benchmark = (name, description)
        return func

    return decorator


def collect(modules) -> dict[str, tuple[str, Callable[[bool], BenchResult]]]:
    """``{name: (description, func)}`` of the benchmarks marked in ``modules``."""
    registry: dict = {}
    for module in modules:
        for value in vars(module).values():
            mark = getattr(value, "benchmark", None)
            if not (callable(value) and isinstance(mark, tuple)):
                continue
            name, description = mark
            if name in registry and registry[name][1] is not value:
                raise ValueError(f"benchmark '{name}' is registered twice")
            registry[name] = (description, value)
    return registry


def time_calls(func: Callable[[], object], calls: int = 1) -> float:
    """Wall time in seconds of ``calls`` consecutive calls of ``func``, per call."""
    start = time.perf_counter()
    for _ in range(calls):
        func()
    return (time.perf_counter() - start) / calls


def compare(
    *,
    name: str,
    description: str,
    run: Callable[[], object],
    baseline: Callable[[], object],
    baseline_name: str,
    unit: str = "s",
    scale: float = 1.0,
    calls_per_repeat: int = 1,
    repeats: int = 7,
    limit: float | None = None,
    warmup: bool = True,
    extra: dict | None = None,
) -> BenchResult:
    """Time ``run`` and ``baseline`` alternately; report medians in ``unit`` (= s * scale)."""
    if warmup:
        run()
        baseline()
    ours, theirs = [], []
    for _ in range(repeats):
        ours.append(time_calls(run, calls_per_repeat) * scale)
        theirs.append(time_calls(baseline, calls_per_repeat) * scale)
    ours_arr, theirs_arr = np.array(ours), np.array(theirs)
    return BenchResult(
        name=name,
        description=description,
        unit=unit,
        median=float(np.median(ours_arr)),
        p25=float(np.percentile(ours_arr, 25)),
        p75=float(np.percentile(ours_arr, 75)),
        baseline_name=baseline_name,
        baseline_median=float(np.median(theirs_arr)),
        baseline_p25=float(np.percentile(theirs_arr, 25)),
        baseline_p75=float(np.percentile(theirs_arr, 75)),
        limit=limit,
        repeats=repeats,
        extra=dict(extra or {}),
    )


def run_benchmarks(registry: dict, pattern: str = "*", *, quick: bool = False,
                   progress=None) -> list[BenchResult]:
    """Run every benchmark of ``registry`` (see :func:`collect`) matching the glob ``pattern``."""
    names = [n for n in sorted(registry) if fnmatch.fnmatch(n, pattern)]
    if not names:
        raise ValueError(
            f"pattern = {pattern!r} matches no benchmark; valid names are: {sorted(registry)}"
        )
    results = []
    for name in names:
        if progress is not None:
            progress(f"running {name} ...")
        description, func = registry[name]
        result = func(quick)
        results.append(result)
    return results


def format_table(results: list[BenchResult]) -> str:
    """A plain-text table: median [p25, p75] beside the same-run baseline, ratio, target."""
    lines = []
    header = (
        f"{'benchmark':<30} {'median':>12} {'[p25, p75]':>22} {'baseline median':>16} "
        f"{'ratio':>8} {'target':>12} {'ok':>4}"
    )
    lines.append(header)
    lines.append("-" * len(header))
    for r in results:
        spread = f"[{r.p25:.3g}, {r.p75:.3g}]"
        stat = "" if r.limit_statistic == "median" else r.limit_statistic + " "
        target = "-" if r.limit is None else f"{stat}<= {r.limit:g} {r.unit}"
        ok = "-" if r.passed is None else ("yes" if r.passed else "NO")
        lines.append(
            f"{r.name:<30} {r.median:>9.3g} {r.unit:<2} {spread:>22} "
            f"{r.baseline_median:>13.3g} {r.unit:<2} {r.ratio:>8.2f} {target:>12} {ok:>4}"
        )
        lines.append(f"    {r.description}; baseline: {r.baseline_name}")
        for key, value in r.extra.items():
            lines.append(f"    {key}: {value}")
    return "\n".join(lines)


def results_json(results: list[BenchResult]) -> str:
    from drake_slide.app.outputs import to_json

    return to_json([r.to_dict() for r in results])
