"""Atomic output files: write to a temporary file next to the target, then rename.

Single files written by the lower layers (plans, model files, trajectory CSVs) go through
:func:`atomic_path`, so a crash or a full disk never leaves a half-written file. The
command line's output *sets* (a folder of figures and a summary) are written whole by
:class:`drake_slide.app.outputs.OutputSet`.
"""

import contextlib
import os
import tempfile
from pathlib import Path

__all__ = ["atomic_path"]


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
