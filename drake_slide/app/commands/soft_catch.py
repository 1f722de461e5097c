"""``drake-slide soft-catch``: the soft-catch-a-ball demo of thesis Sec. 3.4.

Builds the simulated ERIN testbed with the plastic palm board on the WAM and a 2.5 in
pressure ball (``hardware_sim.soft_catch.station``), throws the ball (seeded), catches it with the
500 Hz catch controller fed by the motion capture and CAF estimate, and writes to
``--out`` (default ``out/soft_catch``): ``summary.json`` (every measured number, the
scenario as YAML), ``soft_catch.png`` (Fig. 3.6 analogue) and ``replay.html`` (a
self-contained Meshcat replay). Every file is written atomically.

Exit code 0 when the ball was caught (resting on the board near its centre at the end),
1 for a failed catch (the summary says why and when), 2 for bad input.
"""

import json
import sys
from pathlib import Path

import numpy as np

from drake_slide.atomic import atomic_path


def add_arguments(parser) -> None:
    parser.add_argument("--scenario", default="Default", metavar="NAME",
                        help="named scenario of hardware_sim/scenarios/soft_catch.yaml "
                             "(default: Default)")
    parser.add_argument("--scenario-text", default="{}", metavar="YAML",
                        help="YAML overriding scenario fields (SI units; fields ending in "
                             "_deg are degrees), e.g. '{throw: {release_velocity: [-0.5, "
                             "-0.08, 1.1]}}'")
    parser.add_argument("--seed", type=int, default=None, metavar="N",
                        help="random seed of the throw perturbation and the vision "
                             "(overrides the scenario's random_seed)")
    parser.add_argument("--out", default="out/soft_catch", metavar="DIR",
                        help="output folder (default: out/soft_catch)")
    parser.add_argument("--meshcat", action="store_true",
                        help="watch live in Meshcat (prints its URL; the simulation is paced "
                             "at real time)")
    parser.add_argument("--json", action="store_true",
                        help="print the summary as JSON instead of the table")


def _load(args):
    from hardware_sim.soft_catch.scenario import load_soft_catch_scenario

    scenario = load_soft_catch_scenario(scenario_name=args.scenario,
                                        scenario_text=args.scenario_text)
    if args.seed is not None:
        if args.seed < 0:
            raise ValueError(f"--seed = {args.seed} breaks 'integer >= 0'")
        scenario.random_seed = int(args.seed)
        scenario.validate()
    return scenario


def run(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from pydrake.geometry import Meshcat

    from drake_slide.app.figures.soft_catch import catch_figure
    from drake_slide.app.figures.spring import save_figure
    from hardware_sim.soft_catch.scenario import dump_soft_catch_scenario
    from hardware_sim.soft_catch.station import run_soft_catch

    scenario = _load(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    meshcat = Meshcat()
    if args.meshcat:
        print(f"Meshcat: {meshcat.web_url()}", file=sys.stderr)
    result = run_soft_catch(scenario=scenario, meshcat=meshcat,
                            replay_html=out / "replay.html",
                            realtime_rate=1.0 if args.meshcat else 0.0)
    save_figure(catch_figure(result), out / "soft_catch.png")
    summary = result.summary()
    summary["scenario_name"] = args.scenario
    summary["scenario_yaml"] = dump_soft_catch_scenario(scenario)
    with atomic_path(out / "summary.json") as tmp:
        tmp.write_text(json.dumps(summary, indent=2, default=_json_default) + "\n")
    _report(args, summary, out)
    return 0 if result.success else 1


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def _fmt(value, scale: float = 1.0, digits: int = 3) -> str:
    return "n/a" if value is None else f"{scale * value:.{digits}f}"


def _report(args, summary: dict, out: Path) -> None:
    if args.json:
        printable = {k: v for k, v in summary.items() if k != "scenario_yaml"}
        print(json.dumps(printable, indent=2, default=_json_default))
        return
    verdict = "CAUGHT" if summary["success"] else "FAILED"
    print(f"soft catch: {verdict} ({summary['reason']})")
    print(f"  free flight detected {_fmt(summary['detect_time'])} s, committed "
          f"{_fmt(summary['commit_time'])} s, planned contact "
          f"{_fmt(summary['planned_contact_time'])} s, first contact "
          f"{_fmt(summary['contact_time'])} s ({summary['replans']} replans)")
    print(f"  at contact: ball {_fmt(summary['ball_speed_at_contact'])} m/s, relative to "
          f"the palm {_fmt(summary['relative_speed_at_contact'])} m/s (normal "
          f"{_fmt(summary['relative_normal_speed_at_contact'])}, tangential "
          f"{_fmt(summary['relative_tangential_speed_at_contact'])}) = "
          f"{_fmt(summary['relative_speed_fraction'], 100, 1)} % of the ball speed")
    position_error = _fmt(summary["position_error_at_contact_norm"], 1e3, 1)
    print(f"  matching at contact: position {position_error} mm, velocity "
          f"{_fmt(summary['velocity_error_at_contact_norm'])} m/s; "
          f"max bounce {_fmt(summary['max_bounce_height'], 1e3, 1)} mm "
          f"({summary['separations']} separations)")
    print(f"  at the end: {_fmt(summary['final_offset'], 1e3, 1)} mm from the palm centre, "
          f"{_fmt(summary['final_relative_speed'])} m/s; max palm tilt "
          f"{_fmt(summary['max_tilt_deg'], 1, 1)} deg")
    print(f"  simulated {_fmt(summary['sim_time'], 1, 2)} s in {_fmt(summary['wall_time'], 1, 2)}"
          f" s (real-time factor {_fmt(summary['realtime_factor'], 1, 2)})")
    print(f"wrote {out}/summary.json, soft_catch.png, replay.html", file=sys.stderr)
