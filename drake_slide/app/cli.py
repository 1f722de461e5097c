"""The ``drake-slide`` command line: one subcommand per job.

Each subcommand lives in its own module of :mod:`drake_slide.app.commands` exposing
``add_arguments(parser)`` and ``run(args) -> int``; this file only wires them up.
``drake_slide.app`` is the top layer: it may import ``planning`` and ``hardware_sim``,
and nothing imports it.
Inputs at this boundary are metres and degrees (labelled in every ``--help``).
"""

from __future__ import annotations

import argparse
import os
import sys

from drake_slide.app.commands import (
    bench,
    fcmap,
    identify,
    iterate,
    limit_surface,
    loop_compare,
    one_dof,
    plan,
    regrasp,
    soft_catch,
    spring_regrasp,
    sweep,
    trials,
)

# (subcommand, module, one-line help), registered explicitly. Order is the order shown
# in --help; a test checks that every module of drake_slide.app.commands is listed.
SUBCOMMANDS = (
    ("regrasp", regrasp,
     "main job: plan and execute the thesis' pinch regrasp on the simulated ERIN station"),
    ("loop-compare", loop_compare,
     "loop modes (open, estimate, feedback, both) over true frictions on the station"),
    ("trials", trials,
     "repeatability: seeded three-iteration regrasp trials on the station, in parallel"),
    ("sweep", sweep,
     "Monte-Carlo robustness maps: seeded regrasp trials over a grid of scenario fields, "
     "locally or on Dask"),
    ("plan", plan,
     "plan one dynamic pinch regrasp (the 15-variable program, Sec. 4.5)"),
    ("iterate", iterate,
     "iterative plan-and-execute on the analytic pinch simulator (Sec. 4.7.2-4.7.3)"),
    ("one-dof", one_dof,
     "the 1-DOF sliding template: three-phase plan, Theorem 1, iterative error reduction"),
    ("limit-surface", limit_surface,
     "pinch-grasp limit surfaces: numeric integral vs ellipsoid A(gamma), Fig. 4.7 example"),
    ("fcmap", fcmap,
     "spring-sliding regrasp (ch. 5): FCmap, most robust curve, robust path, simulation"),
    ("spring-regrasp", spring_regrasp,
     "main job, ch. 5: identify, plan and execute the spring regrasp on the Allegro station"),
    ("identify", identify,
     "identify mu, K1, K2, p01, p02 from a fingertip trajectory file (Sec. 5.7.2)"),
    ("soft-catch", soft_catch,
     "the ch. 3 soft-catch-a-ball demo on the simulated WAM with vision delay and CAF"),
    ("bench", bench,
     "run the benchmarks: medians beside same-run baselines"),
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="drake-slide",
        description="Plan and simulate in-hand sliding regrasps with Drake.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module, help_text in SUBCOMMANDS:
        p = sub.add_parser(name, help=help_text, description=help_text)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


# Exceptions that are the user's input or environment, reported in one line: bad values
# (ValueError), pydrake's YAML and argument errors (RuntimeError), the file system
# (OSError), YAML syntax (yaml.YAMLError, a ValueError subclass is not guaranteed), damaged
# files (EOFError, zipfile.BadZipFile is an Exception), and Ctrl-C.
def _user_errors() -> tuple:
    import zipfile

    import yaml

    return (ValueError, RuntimeError, OSError, EOFError, yaml.YAMLError, zipfile.BadZipFile)


def error_message(command: str, err: BaseException) -> str:
    """The one line ``drake-slide COMMAND: error: ...`` for ``err``."""
    if isinstance(err, KeyboardInterrupt):
        text = "interrupted (Ctrl-C); no output written"
    elif isinstance(err, OSError) and err.filename is not None:
        text = f"{err.strerror or type(err).__name__}: '{err.filename}'"
    else:
        text = str(err).strip() or type(err).__name__
        if not isinstance(err, (ValueError, RuntimeError)):
            text = f"{type(err).__name__}: {text}"
    # One line: multi-line messages (pydrake's YAML errors) are joined.
    text = " ".join(part.strip() for part in text.splitlines() if part.strip())
    return f"drake-slide {command}: error: {text}"


class _StdoutToStderr:
    """Route file descriptor 1 to stderr while a command runs, and Python's ``sys.stdout``
    to the real stdout: solver printouts (SNOPT, IPOPT write to fd 1 from C) cannot mix
    into the command's output (``--json`` stays parseable). Only when ``sys.stdout`` is
    the process' fd 1 (not under a test's capture or a ``redirect_stdout``)."""

    def __enter__(self):
        self._saved = None
        try:
            if sys.stdout.fileno() != 1:
                return self
        except (AttributeError, OSError, ValueError):
            return self
        sys.stdout.flush()
        self._saved = os.dup(1)
        self._old_stdout = sys.stdout
        os.dup2(2, 1)
        sys.stdout = open(os.dup(self._saved), "w", encoding=self._old_stdout.encoding,
                          errors=self._old_stdout.errors, buffering=1, closefd=True)
        return self

    def __exit__(self, *exc):
        if self._saved is None:
            return False
        try:
            sys.stdout.flush()
            sys.stdout.close()
        finally:
            sys.stdout = self._old_stdout
            os.dup2(self._saved, 1)
            os.close(self._saved)
        return False


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    debug = bool(os.environ.get("DRAKE_SLIDE_DEBUG"))
    try:
        with _StdoutToStderr():
            return int(args._run(args) or 0)
    except KeyboardInterrupt as err:
        if debug:
            raise
        print(error_message(args.command, err), file=sys.stderr)
        return 130
    except _user_errors() as err:
        # Bad input and the environment are reported in one line naming the argument or
        # field, the value and the rule; DRAKE_SLIDE_DEBUG=1 shows the traceback.
        if debug:
            raise
        print(error_message(args.command, err), file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
