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
    "joint_limit_margins",
    "load_plan",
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
    validation: PlanValidation | None = None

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
        with atomic_path(path, suffix=".npz") as tmp:  # np.savez appends .npz otherwise
            np.savez(tmp, **arrays)
        return path


def load_plan(path: str | Path) -> DynamicRegraspPlan:
    """Read a plan written by :meth:`DynamicRegraspPlan.save`."""
    path = Path(path)
    required = ("t", "q_object", "q_hand", "r_f_B", "joint_q", "phase_times", "params_yaml")
    with np.load(path, allow_pickle=False) as data:
        missing = [k for k in required if k not in data.files]
        if missing:
            raise ValueError(f"plan file {path} lacks keys {missing}; required: {list(required)}")
        t = data["t"]
        trajectories = {}
        for key in ("q_object", "q_hand", "r_f_B", "joint_q"):
            dot_key = key + "_dot"
            if dot_key in data.files:
                trajectories[key] = hermite(t, data[key], data[dot_key])
            else:  # files from other tools: shape-preserving cubic through the samples
                trajectories[key] = PiecewisePolynomial.CubicShapePreserving(t, data[key].T)
        params = load_params(PinchGraspParams, data=str(data["params_yaml"]))
        limits = (
            load_params(ArmLimits, data=str(data["limits_yaml"]))
            if "limits_yaml" in data.files
            else ArmLimits()
        )
        r_f = trajectories["r_f_B"]
        return DynamicRegraspPlan(
            success=True,
            reason="loaded from " + str(path),
            r_init=data["r_init"] if "r_init" in data.files else r_f.value(t[0]).ravel(),
            r_goal=data["r_goal"] if "r_goal" in data.files else r_f.value(t[-1]).ravel(),
            phase_times=data["phase_times"],
            params=params,
            limits=limits,
            solver=str(data["solver"]) if "solver" in data.files else "",
            solver_status=str(data["solver_status"]) if "solver_status" in data.files else "",
            solve_time=float(data["solve_time"]) if "solve_time" in data.files else 0.0,
            decision_variables=(
                data["decision_variables"] if "decision_variables" in data.files else None
            ),
            **trajectories,
        )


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
        values = np.array([trajectory.value(t)[:, 0] for t in times]).reshape(-1, 3)
        out[kind] = np.concatenate([values - np.asarray(low), np.asarray(high) - values], 1)
    return out


_UNITS = {"joint_position": "rad", "joint_velocity": "rad/s", "joint_acceleration": "rad/s^2"}


def check_joint_limits(plan: DynamicRegraspPlan, limits: ArmLimits, *, dt: float = 1e-3,
                       tolerance: float = 1e-9) -> None:
    """Raise ``ValueError`` when ``plan.joint_q`` breaks a position, velocity or acceleration
    limit at some time (sampled every ``dt`` and at every knot); names joint, time, limit.
    """
    traj = plan.joint_q
    t0, t1 = traj.start_time(), traj.end_time()
    times = np.union1d(np.arange(t0, t1, dt), np.asarray(traj.get_segment_times()))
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
