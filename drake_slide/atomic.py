"""Atomic output files: write to a temporary file next to the target, then rename.

Every file the commands write (figures, summaries, plans, replays, models) goes through
:func:`atomic_path`, so a crash or a full disk never leaves a half-written result.
"""

import contextlib
import os
import tempfile
from pathlib import Path

__all__ = ["atomic_path", "write_figures_and_summary"]


@contextlib.contextmanager
def atomic_path(path, *, suffix: str = ""):
    """Yield a temporary path next to ``path``; on success rename it onto ``path``.

    The file gets the usual permissions (0666 minus the umask); on an exception the
    temporary file is removed and ``path`` is left untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".partial" + suffix,
                               dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_figures_and_summary(out_dir, figures, summary: dict, *, close, dpi: int) -> list:
    """Save each ``(file name, make)`` of ``figures`` (``make()`` returns a matplotlib
    figure, ``close(fig)`` frees it) as PNG, then ``summary`` (its ``files`` set to what
    was written) as ``summary.json``, every file atomically; returns the file names."""
    import json

    out_dir = Path(out_dir)
    names = []
    for name, make in figures:
        fig = make()
        try:
            with atomic_path(out_dir / name) as tmp:
                fig.savefig(tmp, format="png", dpi=dpi)
        finally:
            close(fig)
        names.append(name)
    summary["files"] = ["summary.json", *names]
    text = json.dumps(summary, indent=2, default=float)
    with atomic_path(out_dir / "summary.json") as tmp:
        tmp.write_text(text + "\n", encoding="utf-8")
    return summary["files"]
