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


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except (ValueError, RuntimeError) as err:
        # Bad input (ValueError) and pydrake's YAML errors (RuntimeError: unknown keys)
        # are reported in one line; DRAKE_SLIDE_DEBUG=1 shows the traceback.
        if os.environ.get("DRAKE_SLIDE_DEBUG"):
            raise
        print(f"drake-slide {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
