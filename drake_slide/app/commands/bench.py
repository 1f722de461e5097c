"""``drake-slide bench``: run the registered benchmarks."""

from __future__ import annotations

import sys

from drake_slide.app.bench import catalog
from drake_slide.app.bench import harness as bench


def add_arguments(parser) -> None:
    parser.add_argument("--only", default="*", metavar="GLOB",
                        help="run only benchmarks whose name matches GLOB (e.g. 'caf.*')")
    parser.add_argument("--quick", action="store_true",
                        help="fewer repeats and smaller problem sets (for a smoke run)")
    parser.add_argument("--list", action="store_true", help="list benchmark names and exit")
    parser.add_argument("--json", action="store_true", help="print results as JSON on stdout")


def run(args) -> int:
    if args.list:
        for name in sorted(catalog.registry()):
            print(name)
        return 0
    results = bench.run_benchmarks(
        catalog.registry(), args.only, quick=args.quick,
        progress=lambda msg: print(msg, file=sys.stderr),
    )
    if args.json:
        print(bench.results_json(results))
    else:
        print(bench.format_table(results))
    return 0 if all(r.passed is not False for r in results) else 1
