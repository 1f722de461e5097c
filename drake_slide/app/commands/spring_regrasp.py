"""``drake-slide spring-regrasp``: the chapter-5 experiment on the Allegro spring station.

Identification run (the hand 0.15 m down over 10 s, Sec. 5.7.2), identification of mu,
K_1^H, K_2^H, p_01^H, p_02^H from its recording, the robust regrasp S -> G planned with
the identified parameters (Sec. 5.7.3) and executed on the station, and the quasistatic
model on the executed hand motion (:mod:`hardware_sim.spring.experiment`). Progress on
stderr. Writes to ``--out`` as one output set (``drake_slide.app.outputs``; ``--out`` checked
before any work):

* ``summary.json``: identified vs programmed parameters, simulated friction, travel,
  final errors at G (physics and model), object drift, real-time factor, wall time,
  success and reason;
* ``fig5_9_identification.png``: recorded vs fitted fingertip heights (Fig. 5.9);
* ``fig5_10_fcmap.png``: FCmap with xi*, the planned and the executed path (Fig. 5.10);
* ``fig5_11_snapshots.png``: planned snapshots (Fig. 5.11) of the identified model;
* ``fig5_12_execution.png``: executed vs model contact heights (Fig. 5.12);
* ``replay.html`` (with ``--meshcat`` or ``visualization.replay_html``): the regrasp run.

Exit code 0 on success, 1 when the experiment failed (reason in the summary), 2 for
bad input (refused before simulating).
"""

from __future__ import annotations

import sys
import time

import numpy as np

from drake_slide.app.outputs import OutputSet, to_json

__all__ = ["add_arguments", "run"]


def add_arguments(parser) -> None:
    from hardware_sim.spring.scenario import spring_scenario_names

    parser.add_argument("--scenario", default="Default", metavar="NAME",
                        help="named scenario of hardware_sim/spring/scenarios/"
                             f"spring_station.yaml (one of {', '.join(spring_scenario_names())})")
    parser.add_argument("--scenario-text", default="{}", metavar="YAML",
                        help="YAML overriding scenario fields, e.g. "
                             "\"{contact: {finger_friction: 0.3}}\" (SI units)")
    parser.add_argument("--out", default="out/spring_regrasp", metavar="DIR",
                        help="output folder (default out/spring_regrasp)")
    parser.add_argument("--json", action="store_true", help="print summary.json on stdout")
    parser.add_argument("--meshcat", action="store_true",
                        help="serve Meshcat live and write replay.html of the regrasp run")


def _figures(out: OutputSet, result) -> list[str]:
    from drake_slide.app.figures import new_figure as _new_figure
    from drake_slide.app.figures import spring as figs

    files = []
    obj = result.config.extruded_object
    traj, ident = result.trajectory, result.identification
    fig = _new_figure(7.0, 4.0)
    ax = fig.add_subplot(1, 1, 1)
    for i, color in ((0, "tab:blue"), (1, "tab:red")):
        ax.plot(traj.t, 1e3 * traj.fingertips[:, i, 1], "--", color=color, lw=1.0,
                label=f"finger {i + 1} recorded (station)")
        if ident.fitted_heights is not None:
            ax.plot(traj.t, 1e3 * ident.fitted_heights[:, i], "-", color=color, lw=1.4,
                    label=f"finger {i + 1} fitted")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("contact height $y_{fi}^B$ [mm]")
    ax.set_title("Fig. 5.9: identification fit on the station's recording")
    ax.legend(fontsize=7)
    fig.tight_layout()
    figs.save_figure(fig, out.path("fig5_9_identification.png"))
    files.append("fig5_9_identification.png")
    plan = result.plan
    if plan is not None and plan.success:
        cfg = result.config
        fig = figs.fcmap_figure(plan.fcmap, curve=plan.curve, plan=plan, start=cfg.start,
                                goal=cfg.goal)
        record = result.regrasp_record
        if record is not None:
            window = record.path_slice()
            executed = record.fingertips[window][:, :, 1]
            fig.axes[0].plot(executed[:, 0], executed[:, 1], "b-", lw=1.4,
                             label="executed (station)")
            fig.axes[0].legend(fontsize=7)
        figs.save_figure(fig, out.path("fig5_10_fcmap.png"))
        files.append("fig5_10_fcmap.png")
        from planning.spring.regrasp import simulate_spring_plan

        sim = simulate_spring_plan(plan)
        figs.save_figure(figs.snapshot_figure(plan, sim), out.path("fig5_11_snapshots.png"))
        files.append("fig5_11_snapshots.png")
        if record is not None and result.model_heights is not None:
            window = record.path_slice()
            t = record.t[window] - record.t[window][0]
            fig = _new_figure(7.0, 4.0)
            ax = fig.add_subplot(1, 1, 1)
            for i, color in ((0, "tab:blue"), (1, "tab:red")):
                ax.plot(t, 1e3 * record.fingertips[window][:, i, 1], "--", color=color,
                        label=f"finger {i + 1} station")
                ax.plot(t, 1e3 * result.model_heights[:, i], "-", color=color,
                        label=f"finger {i + 1} quasistatic model")
                ax.axhline(1e3 * cfg.goal[i], color=color, lw=0.6, ls=":")
            ax.set_xlabel("t [s] (from the approach's start)")
            ax.set_ylabel("contact height $y_{fi}^B$ [mm]")
            ax.set_title("Fig. 5.12: executed regrasp vs the model on the executed motion")
            ax.legend(fontsize=7)
            fig.tight_layout()
            figs.save_figure(fig, out.path("fig5_12_execution.png"))
            files.append("fig5_12_execution.png")
        del obj
    return files


def run(args) -> int:
    from hardware_sim.spring.scenario import load_spring_scenario

    started = time.perf_counter()
    scenario = load_spring_scenario(scenario_name=args.scenario,
                                    scenario_text=args.scenario_text)
    meshcat = None
    if args.meshcat or scenario.visualization.replay_html:
        from pydrake.geometry import Meshcat

        meshcat = Meshcat()
        print(f"meshcat: {meshcat.web_url()}", file=sys.stderr)
    with OutputSet(args.out, command="spring-regrasp") as out:
        return _run(args, out, scenario, meshcat, started)


def _run(args, out: OutputSet, scenario, meshcat, started: float) -> int:
    from drake_slide.app.progress import Progress
    from hardware_sim.common.meshcat import frame_camera, write_replay
    from hardware_sim.spring.experiment import run_spring_experiment

    with Progress(100, "spring-regrasp", enabled=not args.json) as bar:
        def progress(note: str, fraction: float) -> None:
            bar.done = 0
            bar.update(int(100 * fraction), note)

        result = run_spring_experiment(scenario, meshcat=meshcat, progress=progress)
        files = _figures(out, result)
        if meshcat is not None:
            record = result.regrasp_record
            if record is not None and len(record.object_position):
                # Open the replay on the object and the fingers round it (0.2 m: the
                # object's half-size plus the fingers), not on the whole arm from afar.
                frame_camera(meshcat, record.object_position, pad=0.2)
            write_replay(meshcat, out.path("replay.html"))
            files.append("replay.html")
        bar.done = 0
        bar.update(100, "done")
    summary = result.summary
    summary["wall_time_s"] = time.perf_counter() - started
    summary["scenario"] = args.scenario
    summary["files"] = ["summary.json", *files]
    out.write_json("summary.json", summary)
    if args.json:
        print(to_json(summary))
    else:
        _print(summary)
    print(f"wrote {out.target}/", file=sys.stderr)
    return 0 if result.success else 1


def _print(summary: dict) -> None:
    ident, prog = summary.get("identified", {}), summary["programmed"]
    if ident:
        print(f"mu: identified {ident['mu']:.4f}, simulated "
              f"{summary['simulated_friction']['finger_object']:.4f}")
        for key in ("K1", "K2"):
            print(f"{key} diag: identified {np.round(np.diag(ident[key]), 2).tolist()} N/m, "
                  f"programmed {np.round(np.diag(prog[key]), 2).tolist()} N/m")
        for key in ("p01", "p02"):
            print(f"{key}: identified {np.round(1e3 * np.array(ident[key]), 2).tolist()} mm, "
                  f"programmed {np.round(1e3 * np.array(prog[key]), 2).tolist()} mm")
    if "final_error_mm" in summary:
        print(f"final error at G {np.round(summary['final_error_mm'], 2).tolist()} mm of "
              f"travel {np.round(summary['travel_mm'], 1).tolist()} mm; model on the executed "
              f"motion {np.round(summary['model_final_error_mm'], 2).tolist()} mm")
        print(f"object drift {summary['object_drift_mm']:.3f} mm; real-time factor "
              f"{summary['real_time_factor']:.2f}; wall {summary['wall_time_s']:.1f} s")
    print(f"success: {summary.get('success')} ({summary.get('reason')})")
