"""A table of bad and hostile inputs run through the installed ``drake-slide`` CLI.

    python -m drake_slide.app.badinputs              # every row, one line each
    python -m drake_slide.app.badinputs --only yaml  # rows whose class contains 'yaml'
    python -m drake_slide.app.badinputs --cli "python -m drake_slide.app.cli"
    python -m drake_slide.app.badinputs --fork       # one import, a forked child per row

Each row runs the CLI in a fresh temporary folder (the inputs it needs are made there)
with a CPU-time limit (and a wall-time backstop) and prints: the class, the input, the
exit code, the first line of the message (stderr), and whether anything was written. A
row is a *clear* refusal when the command exits with 2 (or 130), says
``drake-slide CMD: error: ...`` in one line without a traceback, ends within the limits
and writes nothing; anything else counts as *other*. The counts are printed at the end
(exit code 0 when every row is clear).
"""

from __future__ import annotations

import argparse
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# (class, arguments). Placeholders: {FILE} an existing file, {DIR} an existing foreign
# non-empty folder, {RO} a read-only folder, {OUT} a fresh output path, {MOTIONLESS} a
# trajectory CSV with a motionless hand, {BINARY} random bytes, {EMPTY} an empty file,
# {NANPLAN}... see _prepare.
ROWS: tuple[tuple[str, str], ...] = (
    # --- output locations, checked before any work
    ("output", "regrasp --out {FILE}"),
    ("output", "one-dof --out {FILE}"),
    ("output", "one-dof --out {FILE}/sub"),
    ("output", "one-dof --out /proc/drake_slide_out"),  # not writable, even for root
    ("output", "one-dof --out {DIR}"),
    ("output", "limit-surface --out {FILE}"),
    ("output", "iterate --trials 1 --iterations 1 --out {FILE}"),
    ("output", "fcmap --grid-size 10 --out {FILE}"),
    ("output", "soft-catch --out {FILE}"),
    ("output", "trials --n 1 --out {FILE}"),
    ("output", "identify {SYNTH} --out {FILE}"),
    ("output", "identify --make-synthetic {DIR}"),
    ("output", "plan --out {DIR}"),
    ("output", "plan --plot {FILE}"),
    # --- scenario YAML: syntax, structure, types, ranges (before pydrake sees them)
    ("yaml", "regrasp --scenario-text '{contact: {friction: 0.16}'"),
    ("yaml", "regrasp --scenario-text '{contact: 5}'"),
    ("yaml", "regrasp --scenario-text '[1, 2]'"),
    ("yaml", "regrasp --scenario-text '{contact: {friction: abc}}'"),
    ("yaml", "regrasp --scenario-text '{plant_config: {stiction_tolerance: -1}}'"),
    ("yaml", "regrasp --scenario-text '{contact: {friction: 1e9}}'"),
    ("yaml", "regrasp --scenario-text '{contact: {friction: .nan}}'"),
    ("yaml", "regrasp --scenario-text '{vision: {network_delay_mean: -0.01}}'"),
    ("yaml", "regrasp --scenario-text '{initial: {elbow: 1.5}}'"),
    ("yaml", "regrasp --scenario NoSuchScenario"),
    ("yaml", "trials --n 1 --scenario-text '{contact: 5}'"),
    ("yaml", "soft-catch --scenario-text '{throw: 5}'"),
    ("yaml", "soft-catch --scenario-text '{throw: {release_velocity: [1, 2'"),
    ("yaml", "fcmap --config-text '{goal: [0.06, 0.04}'"),
    ("yaml", "fcmap --config-text '{goal: 5}'"),
    # --- durations, counts and sizes without bounds
    ("bounds", "regrasp --scenario-text '{executor: {settle_time: 1e9}}'"),
    ("bounds", "regrasp --scenario-text '{simulation_duration: 1e12}'"),
    ("bounds", "soft-catch --scenario-text '{simulation_duration: 1e9}'"),
    ("bounds", "limit-surface --gammas 100000"),
    ("bounds", "iterate --trials 100000"),
    ("bounds", "regrasp --iterations 100000"),
    ("bounds", "trials --n 100000"),
    ("bounds", "fcmap --grid-size 100000"),
    ("bounds", "identify --make-synthetic {OUT}.csv --samples 1000000000"),
    ("bounds", "one-dof --iterations 100000000"),
    # --- silently wrong results
    ("wrong", "identify {MOTIONLESS}"),
    ("wrong", "identify --make-synthetic {OUT}.csv --noise-mm nan"),
    ("wrong", "identify --make-synthetic {OUT}.csv --noise-mm -1"),
    # --- misleading messages and files
    ("files", "plan --mu 1e6"),
    ("files", "identify {DIR}"),
    ("files", "identify {BINARY}"),
    ("files", "identify {EMPTY}"),
    ("files", "identify {OUT}/missing.csv"),
    ("files", "fcmap --config {BINARY}"),
    ("files", "fcmap --config {DIR}"),
    # --- geometry and angles
    ("geometry", "plan --goal 0 0.03 180"),
    ("geometry", "plan --goal 0 0 540"),
    ("geometry", "plan --init 0.08 0 164"),
    ("geometry", "regrasp --scenario-text '{initial: {grasp: {x: 0.055}}}'"),
)


_MOTIONLESS: list[str] = []


def _motionless_csv() -> str:
    """A valid fingertip trajectory whose hand and fingertips never move (200 samples):
    the first sample of the synthetic Sec. 5.7.2 experiment, held."""
    if not _MOTIONLESS:
        from planning.spring.identify import COLUMNS, make_synthetic_trajectory

        first = make_synthetic_trajectory(seed=0, samples=20, fingertip_noise=0.0,
                                          hand_noise=0.0).as_columns()[0]
        rows = [",".join(COLUMNS)]
        for k in range(200):
            rows.append(",".join([f"{0.01 * k:.3f}"] + [f"{v:.9g}" for v in first[1:]]))
        _MOTIONLESS.append("\n".join(rows) + "\n")
    return _MOTIONLESS[0]


def _prepare(folder: Path) -> dict:
    """Make the inputs the rows refer to; returns the placeholder values."""
    file_ = folder / "a_file.txt"
    file_.write_text("not a folder\n")
    foreign = folder / "my_documents"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("precious\n")
    read_only = folder / "read_only"
    read_only.mkdir()
    read_only.chmod(0o555)
    binary = folder / "binary.csv"
    binary.write_bytes(bytes(range(256)) * 8)
    empty = folder / "empty.csv"
    empty.write_text("")
    motionless = folder / "motionless.csv"
    motionless.write_text(_motionless_csv())
    synth = folder / "synthetic.csv"
    synth.write_text(_motionless_csv())
    return {"FILE": str(file_), "DIR": str(foreign), "RO": str(read_only),
            "BINARY": str(binary), "EMPTY": str(empty), "MOTIONLESS": str(motionless),
            "SYNTH": str(synth), "OUT": str(folder / "new_output")}


def _snapshot(folder: Path) -> dict:
    state = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            path = Path(root) / name
            try:
                state[str(path.relative_to(folder))] = path.stat().st_mtime_ns
            except OSError:
                pass
    return state


def _first_line(text: str) -> str:
    lines = [line for line in text.splitlines() if line.strip()]
    if not lines:
        return ""
    if any(line.startswith("Traceback") for line in lines):
        return "TRACEBACK: " + lines[-1].strip()
    errors = [line for line in lines if ": error: " in line]
    return (errors[0] if errors else lines[0]).strip()


def _run_forked(command: str, folder: Path, *, timeout: float, cpu_limit: float):
    """Run ``drake_slide.app.cli.main`` (what the drake-slide script calls) in a forked
    child of this process, which has imported the CLI once: the same code path as the
    script without paying pydrake's import per row. Returns (exit code, stdout, stderr)."""
    import resource
    import signal

    from drake_slide.app import cli as cli_module

    # Beside the row's folder, not in it (the folder is checked for written files).
    out_path = folder.with_name(folder.name + ".stdout")
    err_path = folder.with_name(folder.name + ".stderr")
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:  # the child: never returns
        code = 1
        try:
            resource.setrlimit(resource.RLIMIT_CPU, (int(cpu_limit), int(cpu_limit) + 5))
            os.chdir(folder)
            for fd, path in ((1, out_path), (2, err_path)):
                handle = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
                os.dup2(handle, fd)
                os.close(handle)
            devnull = os.open(os.devnull, os.O_RDONLY)
            os.dup2(devnull, 0)
            os.environ.pop("DRAKE_SLIDE_DEBUG", None)
            os.environ["MPLBACKEND"] = "Agg"
            try:
                code = int(cli_module.main(shlex.split(command)) or 0)
            except SystemExit as exit_:  # argparse
                code = exit_.code if isinstance(exit_.code, int) else 1
            except BaseException:  # what the interpreter would print
                import traceback

                traceback.print_exc()
                code = 1
        finally:
            try:
                sys.stdout.flush()
                sys.stderr.flush()
            finally:
                os._exit(code)
    deadline = time.perf_counter() + timeout
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        if time.perf_counter() > deadline:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            status = None
            break
        time.sleep(0.05)
    if status is None:
        code = "timeout"
    elif os.WIFSIGNALED(status):
        code = "cpu-limit" if os.WTERMSIG(status) in (signal.SIGXCPU, signal.SIGKILL) \
            else f"signal {os.WTERMSIG(status)}"
    else:
        code = os.WEXITSTATUS(status)
    out, err = (p.read_text(errors="replace") if p.exists() else "" for p in (out_path, err_path))
    for path in (out_path, err_path):
        if path.exists():
            path.unlink()
    return code, out, err


def _run_subprocess(cli: list[str], command: str, folder: Path, env: dict, *,
                    timeout: float, cpu_limit: float):
    def limit_cpu():  # CPU seconds, not wall: a refusal costs the same on a busy machine
        import resource

        resource.setrlimit(resource.RLIMIT_CPU, (int(cpu_limit), int(cpu_limit) + 5))

    try:
        proc = subprocess.run(cli + shlex.split(command), cwd=folder, env=env,
                              capture_output=True, text=True, timeout=timeout,
                              stdin=subprocess.DEVNULL, preexec_fn=limit_cpu)
    except subprocess.TimeoutExpired as expired:
        err = expired.stderr or ""
        return "timeout", "", err.decode(errors="replace") if isinstance(err, bytes) else err
    code = proc.returncode
    if code in (-24, 128 + 24):  # SIGXCPU: the CPU limit was reached
        code = "cpu-limit"
    return code, proc.stdout, proc.stderr


def run_row(cli: list[str] | None, args: str, *, timeout: float, cpu_limit: float) -> dict:
    """Run one row in a fresh temporary folder (``cli`` None: forked in-process); returns
    its outcome."""
    folder = Path(tempfile.mkdtemp(prefix="drake-slide-badinput-"))
    try:
        values = _prepare(folder)
        command = args
        for key, value in values.items():
            command = command.replace("{" + key + "}", value)
        before = _snapshot(folder)
        env = dict(os.environ, MPLBACKEND="Agg")
        env.pop("DRAKE_SLIDE_DEBUG", None)
        started = time.perf_counter()

        if cli is None:
            code, out, err = _run_forked(command, folder, timeout=timeout, cpu_limit=cpu_limit)
        else:
            code, out, err = _run_subprocess(cli, command, folder, env, timeout=timeout,
                                             cpu_limit=cpu_limit)
        wall = time.perf_counter() - started
        after = _snapshot(folder)
        written = sorted(k for k, v in after.items() if before.get(k) != v)
        message = _first_line(err) or _first_line(out)
        clear = (code in (2, 130) and "Traceback" not in err and ": error: " in message
                 and len([ln for ln in err.splitlines() if ": error: " in ln]) == 1
                 and not written)
        return {"input": command.replace(str(folder) + "/", ""), "exit": code,
                "message": message, "written": written, "wall_s": wall, "clear": clear}
    finally:
        ro = folder / "read_only"
        if ro.exists():
            ro.chmod(0o755)
        shutil.rmtree(folder, ignore_errors=True)


def _default_cli() -> list[str]:
    script = Path(sys.executable).with_name("drake-slide")
    if script.exists():
        return [str(script)]
    found = shutil.which("drake-slide")
    if found:
        return [found]
    return [sys.executable, "-m", "drake_slide.app.cli"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m drake_slide.app.badinputs",
        description="Run a table of bad inputs through the drake-slide CLI, one row each.")
    parser.add_argument("--cli", default=None,
                        help="the command to run (default: the installed drake-slide)")
    parser.add_argument("--fork", action="store_true",
                        help="import the CLI once and run each row in a forked child "
                             "(drake_slide.app.cli.main, what the script calls; much "
                             "faster on a busy machine)")
    parser.add_argument("--only", default="", metavar="TEXT",
                        help="only rows whose class or input contains TEXT")
    parser.add_argument("--rows", default=":", metavar="START:STOP",
                        help="only rows START to STOP-1 of the table (default all)")
    parser.add_argument("--cpu-limit", type=float, default=20.0, metavar="S",
                        help="CPU-time limit per row [s] (default 20; a refusal needs ~5 s "
                             "to import pydrake; past the limit the row is 'other')")
    parser.add_argument("--timeout", type=float, default=900.0, metavar="S",
                        help="wall-time limit per row [s] (default 900, a backstop for a busy "
                             "machine)")
    args = parser.parse_args(argv)
    if not (0 < args.timeout <= 3600):
        parser.error(f"--timeout = {args.timeout} breaks '0 < timeout <= 3600'")
    if not (1 <= args.cpu_limit <= 3600):
        parser.error(f"--cpu-limit = {args.cpu_limit} breaks '1 <= cpu-limit <= 3600'")
    if args.fork and args.cli:
        parser.error("give at most one of --fork and --cli")
    cli = None if args.fork else shlex.split(args.cli) if args.cli else _default_cli()
    if args.fork:
        _motionless_csv()  # made before forking (it imports the planner)
    start, _, stop = args.rows.partition(":")
    selected = ROWS[int(start) if start else 0:int(stop) if stop else len(ROWS)]
    rows = [(cls, a) for cls, a in selected if args.only in cls or args.only in a]
    clear = 0
    print(f"{'class':<9} {'exit':>7} {'wrote':<5} {'s':>5}  input  ->  first line of the message")
    for cls, row_args in rows:
        outcome = run_row(cli, row_args, timeout=args.timeout, cpu_limit=args.cpu_limit)
        clear += outcome["clear"]
        wrote = "yes" if outcome["written"] else "no"
        mark = "" if outcome["clear"] else "  [OTHER]"
        print(f"{cls:<9} {outcome['exit']!s:>7} {wrote:<5} {outcome['wall_s']:5.1f}  "
              f"{outcome['input']}  ->  {outcome['message'][:160]}{mark}", flush=True)
    print(f"clear: {clear}, other: {len(rows) - clear} (of {len(rows)})")
    return 0 if clear == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
