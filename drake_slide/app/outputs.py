"""The one output writer of the command line: whole output sets and one JSON encoder.

Every subcommand that writes files goes through this module:

* :func:`check_output_dir` / :func:`check_output_file` check an output location
  **before any work** (creatable, writable, not a file where a folder goes, not a
  folder where a file goes, not a non-empty folder that drake-slide did not write) and
  raise a one-line ``ValueError`` naming the option, the path and the rule.
* :class:`OutputSet` writes a folder of results as a whole. Its files go into a fresh
  staging folder beside the target (``.<name>.<random>.partial``); only when the
  command has finished is the staging folder swapped in: the previous set (if any) is
  renamed aside, the new one renamed onto the target, the old one deleted. A reader
  therefore sees the previous set, briefly nothing, or the new set, never a mix of
  two runs or a partial set. A run that fails or is interrupted (Ctrl-C) deletes its
  staging folder and the parent folders it created, so the previous set stays intact
  (or nothing is left). Each set carries a marker file ``.drake-slide`` so that a
  later run may replace it; any other non-empty folder is refused, never overwritten.
* :func:`to_json` is the one JSON encoder: numpy scalars and arrays become numbers and
  lists, paths strings, and non-finite numbers (NaN, +-inf, which JSON does not have)
  become ``null``, so every summary parses with any JSON reader.

Single files that lower layers write (plans, models) use
:func:`drake_slide.atomic.atomic_path` (temporary file + rename).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

__all__ = [
    "MARKER",
    "OutputSet",
    "check_output_dir",
    "check_output_file",
    "jsonable",
    "to_json",
]

# Marker file of every output set; a folder holding it may be replaced by a later run.
MARKER = ".drake-slide"
# Files the commands wrote before the marker existed: a folder holding only these is
# treated as an earlier drake-slide output set.
_OWN_SUFFIXES = (".png", ".json", ".html", ".npz", ".csv")


def jsonable(value):
    """``value`` with numpy types, paths and tuples turned into plain JSON types;
    non-finite floats become ``None``."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return [jsonable(v) for v in value.tolist()] if value.ndim else jsonable(value.item())
    if isinstance(value, np.generic):
        return jsonable(value.item())
    if isinstance(value, bool) or value is None or isinstance(value, (int, str)):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"{type(value).__name__} is not JSON serialisable: {value!r}")


def to_json(data, *, indent: int | None = 2) -> str:
    """The project's JSON text of ``data`` (see :func:`jsonable`); always valid JSON."""
    return json.dumps(jsonable(data), indent=indent, allow_nan=False)


def _first_existing(path: Path) -> Path:
    probe = path
    while not probe.exists() and not probe.is_symlink():
        if probe.parent == probe:
            break
        probe = probe.parent
    return probe


def _check_creatable(option: str, path: Path, what: str) -> None:
    """The nearest existing ancestor of ``path`` must be a writable folder."""
    ancestor = _first_existing(path.parent)
    if not ancestor.is_dir():
        raise ValueError(f"{option} = '{path}' breaks 'a {what} whose parent folders can be "
                         f"created' ('{ancestor}' is a file)")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise ValueError(f"{option} = '{path}' breaks 'a writable location' (no write "
                         f"permission in '{ancestor}', or a read-only file system)")


def _is_own_set(folder: Path) -> bool:
    """Whether ``folder`` is an earlier output set: it has the marker, or (sets written
    before the marker existed) a summary.json and only files of the kinds the commands
    write."""
    if (folder / MARKER).is_file():
        return True
    entries = list(folder.iterdir())
    return (folder / "summary.json").is_file() and all(
        e.is_file() and e.suffix in _OWN_SUFFIXES for e in entries)


def check_output_dir(path, option: str = "--out") -> Path:
    """Raise ``ValueError`` unless ``path`` can receive an output set (see the module)."""
    if path is None or str(path).strip() == "":
        raise ValueError(f"{option} = {path!r} breaks 'a folder path'")
    path = Path(path)
    if path.exists() or path.is_symlink():
        if not path.is_dir():
            raise ValueError(f"{option} = '{path}' breaks 'a folder (new, empty or an earlier "
                             "drake-slide output)' (it is a file)")
        resolved, cwd = path.resolve(), Path.cwd().resolve()
        if resolved == cwd or resolved in cwd.parents or resolved.parent == resolved:
            raise ValueError(f"{option} = '{path}' breaks 'not the current folder, one above "
                             "it or the root' (the output set replaces the whole folder)")
        if any(path.iterdir()) and not _is_own_set(path):
            raise ValueError(f"{option} = '{path}' breaks 'a new or empty folder, or an earlier "
                             f"drake-slide output set' (it holds other files and no {MARKER} "
                             "marker; it is never overwritten)")
        if not os.access(path.parent, os.W_OK | os.X_OK):
            raise ValueError(f"{option} = '{path}' breaks 'a replaceable folder' (no write "
                             f"permission in '{path.parent}', or a read-only file system)")
        return path
    _check_creatable(option, path, "folder")
    return path


def check_output_file(path, option: str = "--out") -> Path:
    """Raise ``ValueError`` unless a file can be written (atomically) at ``path``."""
    if path is None or str(path).strip() == "":
        raise ValueError(f"{option} = {path!r} breaks 'a file path'")
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{option} = '{path}' breaks 'a file path' (it is a folder)")
    if path.exists() and not os.access(path.parent, os.W_OK | os.X_OK):
        raise ValueError(f"{option} = '{path}' breaks 'a writable location' (no write "
                         f"permission in '{path.parent}', or a read-only file system)")
    _check_creatable(option, path, "file")
    return path


class OutputSet:
    """A folder of results written as a whole (staging folder, then swap; see the module).

    Use as a context manager around the command's work::

        with OutputSet(args.out, command="fcmap") as out:   # checks args.out first
            ...
            out.write_json("summary.json", summary)
            save_figure(fig, out.path("fcmap.png"))

    The location is checked and the staging folder created on construction, so an
    unusable ``--out`` fails before any work. Leaving the block normally swaps the set
    in; an exception (or ``discard()``) deletes it and leaves the target as it was.
    """

    def __init__(self, target, *, command: str, option: str = "--out"):
        self.target = check_output_dir(target, option)
        self.command = command
        self.option = option
        self.files: list[str] = []
        self._created: list[Path] = []
        missing = []
        parent = self.target.parent
        while not parent.exists():
            missing.append(parent)
            parent = parent.parent
        try:
            for folder in reversed(missing):
                folder.mkdir()
                self._created.append(folder)
            self.staging = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.",
                                                 suffix=".partial", dir=self.target.parent))
        except OSError as err:
            self._remove_created()
            raise ValueError(f"{option} = '{self.target}' breaks 'a writable location' "
                             f"({err.strerror})") from err
        self._open = True

    # -- writing -----------------------------------------------------------------------
    def path(self, name: str) -> Path:
        """Where to write the file ``name`` of the set (inside the staging folder)."""
        if not self._open:
            raise RuntimeError(f"the output set {self.target} is already closed")
        relative = Path(name)
        if relative.is_absolute() or ".." in relative.parts:
            raise ValueError(f"output file name {name!r} breaks 'a plain relative name'")
        full = self.staging / relative
        full.parent.mkdir(parents=True, exist_ok=True)
        if str(relative) not in self.files:
            self.files.append(str(relative))
        return full

    def final_path(self, name: str) -> Path:
        """Where ``name`` will be once the set is swapped in (for messages)."""
        return self.target / name

    def write_text(self, name: str, text: str) -> Path:
        path = self.path(name)
        path.write_text(text, encoding="utf-8")
        return path

    def write_json(self, name: str, data) -> Path:
        """Write ``data`` with :func:`to_json` (the one encoder) as ``name``."""
        return self.write_text(name, to_json(data) + "\n")

    def write_figure(self, name: str, fig, **savefig) -> Path:
        """Save a matplotlib figure as PNG ``name``."""
        path = self.path(name)
        fig.savefig(path, format="png", **savefig)
        return path

    def write_figures_and_summary(self, figures, summary: dict, *, close, **savefig) -> list:
        """Write each ``(name, make_figure)`` of ``figures`` (closing every figure with
        ``close``), then ``summary.json`` with its ``files`` set; returns the file names."""
        names = []
        for name, make in figures:
            fig = make()
            try:
                self.write_figure(name, fig, **savefig)
            finally:
                close(fig)
            names.append(name)
        summary["files"] = ["summary.json", *names]
        self.write_json("summary.json", summary)
        return summary["files"]

    # -- finishing ---------------------------------------------------------------------
    def commit(self) -> Path:
        """Swap the staging folder in place of the target; returns the target."""
        if not self._open:
            return self.target
        (self.staging / MARKER).write_text(f"drake-slide {self.command}\n", encoding="utf-8")
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(self.staging, 0o777 & ~umask)
        old = None
        if self.target.exists() or self.target.is_symlink():
            old = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.", suffix=".old",
                                        dir=self.target.parent))
            old.rmdir()
            os.replace(self.target, old)
        try:
            os.replace(self.staging, self.target)
        except BaseException:
            if old is not None:
                os.replace(old, self.target)
            raise
        self._open = False
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        return self.target

    def discard(self) -> None:
        """Delete the staging folder (and parent folders this set created)."""
        if self._open:
            shutil.rmtree(self.staging, ignore_errors=True)
            self._open = False
            self._remove_created()

    def _remove_created(self) -> None:
        for folder in reversed(self._created):
            try:
                folder.rmdir()
            except OSError:
                break
        self._created = []

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is None:
            try:
                self.commit()
            except BaseException:
                self.discard()
                raise
        else:
            self.discard()
        return False
