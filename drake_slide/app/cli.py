"""The ``drake-slide`` command line: one subcommand per job.

Each subcommand lives in its own module exposing ``add_arguments(parser)`` and
``run(args) -> int``; this file only wires them up. It is the one module of
``drake_slide`` allowed to import the layers above (``planning``, ``hardware_sim``).
Inputs at this boundary are metres and degrees (labelled in every ``--help``).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

# (subcommand, module, one-line help). Order is the order shown in --help.
SUBCOMMANDS = (
    ("regrasp", "drake_slide.app.commands.regrasp",
     "main job: plan and execute the thesis' pinch regrasp on the simulated ERIN station"),
    ("trials", "drake_slide.app.commands.trials",
     "repeatability: seeded three-iteration regrasp trials on the station, in parallel"),
    ("plan", "drake_slide.app.commands.plan",
     "plan one dynamic pinch regrasp (the 15-variable program, Sec. 4.5)"),
    ("iterate", "drake_slide.app.commands.iterate",
     "iterative plan-and-execute on the analytic pinch simulator (Sec. 4.7.2-4.7.3)"),
    ("one-dof", "drake_slide.app.commands.one_dof",
     "the 1-DOF sliding template: three-phase plan, Theorem 1, iterative error reduction"),
    ("limit-surface", "drake_slide.app.commands.limit_surface",
     "pinch-grasp limit surfaces: numeric integral vs ellipsoid A(gamma), Fig. 4.7 example"),
    ("fcmap", "drake_slide.app.commands.fcmap",
     "spring-sliding regrasp (ch. 5): FCmap, most robust curve, robust path, simulation"),
    ("spring-regrasp", "drake_slide.app.commands.spring_regrasp",
     "main job, ch. 5: identify, plan and execute the spring regrasp on the Allegro station"),
    ("identify", "drake_slide.app.commands.identify",
     "identify mu, K1, K2, p01, p02 from a fingertip trajectory file (Sec. 5.7.2)"),
    ("soft-catch", "drake_slide.app.commands.soft_catch",
     "the ch. 3 soft-catch-a-ball demo on the simulated WAM with vision delay and CAF"),
    ("bench", "drake_slide.app.commands.bench",
     "run the benchmarks: medians beside same-run baselines"),
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="drake-slide",
        description="Plan and simulate in-hand sliding regrasps with Drake.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module_name, help_text in SUBCOMMANDS:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as err:
            if err.name != module_name:
                raise
            continue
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
