"""The dynamic regrasp plan: the data type every planner produces and every executor runs.

A plan holds the object, hand (finger contact frame) and relative trajectories in the
plane of motion, and the WAM joint trajectory for joints 1, 4 and 6, all as
``PiecewisePolynomial`` cubic Hermite splines on one common time grid, plus the phase
times [T1, T2, T3] (Sec. 4.5.1). It saves to and loads from the ``.npz`` format of
``shared/DESIGN.md``; the round trip is exact because the splines are stored as their
knot values and knot derivatives.

Failed plans carry ``success=False`` and a ``reason`` and no trajectories, never a
half-valid plan.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from drake_slide.atomic import atomic_path
from drake_slide.params import ArmLimits, PinchGraspParams, dump_params, load_params

__all__ = [
    "DynamicRegraspPlan",
    "PlanValidation",
    "check_joint_limits",
    "hermite",
    "joint_check_times",
    "joint_limit_margins",
    "load_plan",
    "slide_lead",
]

# WAM joints of the planar 3R arm, in the order of joint_q's rows.
PLANAR_JOINT_NAMES = (1, 4, 6)


def hermite(t: np.ndarray, values: np.ndarray, derivatives: np.ndarray) -> PiecewisePolynomial:
    """A cubic Hermite ``PiecewisePolynomial`` through (N, d) knot values and derivatives."""
    t = np.asarray(t, dtype=float)
    return PiecewisePolynomial.CubicHermite(
        t, np.asarray(values, dtype=float).T, np.asarray(derivatives, dtype=float).T
    )


@dataclasses.dataclass
class PlanValidation:
    """Result of forward-simulating a plan with the analytic pinch simulator (Sec. 4.7)."""

    # True when every check below passed.
    valid: bool
    # Human-readable list of the checks that failed (empty when valid).
    failures: list
    # Final r_f^B error of the forward simulation [m, m, rad].
    final_error: np.ndarray
    # Largest joint-limit violation over a 1 ms grid, per kind, in limit units (<= 0 ok).
    joint_limit_margin: dict
    # True when the simulator's sticking phases really stuck.
    sticking_held: bool


@dataclasses.dataclass
class DynamicRegraspPlan:
    """A planned three-phase (stick, slide, stick) pinch regrasp, or a failure with reason."""

    success: bool
    reason: str
    # Initial and goal relative pose r_f^B = [x, y, theta] [m, m, rad].
    r_init: np.ndarray
    r_goal: np.ndarray
    # Phase durations [T1, T2, T3] [s] (zeros for a failed plan).
    phase_times: np.ndarray
    # Trajectories (None for a failed plan): object CM pose q_o(t) and finger contact
    # frame pose q_f(t) in the world W (3-vectors [x, y, theta]), relative pose
    # r_f^B(t), and WAM joints (1, 4, 6) positions.
    q_object: PiecewisePolynomial | None
    q_hand: PiecewisePolynomial | None
    r_f_B: PiecewisePolynomial | None
    joint_q: PiecewisePolynomial | None
    # Parameters the plan was made with.
    params: PinchGraspParams
    limits: ArmLimits
    # Solver details.
    solver: str = ""
    solver_status: str = ""
    solve_time: float = 0.0
    # Constraint name -> largest violation at the solution (<= 0 satisfied).
    constraint_residuals: dict = dataclasses.field(default_factory=dict)
    # The 15 design variables [T1, T2, T3, q_o(0), q_o(T1), qdot_o(T1), q_o(T_total)].
    decision_variables: np.ndarray | None = None
    # Peak offset of the planned sliding path from the straight line, body axes [m]
    # (PlannerConfig.slide_bulge; zeros for the thesis' straight path).
    slide_bulge: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(2))
    # Time warp of the sliding path's progress (PlannerConfig.slide_warp; 0: the thesis'
    # cubic).
    slide_warp: float = 0.0
    validation: PlanValidation | None = None
    # Planner effort: constraint evaluations (all solves), starts tried, and wall seconds
    # per stage (guess_scoring, solve_start<k>, robust_solve, validation, refine).
    evaluations: int = 0
    starts_tried: int = 0
    stage_times: dict = dataclasses.field(default_factory=dict)

    @property
    def total_time(self) -> float:
        return float(np.sum(self.phase_times))

    @property
    def sliding_interval(self) -> tuple[float, float]:
        """Planned sliding phase [T1, T1 + T2] on the plan's clock [s]."""
        t1, t2, _ = self.phase_times
        return float(t1), float(t1 + t2)

    def sample_times(self) -> np.ndarray:
        """The common knot times of all trajectories."""
        if self.q_object is None:
            return np.zeros(0)
        return np.asarray(self.q_object.get_segment_times())

    def require_success(self) -> None:
        """Raise ``ValueError`` with the reason when the plan failed."""
        if not self.success:
            raise ValueError(f"plan.success = False ({self.reason}); nothing to execute")

    def save(self, path: str | Path) -> Path:
        """Write the plan to ``path`` (.npz); written whole or not at all."""
        self.require_success()
        path = Path(path)
        t = self.sample_times()
        arrays = {"t": t, "phase_times": np.asarray(self.phase_times, float)}
        for key in ("q_object", "q_hand", "r_f_B", "joint_q"):
            traj = getattr(self, key)
            arrays[key] = np.array([traj.value(ti).ravel() for ti in t])
            d = traj.derivative(1)
            arrays[key + "_dot"] = np.array([d.value(ti).ravel() for ti in t])
        arrays["r_init"] = np.asarray(self.r_init, float)
        arrays["r_goal"] = np.asarray(self.r_goal, float)
        arrays["params_yaml"] = np.array(dump_params(self.params))
        arrays["limits_yaml"] = np.array(dump_params(self.limits))
        arrays["solver"] = np.array(self.solver)
        arrays["solver_status"] = np.array(self.solver_status)
        arrays["solve_time"] = np.array(self.solve_time)
        if self.decision_variables is not None:
            arrays["decision_variables"] = np.asarray(self.decision_variables, float)
        arrays["slide_bulge"] = np.asarray(self.slide_bulge, float)
        arrays["slide_warp"] = np.array(float(self.slide_warp))
        with atomic_path(path, suffix=".npz") as tmp:  # np.savez appends .npz otherwise
            np.savez(tmp, **arrays)
        return path


# Longest plan accepted on load [s] and most knots (the planner's plans are ~2-3 s with
# ~1200 knots at 2 ms).
MAX_PLAN_DURATION = 60.0
MAX_PLAN_KNOTS = 1_000_000


def load_plan(path: str | Path) -> DynamicRegraspPlan:
    """Read a plan written by :meth:`DynamicRegraspPlan.save`, validated: every array
    finite and of the right shape, times strictly increasing, phase times positive and
    summing to the plan's duration, ``r_init`` / ``r_goal`` equal to r_f^B at the ends.
    Every error is a ``ValueError`` naming the file."""
    import zipfile
    import zlib

    path = Path(path)
    if path.is_dir():
        raise ValueError(f"plan file {path} is a folder, not a .npz file")
    if not path.is_file():
        raise ValueError(f"plan file {path} does not exist")
    damaged = (zipfile.BadZipFile, EOFError, OSError, UnicodeDecodeError, zlib.error)
    try:
        data = np.load(path, allow_pickle=False)
    except (*damaged, ValueError) as err:  # ValueError: not a zip (numpy tries pickle)
        raise ValueError(f"plan file {path} is not a readable .npz plan "
                         f"({type(err).__name__})") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise ValueError(f"plan file {path} holds one array, not a .npz plan")
    try:
        with data:
            return _load_plan(path, data)
    except damaged as err:  # a damaged member, found when it is read
        raise ValueError(f"plan file {path} is not a readable .npz plan "
                         f"({type(err).__name__}: {err})") from None
    except RuntimeError as err:  # the parameters' YAML (pydrake)
        raise ValueError(f"plan file {path}: {err}") from None


def _array(path: Path, data, key: str, shape: tuple) -> np.ndarray:
    try:
        values = np.asarray(data[key], dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"plan file {path}: '{key}' is not numeric") from None
    ok = values.ndim == len(shape) and all(w is None or w == g
                                          for w, g in zip(shape, values.shape))
    if not ok:
        want = "(" + ", ".join("N" if w is None else str(w) for w in shape) + ")"
        raise ValueError(f"plan file {path}: '{key}' has shape {values.shape}, expected {want}")
    if not np.all(np.isfinite(values)):
        raise ValueError(f"plan file {path}: '{key}' breaks 'all entries finite' (NaN or inf)")
    return values


def _load_plan(path: Path, data) -> DynamicRegraspPlan:
    required = ("t", "q_object", "q_hand", "r_f_B", "joint_q", "phase_times", "params_yaml")
    missing = [k for k in required if k not in data.files]
    if missing:
        raise ValueError(f"plan file {path} lacks keys {missing}; required: {list(required)}")
    t = _array(path, data, "t", (None,))
    if not 2 <= t.size <= MAX_PLAN_KNOTS:
        raise ValueError(f"plan file {path}: 't' has {t.size} knots, breaks '2 <= knots <= "
                         f"{MAX_PLAN_KNOTS}'")
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0)) + 1
        raise ValueError(f"plan file {path}: 't' breaks 'strictly increasing' at knot {k} "
                         f"(t = {t[k - 1]!r} then {t[k]!r})")
    duration = float(t[-1] - t[0])
    if duration > MAX_PLAN_DURATION:
        raise ValueError(f"plan file {path}: duration {duration:g} s breaks '<= "
                         f"{MAX_PLAN_DURATION:g} s'")
    n = t.size
    phase_times = _array(path, data, "phase_times", (3,))
    if np.any(phase_times <= 0) or abs(float(np.sum(phase_times)) - duration) > 1e-6 * max(
            1.0, duration):
        raise ValueError(
            f"plan file {path}: phase_times = {phase_times.tolist()} breaks 'T1, T2, T3 > 0 "
            f"summing to the plan's duration {duration:g} s'")
    trajectories = {}
    for key in ("q_object", "q_hand", "r_f_B", "joint_q"):
        values = _array(path, data, key, (n, 3))
        dot_key = key + "_dot"
        if dot_key in data.files:
            trajectories[key] = hermite(t, values, _array(path, data, dot_key, (n, 3)))
        else:  # files from other tools: shape-preserving cubic through the samples
            trajectories[key] = PiecewisePolynomial.CubicShapePreserving(t, values.T)
    params = load_params(PinchGraspParams, data=str(data["params_yaml"]))
    limits = (
        load_params(ArmLimits, data=str(data["limits_yaml"]))
        if "limits_yaml" in data.files
        else ArmLimits()
    )
    r_f = trajectories["r_f_B"]
    ends = {"r_init": r_f.value(t[0]).ravel(), "r_goal": r_f.value(t[-1]).ravel()}
    poses = {}
    for key, end in ends.items():
        if key not in data.files:
            poses[key] = end
            continue
        pose = _array(path, data, key, (3,))
        gap = np.abs(pose - end)
        # Tolerances: the saved knots are the spline's own values (exact round trip);
        # 1 um and 1e-6 rad allow files written by other tools with float32 rounding.
        if gap[0] > 1e-6 or gap[1] > 1e-6 or gap[2] > 1e-6:
            where = "first" if key == "r_init" else "last"
            raise ValueError(f"plan file {path}: {key} = {pose.tolist()} breaks '= r_f_B at "
                             f"the {where} knot = {end.tolist()}'")
        poses[key] = pose
    return DynamicRegraspPlan(
        success=True,
        reason="loaded from " + str(path),
        r_init=poses["r_init"],
        r_goal=poses["r_goal"],
        phase_times=phase_times,
        params=params,
        limits=limits,
        solver=str(data["solver"]) if "solver" in data.files else "",
        solver_status=str(data["solver_status"]) if "solver_status" in data.files else "",
        solve_time=float(data["solve_time"]) if "solve_time" in data.files else 0.0,
        decision_variables=(
            _array(path, data, "decision_variables", (15,))
            if "decision_variables" in data.files else None
        ),
        slide_bulge=(_array(path, data, "slide_bulge", (2,)) if "slide_bulge" in data.files
                     else np.zeros(2)),
        slide_warp=(float(_array(path, data, "slide_warp", ())) if "slide_warp" in data.files
                    else 0.0),
        **trajectories,
    )


def slide_lead(plan) -> float | None:
    """lambda when the plan's bulge is lambda (r_goal - r_init)_xy (a lead), else None."""
    bulge = np.asarray(plan.slide_bulge, float)
    d = (np.asarray(plan.r_goal, float) - np.asarray(plan.r_init, float))[:2]
    if not np.any(bulge) or float(d @ d) == 0.0:
        return None
    lam = float(bulge @ d / (d @ d))
    return lam if np.allclose(bulge, lam * d, rtol=0, atol=1e-9) else None


def joint_limit_margins(joint_q: PiecewisePolynomial, limits: ArmLimits, times) -> dict:
    """Signed position/velocity/acceleration limit margins (>= 0 satisfied) of a joint
    trajectory sampled at ``times``: per kind an (N, 6) array, columns
    [q - low (joints 1, 4, 6), high - q (joints 1, 4, 6)] (the layout of
    :meth:`planning.pinch.arm3r.Arm3R.limit_margins`)."""
    times = np.asarray(times, float)
    kinds = (
        ("joint_position", joint_q, limits.position_min, limits.position_max),
        ("joint_velocity", joint_q.derivative(1), limits.velocity_min, limits.velocity_max),
        ("joint_acceleration", joint_q.derivative(2), limits.acceleration_min,
         limits.acceleration_max),
    )
    out = {}
    for kind, trajectory, low, high in kinds:
        values = trajectory.vector_values(times).T.reshape(-1, 3)
        out[kind] = np.concatenate([values - np.asarray(low), np.asarray(high) - values], 1)
    return out


_UNITS = {"joint_position": "rad", "joint_velocity": "rad/s", "joint_acceleration": "rad/s^2"}


def joint_check_times(joint_q: PiecewisePolynomial, dt: float = 1e-3) -> np.ndarray:
    """Where a joint trajectory's limits are checked: every ``dt``, at every knot and just
    before it. A cubic Hermite's acceleration is linear within each segment, so its
    extremes are at the segment ends, and the end of one segment (the left limit at the
    next knot) is a different value from the knot's own (the next segment's start)."""
    t0, t1 = joint_q.start_time(), joint_q.end_time()
    knots = np.asarray(joint_q.get_segment_times(), float)
    left = knots[1:] - 1e-9 * max(1.0, abs(t1))
    times = np.union1d(np.union1d(np.arange(t0, t1, dt), knots), left)
    return times[(times >= t0) & (times <= t1)]


def check_joint_limits(plan: DynamicRegraspPlan, limits: ArmLimits, *, dt: float = 1e-3,
                       tolerance: float = 1e-9) -> None:
    """Raise ``ValueError`` when ``plan.joint_q`` breaks a position, velocity or acceleration
    limit at some time (:func:`joint_check_times`: every ``dt``, at every knot and the end
    of every segment); names joint, time, limit.
    """
    traj = plan.joint_q
    times = joint_check_times(traj, dt)
    bounds = {"joint_position": (limits.position_min, limits.position_max),
              "joint_velocity": (limits.velocity_min, limits.velocity_max),
              "joint_acceleration": (limits.acceleration_min, limits.acceleration_max)}
    for kind, margins in joint_limit_margins(traj, limits, times).items():
        low, high = bounds[kind]
        scale = tolerance * np.maximum(1.0, np.maximum(np.abs(low), np.abs(high)))
        worst = margins + np.concatenate([scale, scale])
        if np.min(worst) >= 0:
            continue
        i, column = np.unravel_index(np.argmin(worst), worst.shape)
        row = column % 3
        lo, hi = float(low[row]), float(high[row])
        value = margins[i, row] + lo if column < 3 else hi - margins[i, column]
        name, unit = kind.removeprefix("joint_"), _UNITS[kind]
        joint = PLANAR_JOINT_NAMES[row]
        raise ValueError(
            f"plan.joint_q: WAM joint {joint} {name} = {value:.6g} {unit} at "
            f"t = {times[i]:.4f} s breaks '{lo:g} <= q{joint} {name} <= {hi:g} {unit}' "
            "(the executor refuses the plan before simulating)"
        )
