"""Monte-Carlo sweeps of the station regrasp over scenario fields (robustness maps).

A :class:`Sweep` is a base scenario (a named scenario and a ``scenario_text``
override), a list of *cells* -- each a mapping from dotted field names to values, e.g.
``{"contact.friction": 0.15, "vision.position_noise_std": 0.001}`` -- and ``n`` trials
per cell. Trial ``i`` of every cell is :func:`hardware_sim.pinch.trials.run_trial`
``(i, seed=seed)``: the same perturbed start and the same station random draws in every
cell (common random numbers: cells differ only by their field values, so a
difference between cells is not sampling noise of the starts). Cells come from
:func:`grid_cells` (every combination of the values given per field) or
:func:`random_cells` (``samples`` cells drawn with a seeded generator: a field given
as ``{low: a, high: b}`` is uniform in [a, b], a list is a set of choices).

Fields are those of :class:`~hardware_sim.pinch.scenario.Scenario` (validated by
:func:`~hardware_sim.pinch.scenario.load_scenario`, value by value, then cell by cell,
before any task starts) plus the per-trial start perturbation of
:func:`~hardware_sim.pinch.trials.trial_start`, ``trial.grasp_position_spread`` [m] and
``trial.grasp_angle_spread_deg`` [deg] (the thesis' manual placement: 0.003 m, 3 deg).
The fields every trial sets itself (``random_seed``, ``initial.grasp.*``,
``visualization.*``) cannot be swept.

:func:`run_sweep` sends one task per trial to an engine
(:mod:`hardware_sim.common.engine`), each with plain-data inputs only (the scenario as
its name and YAML text, the seed, the trial index, the iterations and spreads), and
yields the trials as they finish. :func:`trial_row` flattens a trial into one row of
the tidy results table (:data:`ROW_COLUMNS` plus one column per swept field);
:func:`read_table` / :func:`append_rows` / :func:`write_table` keep it on disk as CSV
(Parquet beside it when ``pyarrow`` is installed). Each trial has a ``task_id``, a
hash of everything its numbers depend on, so a sweep resumed on the same folder skips
the trials already in the table (``done=``). :func:`sweep_summary` gives per-cell
success rates and error statistics.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import itertools
import json
import math
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import yaml

from hardware_sim.common.engine import Engine, Task, run_tasks
from hardware_sim.pinch.regrasp import FEW_DEG, FEW_MM

__all__ = [
    "ROW_COLUMNS",
    "TRIAL_FIELDS",
    "Sweep",
    "append_rows",
    "grid_cells",
    "parse_fields",
    "random_cells",
    "read_table",
    "run_sweep",
    "run_trials",
    "sweep_summary",
    "table_columns",
    "task_id",
    "trial_row",
    "write_table",
]

# Per-trial start perturbation fields: name -> (default, low, high, unit), the
# half-widths of the uniform draws of planning.pinch.problems.trial_initial_grasps.
TRIAL_FIELDS = {
    "trial.grasp_position_spread": (0.003, 0.0, 0.02, "m"),
    "trial.grasp_angle_spread_deg": (3.0, 0.0, 30.0, "deg"),
}
# Scenario fields every trial sets itself (prefixes).
_SET_PER_TRIAL = ("random_seed", "initial.grasp", "visualization")

# Columns of a results row before the swept fields and the per-iteration columns.
ROW_COLUMNS = (
    "task_id", "cell", "trial", "seed", "random_seed", "iterations",
    "r_init_x_mm", "r_init_y_mm", "r_init_theta_deg",
    "completed", "success", "failure", "crashed", "attempts",
)
_AXES = ("x_mm", "y_mm", "theta_deg")
# Columns read back as text whatever they look like (a hex id can look like a number).
_TEXT_COLUMNS = ("task_id", "failure")


def _iteration_columns(iterations: int) -> list[str]:
    columns = [f"error_start_{a}" for a in _AXES]
    for k in range(iterations):
        columns += [f"error_after{k}_{a}" for a in _AXES]
        columns += [f"plan_success{k}", f"planning_time{k}_s", f"sim_time{k}_s"]
    return columns


_TAIL_COLUMNS = ("final_x_mm", "final_y_mm", "final_theta_deg", "final_position_mm",
                 "planning_time_s", "sim_time_s", "wall_time_s", "cpu_time_s")


def table_columns(fields: Iterable[str], iterations: int) -> list[str]:
    """Every column of the results table of a sweep over ``fields``."""
    return [*ROW_COLUMNS, *fields, *_iteration_columns(iterations), *_TAIL_COLUMNS]


# --- the sweep's cells ----------------------------------------------------------------

def parse_fields(text: str) -> dict:
    """The sweep's fields from YAML text (or the name of a YAML file): a mapping of
    dotted field names to a list of values, or (random sampling) ``{low:, high:}``."""
    path = Path(text) if text and "\n" not in text and len(text) < 4096 else None
    if path is not None and path.suffix in (".yaml", ".yml") and path.is_file():
        text = path.read_text(encoding="utf-8")
    try:
        fields = yaml.safe_load(text) if text.strip() else {}
    except yaml.YAMLError as error:
        raise ValueError(f"sweep fields = {text!r} is not YAML ({error})") from None
    if not isinstance(fields, dict):
        raise ValueError(f"sweep fields = {text!r} breaks 'a YAML mapping field: values'")
    for name, values in fields.items():
        if not isinstance(name, str) or not name:
            raise ValueError(f"sweep field {name!r} breaks 'a dotted field name'")
        if isinstance(values, dict):
            if set(values) != {"low", "high"}:
                raise ValueError(f"sweep field {name!r} = {values!r} breaks 'a list of "
                                 "values or {low: a, high: b}'")
        elif not isinstance(values, list) or not values:
            raise ValueError(f"sweep field {name!r} = {values!r} breaks 'a non-empty list "
                             "of values'")
    return fields


def grid_cells(fields: dict) -> list[dict]:
    """Every combination of the values of ``fields`` (field -> list), first field
    slowest; one empty cell when there are no fields."""
    for name, values in fields.items():
        if not isinstance(values, list):
            raise ValueError(f"sweep field {name!r} = {values!r} breaks 'a list of values' "
                             "(a grid sweep; {low, high} ranges need --samples)")
    names = list(fields)
    return [dict(zip(names, combo)) for combo in itertools.product(*fields.values())]


def random_cells(fields: dict, *, samples: int, seed: int = 0) -> list[dict]:
    """``samples`` cells drawn with ``numpy.random.default_rng(seed)``: a field
    ``{low, high}`` uniform in [low, high], a list a uniformly chosen value."""
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise ValueError(f"samples = {samples!r} breaks 'an integer >= 1'")
    rng = np.random.default_rng(seed)
    cells = []
    for _ in range(samples):
        cell = {}
        for name, values in fields.items():
            if isinstance(values, dict):
                low, high = float(values["low"]), float(values["high"])
                if not high >= low:
                    raise ValueError(f"sweep field {name!r}: high = {high:g} breaks '>= "
                                     f"low = {low:g}'")
                cell[name] = float(rng.uniform(low, high))
            else:
                cell[name] = values[int(rng.integers(len(values)))]
        cells.append(cell)
    return cells


def _nest(dotted: dict) -> dict:
    out: dict = {}
    for name, value in dotted.items():
        node = out
        *parents, leaf = name.split(".")
        for part in parents:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ValueError(f"sweep field {name!r} overlaps another field")
        node[leaf] = value
    return out


def _merge(base: dict, override: dict) -> dict:
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def _plain(value):
    """A YAML/JSON-ready copy of a field value (numpy scalars to Python)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


@dataclasses.dataclass
class Sweep:
    """A sweep: ``n`` trials of ``iterations`` regrasp iterations in every cell.

    ``cells`` is a list of mappings dotted field -> value (``[{}]``: one cell, the base
    scenario, which is what ``drake-slide trials`` runs); ``seed`` seeds the trials'
    starts and station draws (the same in every cell).
    """

    n: int = 10
    iterations: int = 3
    seed: int = 0
    scenario_name: str = "Default"
    scenario_text: str = "{}"
    cells: list = dataclasses.field(default_factory=lambda: [{}])
    # Loop mode of every trial (hardware_sim.pinch.regrasp.LOOP_MODES).
    loop: str = "open"

    @property
    def fields(self) -> list[str]:
        names: list[str] = []
        for cell in self.cells:
            names += [k for k in cell if k not in names]
        return names

    def _base(self) -> dict:
        base = yaml.safe_load(self.scenario_text) if self.scenario_text.strip() else {}
        if base is None:
            base = {}
        if not isinstance(base, dict):
            raise ValueError(f"scenario_text = {self.scenario_text!r} breaks 'a YAML "
                             "mapping'")
        return base

    def cell_inputs(self, cell: dict) -> dict:
        """The plain-data keyword arguments of ``run_trial`` for a cell, but the index."""
        scenario = {k: _plain(v) for k, v in cell.items() if not k.startswith("trial.")}
        text = yaml.safe_dump(_merge(self._base(), _nest(scenario)), sort_keys=True,
                              default_flow_style=True, width=10**6).strip()
        inputs = dict(seed=self.seed, iterations=self.iterations,
                      scenario_name=self.scenario_name, scenario_text=text)
        for name, (default, _, _, _) in TRIAL_FIELDS.items():
            key = {"trial.grasp_position_spread": "position_spread",
                   "trial.grasp_angle_spread_deg": "angle_spread_deg"}[name]
            inputs[key] = float(cell.get(name, default))
        if self.loop != "open":  # open-loop task ids stay as they were
            inputs["loop"] = self.loop
        return inputs

    def validate(self) -> None:
        """Refuse bad counts, unknown fields and out-of-range values (naming the field)
        before any task starts: every value alone, then every cell, goes through the
        scenario's own validation."""
        from hardware_sim.pinch.scenario import load_scenario

        for name, value, low in (("n", self.n, 1), ("iterations", self.iterations, 1),
                                 ("seed", self.seed, 0)):
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"{name} = {value!r} breaks 'an integer >= {low}'")
        if not self.cells:
            raise ValueError("cells = [] breaks 'at least one cell'")
        from hardware_sim.pinch.regrasp import LOOP_MODES

        if self.loop not in LOOP_MODES:
            raise ValueError(f"loop = {self.loop!r} is not one of {list(LOOP_MODES)}")
        base = self._base()

        def load(fields: dict, what: str) -> None:
            scenario = {k: _plain(v) for k, v in fields.items() if not k.startswith("trial.")}
            text = yaml.safe_dump(_merge(base, _nest(scenario)), default_flow_style=True)
            try:
                load_scenario(scenario_name=self.scenario_name, scenario_text=text)
            except (ValueError, RuntimeError) as error:  # RuntimeError: pydrake's YAML
                message = str(error).splitlines()[0]
                raise ValueError(f"{what}: {message}") from None

        load({}, f"scenario {self.scenario_name!r} with scenario_text")
        checked = set()
        for cell in self.cells:
            for name, value in cell.items():
                if (name, repr(value)) in checked:
                    continue
                checked.add((name, repr(value)))
                what = f"sweep field {name!r} = {value!r}"
                owned = [p for p in _SET_PER_TRIAL if name == p or name.startswith(p + ".")]
                if owned:
                    raise ValueError(f"{what}: each trial sets {owned[0]!r} itself (sweep "
                                     "trial.grasp_position_spread / trial.grasp_angle_"
                                     "spread_deg for the start)")
                if name.startswith("trial."):
                    if name not in TRIAL_FIELDS:
                        raise ValueError(f"sweep field {name!r} is not a trial field; valid "
                                         f"trial fields are: {sorted(TRIAL_FIELDS)}")
                    _, low, high, unit = TRIAL_FIELDS[name]
                    if isinstance(value, bool) or not isinstance(value, int | float) or \
                            not low <= value <= high:
                        raise ValueError(f"{what} breaks 'a number in [{low:g}, {high:g}] "
                                         f"{unit}'")
                    continue
                load({name: value}, what)
        for index, cell in enumerate(self.cells):
            load(cell, f"sweep cell {index} {cell!r}")

    def planned(self) -> list[tuple[int, dict, Task]]:
        """(cell index, cell, task) of every trial, cell by cell."""
        out = []
        for c, cell in enumerate(self.cells):
            inputs = self.cell_inputs(cell)
            for i in range(self.n):
                kwargs = dict(index=i, **inputs)
                out.append((c, cell, Task(key=task_id(kwargs), kwargs=kwargs)))
        return out


def task_id(kwargs: dict) -> str:
    """A short hash of a trial's inputs: equal ids, equal numbers (its resume key)."""
    text = json.dumps(kwargs, sort_keys=True, default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def run_sweep(sweep: Sweep, *, engine: Engine, done: Iterable[str] = (),
              progress=None, report=None) -> list[tuple[dict, dict]]:
    """Run the sweep's trials whose task ids are not in ``done`` on ``engine``.

    ``progress(done, total, planned, trial)`` is called as each trial finishes
    (``planned`` = (cell index, cell, task)); ``report(message)`` receives failed
    attempts. Returns (planned, trial) pairs in the sweep's order; a trial whose task
    failed twice is a failed trial (``crashed`` True, ``failure`` naming the error).
    """
    from hardware_sim.pinch.trials import run_trial, trial_seed

    sweep.validate()
    done = set(done)
    todo = [p for p in sweep.planned() if p[2].key not in done]
    by_key = {p[2].key: p for p in todo}

    def trial_of(outcome) -> dict:
        if outcome.ok:
            trial = dict(outcome.result)
            trial.update(crashed=False, attempts=outcome.attempts)
            return trial
        kwargs = outcome.task.kwargs
        return {"trial": kwargs["index"], "random_seed": trial_seed(kwargs["seed"],
                                                                    kwargs["index"]),
                "r_init_mm_mm_deg": None, "completed": False, "crashed": True,
                "attempts": outcome.attempts, "iterations": [],
                "failure": f"task failed {outcome.attempts} time(s): {outcome.error}"}

    def each(outcome, count, total):
        if progress is not None:
            progress(count, total, by_key[outcome.task.key], trial_of(outcome))

    outcomes = run_tasks(run_trial, [p[2] for p in todo], engine=engine, progress=each,
                         report=report)
    return [(p, trial_of(o)) for p, o in zip(todo, outcomes)]


def run_trials(n: int = 10, *, iterations: int = 3, workers: int = 2, seed: int = 0,
               scenario_name: str = "Default", scenario_text: str = "{}",
               progress=None, engine=None, loop: str = "open") -> list[dict]:
    """Run ``n`` seeded trials (:mod:`hardware_sim.pinch.trials`) as a one-cell sweep
    (:func:`run_sweep`) on ``engine`` (default: a local pool of
    ``workers`` processes); ``progress(done, n, trial)`` is called as each finishes.
    Returns the trials in index order."""
    for name, value, low in (("n", n, 1), ("iterations", iterations, 1),
                             ("workers", workers, 1), ("seed", seed, 0)):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ValueError(f"{name} = {value!r} breaks 'an integer >= {low}'")
    sweep = Sweep(n=n, iterations=iterations, seed=seed, scenario_name=scenario_name,
                  scenario_text=scenario_text, loop=loop)
    engine = Engine("local", workers=min(workers, n)) if engine is None else engine

    def each(done, total, planned, trial):
        if progress is not None:
            progress(done, total, trial)

    return [trial for _, trial in run_sweep(sweep, engine=engine, progress=each)]


# --- the results table ----------------------------------------------------------------

def trial_row(planned, trial: dict) -> dict:
    """One row of the results table: the trial's inputs, per-iteration true errors
    [mm, mm, deg], plan success, planning and simulation times [s], the final error,
    ``success`` (completed and within 5 mm / 5 deg, Sec. 4.7.3) and wall/CPU time."""
    cell_index, cell, task = planned
    kwargs = task.kwargs
    iterations = int(kwargs["iterations"])
    r_init = trial.get("r_init_mm_mm_deg") or [None] * 3
    row = {"task_id": task.key, "cell": cell_index, "trial": kwargs["index"],
           "seed": kwargs["seed"], "random_seed": trial.get("random_seed"),
           "iterations": iterations,
           "r_init_x_mm": r_init[0], "r_init_y_mm": r_init[1], "r_init_theta_deg": r_init[2],
           "completed": bool(trial.get("completed")),
           "success": bool(trial.get("completed") and trial.get("within_few_mm_few_deg")),
           "failure": trial.get("failure") or "", "crashed": bool(trial.get("crashed")),
           "attempts": trial.get("attempts", 1)}
    row.update({name: _plain(value) for name, value in cell.items()})
    rows = trial.get("iterations", [])
    start = rows[0]["error_before_mm_mm_deg"] if rows else None
    for a, axis in enumerate(_AXES):
        row[f"error_start_{axis}"] = None if start is None else start[a]
    by_k = {r["iteration"]: r for r in rows}
    for k in range(iterations):
        r = by_k.get(k, {})
        after = r.get("error_after_mm_mm_deg")
        for a, axis in enumerate(_AXES):
            row[f"error_after{k}_{axis}"] = None if after is None else after[a]
        row[f"plan_success{k}"] = r.get("plan_success")
        row[f"planning_time{k}_s"] = r.get("planning_time_s")
        row[f"sim_time{k}_s"] = r.get("sim_time_s")
    final = trial.get("final_error_true_mm_mm_deg")
    for a, axis in enumerate(_AXES):
        row[f"final_{axis}"] = None if final is None else final[a]
    row["final_position_mm"] = None if final is None else math.hypot(final[0], final[1])
    row["planning_time_s"] = float(sum(r.get("planning_time_s") or 0.0 for r in rows))
    row["sim_time_s"] = float(sum(r.get("sim_time_s") or 0.0 for r in rows))
    row["wall_time_s"] = trial.get("wall_time_s")
    row["cpu_time_s"] = trial.get("cpu_time_s")
    return row


def _cell_text(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _parse(text: str):
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def read_table(path: Path) -> list[dict]:
    """The rows of a results CSV (missing file: none). A row cut short by an interrupt
    (fewer fields than the header) is dropped, so its trial runs again."""
    path = Path(path)
    if not path.is_file():
        return []
    with path.open(newline="", encoding="utf-8") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if not header:
            return []
        rows = []
        for values in reader:
            if len(values) != len(header):
                continue
            rows.append({k: v if k in _TEXT_COLUMNS else _parse(v)
                         for k, v in zip(header, values)})
    return rows


def _header(path: Path) -> list[str] | None:
    if not path.is_file() or path.stat().st_size == 0:
        return None
    with path.open(newline="", encoding="utf-8") as f:
        return next(csv.reader(f), None)


def _drop_partial_line(path: Path) -> None:
    """Cut a last line left without its newline by an interrupted write (so the next row
    starts on a line of its own; the cut trial runs again)."""
    if not path.is_file() or path.stat().st_size == 0:
        return
    with path.open("rb+") as f:
        f.seek(-1, 2)
        if f.read(1) == b"\n":
            return
        f.seek(0)
        keep = f.read().rfind(b"\n") + 1
        f.truncate(keep)


def append_rows(path: Path, rows: list[dict], columns: list[str]) -> None:
    """Append rows to the CSV at ``path`` (header first when it is new), flushed at once
    so an interrupted sweep keeps every finished trial. An existing file with other
    columns is rewritten with the union of both."""
    path = Path(path)
    _drop_partial_line(path)
    header = _header(path)
    if header is not None and header != list(columns):
        old = read_table(path)
        union = list(header) + [c for c in columns if c not in header]
        write_table(path, old + list(rows), union, parquet=False)
        return
    with path.open("a", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        if header is None:
            writer.writerow(columns)
        for row in rows:
            writer.writerow([_cell_text(row.get(c)) for c in columns])
        f.flush()


def write_table(path: Path, rows: list[dict], columns: list[str], *,
                parquet: bool = True) -> list[Path]:
    """Write the whole table atomically as CSV, and as Parquet beside it (same stem)
    when ``parquet`` and ``pyarrow`` is installed. Returns the files written."""
    from drake_slide.atomic import atomic_path

    path = Path(path)
    with atomic_path(path) as tmp, tmp.open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(columns)
        for row in rows:
            writer.writerow([_cell_text(row.get(c)) for c in columns])
    written = [path]
    if parquet:
        try:
            import pyarrow
            import pyarrow.parquet
        except ImportError:
            return written
        data = {c: [_arrow_value(row.get(c)) for row in rows] for c in columns}
        table = pyarrow.table({c: _arrow_column(v) for c, v in data.items()})
        target = path.with_suffix(".parquet")
        with atomic_path(target) as tmp:
            pyarrow.parquet.write_table(table, str(tmp))
        written.append(target)
    return written


def _arrow_value(value):
    return value.item() if isinstance(value, np.generic) else value


def _arrow_column(values: list):
    import pyarrow

    kinds = {type(v) for v in values if v is not None}
    if kinds <= {int, float} and float in kinds:
        values = [None if v is None else float(v) for v in values]
    elif len(kinds) > 1:
        values = [None if v is None else str(v) for v in values]
    return pyarrow.array(values)


# --- statistics -----------------------------------------------------------------------

def _stats(values) -> dict | None:
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], float)
    if v.size == 0:
        return None
    return {"count": int(v.size), "mean": float(np.mean(v)), "std": float(np.std(v)),
            "median": float(np.median(v)), "min": float(np.min(v)), "max": float(np.max(v))}


def sweep_summary(sweep: Sweep, rows: list[dict]) -> dict:
    """Per cell: trials, completed, success rate (completed and |x|, |y| <= 5 mm, |theta|
    <= 5 deg after the last iteration), final-error statistics, the median |error|
    after each iteration; for a one-field sweep, the values whose every trial succeeded."""
    ids = {task.key: (c, cell) for c, cell, task in sweep.planned()}
    by_cell: dict[int, list[dict]] = {c: [] for c in range(len(sweep.cells))}
    for row in rows:
        if row.get("task_id") in ids:
            by_cell[ids[row["task_id"]][0]].append(row)
    cells = []
    for c, cell in enumerate(sweep.cells):
        group = by_cell[c]
        completed = [r for r in group if r.get("completed")]
        success = [r for r in group if r.get("success")]
        per_iteration = []
        for k in range(-1, sweep.iterations):
            prefix = "error_start" if k < 0 else f"error_after{k}"
            position = [math.hypot(r[f"{prefix}_x_mm"], r[f"{prefix}_y_mm"]) for r in group
                        if r.get(f"{prefix}_x_mm") is not None]
            angle = [abs(r[f"{prefix}_theta_deg"]) for r in group
                     if r.get(f"{prefix}_theta_deg") is not None]
            per_iteration.append({
                "after_iteration": None if k < 0 else k,
                "position_error_mm": _stats(position), "abs_angle_error_deg": _stats(angle)})
        cells.append({
            "cell": c, "fields": {k: _plain(v) for k, v in cell.items()},
            "trials": len(group), "completed": len(completed), "success": len(success),
            "success_rate": len(success) / len(group) if group else None,
            "crashed": sum(1 for r in group if r.get("crashed")),
            "final_position_error_mm": _stats([r.get("final_position_mm") for r in group]),
            "final_abs_angle_error_deg": _stats(
                [abs(r["final_theta_deg"]) for r in group
                 if r.get("final_theta_deg") is not None]),
            "per_iteration": per_iteration,
            "planning_time_s": _stats([r.get("planning_time_s") for r in completed]),
            "wall_time_s": _stats([r.get("wall_time_s") for r in group]),
        })
    out = {"criterion": f"completed and |x|, |y| <= {FEW_MM:g} mm, |theta| <= {FEW_DEG:g} "
                        f"deg after {sweep.iterations} iteration(s) (true error)",
           "fields": sweep.fields, "cells": cells,
           "trials": sum(c["trials"] for c in cells),
           "trials_planned": sweep.n * len(sweep.cells)}
    if len(sweep.fields) == 1:
        name = sweep.fields[0]
        out["all_trials_succeed_at"] = sorted(
            c["fields"][name] for c in cells if c["trials"] == sweep.n
            and c["success"] == sweep.n)
    return out
