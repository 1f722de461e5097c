"""Parameter identification from fingertip trajectories, Sec. 5.7.2 (Table 5.1).

Fit the finger friction mu, the diagonal stiffnesses K_1^H, K_2^H and the rest points
p_01^H, p_02^H so that fingertips forward-simulated with the contact mechanics of Sec.
5.3 (``drake_slide.spring_simulation``) from the measured hand motion match the
measured fingertips, minimising the summed absolute error, starting from Table 5.1's
initial guess.

Trajectory file (CSV, one header line, '#' comment lines allowed anywhere before it):

    # drake_slide fingertip trajectory v1 (units: s, m; object frame B)
    t,hand_x,hand_y,finger1_x,finger1_y,finger2_x,finger2_y
    0.000000,0.0134,0.1135,-0.0460,0.1900,0.0463,0.1900
    ...

``t`` strictly increasing [s]; ``hand_*`` the hand position p_h [m]; ``finger*_*`` the
fingertip positions p_fi^B in the object frame [m]. Extra columns are ignored; missing
columns, non-numbers, NaN/inf and non-increasing time raise ``ValueError`` naming the
column and the row. ``# key: value`` comment lines are kept as metadata.

Program. Decision variables z (9, scaled: theta = theta_0 + D z with D = 0.01 for mu,
10 N/m for stiffness, 1 mm for rest points), 7 after the gauge below. The solver is
``scipy.optimize.least_squares`` with its soft_l1 loss (the library replaced our own
trust-region Gauss-Newton in issue 9: on the synthetic 5000-sample experiment both give
the same estimates to 0.001 sigma and the same standard errors to 4 digits, and scipy's
needs 71 simulations against 226, 44 s against 117 s in the same run); ``method="snopt"``
solves the same cost as one ``MathematicalProgram``. The cost is the pseudo-Huber sum
``sum delta (sqrt(1 + (r/delta)^2) - 1)`` over all 4N coordinate residuals r, a smooth
equivalent of the L1 cost: it differs from ``|r|`` by less than delta per residual and
its minimiser tends to the L1 minimiser as delta -> 0;
we use delta = 0.1 mm, a fifth of the fingertip noise. (An exact L1 with slack
variables would need 4N = 20,000 slacks whose dense AutoDiff gradients pydrake's Python
constraints cannot carry.) Gradients: forward finite differences of the simulation,
all 10 parameter sets in one batched simulation.

Gauge. With the object stationary the fingertip kinematics do not depend on the
stiffness *scale*: scaling K_i by c scales f_i, a and the numerator of lambda (5.22) by
c, c and c^2 and its denominator by c^3, so lambda f_t is unchanged. Kinematic data
identify only each finger's stiffness *ratio* K_x/K_y (with mu and the rest points); the
scale needs a force measurement. We fix it by the linear constraint
``K_ix + K_iy = (initial guess's K_ix + K_iy)`` (the commanded 250 N/m) and report it;
:func:`stiffness_scale_sensitivity` measures the (zero) sensitivity.

Uncertainty: the asymptotic covariance of a least-absolute-deviations fit,
``(pi/2) sigma^2 (J^T J)^-1`` with sigma = 1.4826 MAD of the residuals and J the
residual Jacobian in the 7 identifiable parameters (exact for independent Gaussian
noise).

The simulation runs every ``stride``-th sample on a Savitzky-Golay-smoothed hand path
(its velocity is what drives Eq. 5.23; raw mocap noise would be differentiated) and is
interpolated linearly to all samples for the residuals.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.solvers import MathematicalProgram, SnoptSolver, SolverOptions

from drake_slide.atomic import atomic_path
from drake_slide.checks import check_positive
from drake_slide.extruded_object import ExtrudedObject
from drake_slide.params import SpringGraspParams
from drake_slide.spring_simulation import simulate_planar_contacts
from planning.spring.fcmap import SpringRegraspConfig, initial_hand_position

__all__ = [
    "COLUMNS",
    "FingertipTrajectory",
    "IdentificationResult",
    "identify_spring_parameters",
    "make_synthetic_trajectory",
    "read_trajectory_csv",
    "stiffness_scale_sensitivity",
    "truth_from_metadata",
    "write_trajectory_csv",
]

COLUMNS = ("t", "hand_x", "hand_y", "finger1_x", "finger1_y", "finger2_x", "finger2_y")
FORMAT_LINE = "# drake_slide fingertip trajectory v1 (units: s, m; object frame B)"
# Parameter names in the order of the decision variables and their scales D.
PARAMETER_NAMES = ("mu", "K1_x", "K1_y", "K2_x", "K2_y", "p01_x", "p01_y", "p02_x", "p02_y")
PARAMETER_SCALES = np.array([0.01, 10.0, 10.0, 10.0, 10.0, 1e-3, 1e-3, 1e-3, 1e-3])
# The 7 identifiable parameters (K_iy follows from the gauge K_ix + K_iy = const).
REDUCED_NAMES = ("mu", "K1_x", "K2_x", "p01_x", "p01_y", "p02_x", "p02_y")
METHODS = ("least-squares", "snopt")


@dataclasses.dataclass
class FingertipTrajectory:
    """A measured (or synthetic) experiment: hand motion and fingertips in B."""

    # Sample times (N,) [s], strictly increasing.
    t: np.ndarray
    # Hand positions p_h (N, 2) [m].
    hand: np.ndarray
    # Fingertip positions p_fi^B (N, 2 fingers, 2 coordinates) [m].
    fingertips: np.ndarray
    # '# key: value' metadata of the file.
    metadata: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        self.t = np.asarray(self.t, dtype=float)
        self.hand = np.asarray(self.hand, dtype=float)
        self.fingertips = np.asarray(self.fingertips, dtype=float)
        n = self.t.shape[0]
        if self.t.ndim != 1 or self.hand.shape != (n, 2) or self.fingertips.shape != (n, 2, 2):
            raise ValueError(
                f"trajectory arrays have shapes t {self.t.shape}, hand {self.hand.shape}, "
                f"fingertips {self.fingertips.shape}; expected (N,), (N, 2), (N, 2, 2)"
            )

    @property
    def samples(self) -> int:
        return int(self.t.shape[0])

    def as_columns(self) -> np.ndarray:
        return np.column_stack([self.t, self.hand, self.fingertips.reshape(-1, 4)])


def _atomic_write_text(path: Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_trajectory_csv(path, trajectory: FingertipTrajectory) -> Path:
    """Write ``trajectory`` in the CSV format of this module (atomically: temp + rename)."""
    path = Path(path)
    lines = [FORMAT_LINE]
    for key, value in trajectory.metadata.items():
        lines.append(f"# {key}: {json.dumps(value)}")
    lines.append(",".join(COLUMNS))
    data = trajectory.as_columns()
    for row in data:
        lines.append(",".join(f"{v:.9g}" for v in row))
    _atomic_write_text(path, "\n".join(lines) + "\n")
    return path


def read_trajectory_csv(path, *, min_samples: int = 10) -> FingertipTrajectory:
    """Read and validate a trajectory CSV; errors name the column and row."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"trajectory file {path} does not exist")
    metadata: dict = {}
    header = None
    rows: list[tuple[int, list[str]]] = []
    with path.open() as handle:
        for line_number, raw in enumerate(handle, start=1):
            line = raw.strip()
            if not line:
                continue
            if line.startswith("#"):
                if header is None and ":" in line:
                    key, _, value = line[1:].partition(":")
                    try:
                        metadata[key.strip()] = json.loads(value)
                    except json.JSONDecodeError:
                        metadata[key.strip()] = value.strip()
                continue
            cells = [c.strip() for c in line.split(",")]
            if header is None:
                header = cells
                continue
            rows.append((line_number, cells))
    if header is None:
        raise ValueError(f"trajectory file {path} has no header line; expected {list(COLUMNS)}")
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise ValueError(
            f"trajectory file {path} lacks columns {missing}; required columns: {list(COLUMNS)}"
        )
    if len(rows) < min_samples:
        raise ValueError(
            f"trajectory file {path} has {len(rows)} data rows, breaks '>= {min_samples} rows'"
        )
    index = {name: header.index(name) for name in COLUMNS}
    data = np.empty((len(rows), len(COLUMNS)))
    for r, (line_number, cells) in enumerate(rows, start=1):
        if len(cells) != len(header):
            raise ValueError(
                f"trajectory file {path}: row {r} (line {line_number}) has {len(cells)} cells, "
                f"expected {len(header)}"
            )
        for c, name in enumerate(COLUMNS):
            text = cells[index[name]]
            try:
                value = float(text)
            except ValueError:
                raise ValueError(
                    f"trajectory file {path}: column '{name}' row {r} (line {line_number}) = "
                    f"{text!r} is not a number"
                ) from None
            if not math.isfinite(value):
                raise ValueError(
                    f"trajectory file {path}: column '{name}' row {r} (line {line_number}) = "
                    f"{text!r} breaks 'finite number' (NaN or inf)"
                )
            data[r - 1, c] = value
    t = data[:, 0]
    steps = np.diff(t)
    if np.any(steps <= 0):
        r = int(np.argmax(steps <= 0)) + 2
        raise ValueError(
            f"trajectory file {path}: column 't' row {r} (line {rows[r - 1][0]}) = {t[r - 1]!r} "
            f"breaks 't strictly increasing' (row {r - 1} has t = {t[r - 2]!r})"
        )
    return FingertipTrajectory(t=t, hand=data[:, 1:3], fingertips=data[:, 3:7].reshape(-1, 2, 2),
                               metadata=metadata)


def _min_jerk(s):
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def _min_jerk_rate(s):
    return 30 * s**2 - 60 * s**3 + 30 * s**4


def make_synthetic_trajectory(
    *,
    seed: int,
    samples: int = 5000,
    duration: float = 10.0,
    travel: float = 0.15,
    initial_heights=(0.19, 0.19),
    truth: SpringGraspParams | None = None,
    obj: ExtrudedObject | None = None,
    fingertip_noise: float = 5e-4,
    hand_noise: float = 2e-4,
) -> FingertipTrajectory:
    """Synthetic Sec. 5.7.2 experiment: the hand moves ``travel`` in -y over ``duration``.

    The initial grasp has both forces along the contact normals (sticking); the hand
    follows a minimum-jerk profile straight down; the fingertips are simulated with the
    ``truth`` parameters (default Table 5.1's optimal column) and measured with
    independent Gaussian noise (``fingertip_noise``: encoders + mocap, 0.5 mm; hand:
    mocap, 0.2 mm, per coordinate). Seeded: the same seed gives the same file.
    """
    check_positive("duration", duration)
    check_positive("travel", travel)
    if int(samples) < 10:
        raise ValueError(f"samples = {samples!r} breaks 'samples >= 10'")
    truth = SpringGraspParams() if truth is None else truth
    obj = ExtrudedObject() if obj is None else obj
    config = SpringRegraspConfig(fingers=truth, extruded_object=obj)
    heights0 = np.asarray(initial_heights, dtype=float)
    hand0 = initial_hand_position(heights0, config=config)
    t = np.linspace(0.0, duration, int(samples))
    s = t / duration
    hand = hand0 + np.outer(_min_jerk(s), [0.0, -travel])
    hand_velocity = np.outer(_min_jerk_rate(s) / duration, [0.0, -travel])
    sim = simulate_planar_contacts(
        obj=obj, mu=truth.mu, stiffnesses=np.stack(truth.stiffnesses),
        rest_points=np.stack(truth.rest_points), times=t, hand_positions=hand,
        hand_velocities=hand_velocity, initial_heights=heights0, substeps=1,
    )
    if not sim.healthy[0]:
        raise ValueError(
            f"initial_heights = {heights0} with travel = {travel} makes a finger leave its side "
            "or lose contact; choose a shorter travel or higher start"
        )
    rng = np.random.default_rng(seed)
    fingertips = sim.fingertips(obj)[0] + rng.normal(0.0, fingertip_noise, (t.size, 2, 2))
    measured_hand = hand + rng.normal(0.0, hand_noise, hand.shape)
    metadata = {
        "source": "synthetic (planning.spring.identify.make_synthetic_trajectory)",
        "seed": int(seed),
        "truth_mu": float(truth.mu),
        "truth_K1_diag": [float(v) for v in np.diag(truth.stiffness_1)],
        "truth_K2_diag": [float(v) for v in np.diag(truth.stiffness_2)],
        "truth_p01": [float(v) for v in truth.rest_point_1],
        "truth_p02": [float(v) for v in truth.rest_point_2],
        "fingertip_noise_m": float(fingertip_noise),
        "hand_noise_m": float(hand_noise),
    }
    return FingertipTrajectory(t=t, hand=measured_hand, fingertips=fingertips,
                               metadata=metadata)


def truth_from_metadata(metadata: dict) -> SpringGraspParams | None:
    """The true parameters recorded in a synthetic file's metadata, or None."""
    try:
        return SpringGraspParams(
            mu=float(metadata["truth_mu"]),
            stiffness_1=np.diag(np.asarray(metadata["truth_K1_diag"], dtype=float)),
            stiffness_2=np.diag(np.asarray(metadata["truth_K2_diag"], dtype=float)),
            rest_point_1=np.asarray(metadata["truth_p01"], dtype=float),
            rest_point_2=np.asarray(metadata["truth_p02"], dtype=float),
        )
    except (KeyError, TypeError, ValueError):
        return None


def _theta_to_params(theta: np.ndarray) -> SpringGraspParams:
    return SpringGraspParams(
        mu=float(theta[0]), stiffness_1=np.diag(theta[1:3]), stiffness_2=np.diag(theta[3:5]),
        rest_point_1=np.array(theta[5:7]), rest_point_2=np.array(theta[7:9]),
    )


def _params_to_theta(params: SpringGraspParams) -> np.ndarray:
    for i, k in enumerate(params.stiffnesses, start=1):
        if abs(k[0, 1]) > 0 or abs(k[1, 0]) > 0:
            raise ValueError(f"stiffness_{i} = {k} breaks 'diagonal' (Table 5.1 fits diagonals)")
    return np.concatenate([[params.mu], np.diag(params.stiffness_1),
                           np.diag(params.stiffness_2), params.rest_point_1,
                           params.rest_point_2])


class _Model:
    """Batched forward simulation of a trajectory for many parameter vectors theta."""

    def __init__(self, trajectory: FingertipTrajectory, obj: ExtrudedObject, stride: int,
                 smoothing_window: float):
        from scipy.signal import savgol_filter

        self.trajectory = trajectory
        self.obj = obj
        n = trajectory.samples
        t = trajectory.t
        dt = float(np.median(np.diff(t)))
        window = max(5, int(round(smoothing_window / dt)) | 1)
        window = min(window, n - 1 if (n - 1) % 2 else n - 2)
        hand = trajectory.hand
        if window >= 5:
            hand = savgol_filter(hand, window, 3, axis=0, mode="interp")
        idx = np.arange(0, n, int(stride))
        if idx[-1] != n - 1:
            idx = np.append(idx, n - 1)
        self.sim_index = idx
        self.sim_t = t[idx]
        self.sim_hand = hand[idx]
        # Initial contact heights: median measured y while the (smoothed) hand is within
        # 1 mm of its start -- the initial grasp sticks at least that long.
        moved = np.linalg.norm(hand - hand[0], axis=1)
        still = int(np.argmax(moved > 1e-3)) if np.any(moved > 1e-3) else n
        still = max(still, 1)
        self.initial_heights = np.median(trajectory.fingertips[:still, :, 1], axis=0)
        self.initial_samples = still
        self.measured = trajectory.fingertips
        self.evaluations = 0

    def heights(self, thetas: np.ndarray) -> np.ndarray:
        """Simulated heights at all samples (P, N, 2) for parameter rows thetas (P, 9)."""
        thetas = np.atleast_2d(thetas)
        p = thetas.shape[0]
        k = np.zeros((p, 2, 2, 2))
        k[:, 0, 0, 0], k[:, 0, 1, 1] = thetas[:, 1], thetas[:, 2]
        k[:, 1, 0, 0], k[:, 1, 1, 1] = thetas[:, 3], thetas[:, 4]
        rest = thetas[:, 5:9].reshape(p, 2, 2)
        sim = simulate_planar_contacts(
            obj=self.obj, mu=thetas[:, 0], stiffnesses=k, rest_points=rest, times=self.sim_t,
            hand_positions=self.sim_hand, initial_heights=self.initial_heights, validate=False,
        )
        self.evaluations += p
        t = self.trajectory.t
        out = np.empty((p, t.size, 2))
        for q in range(p):
            for i in range(2):
                out[q, :, i] = np.interp(t, self.sim_t, sim.heights[q, :, i])
        return out

    def residuals(self, thetas: np.ndarray) -> np.ndarray:
        """Fingertip residuals simulated - measured (P, 4N) [m]."""
        points, _, _ = self.obj.contact_geometry(self.heights(thetas))
        r = points - self.measured[None]
        return r.reshape(r.shape[0], -1)


def _pseudo_huber(r, delta):
    return delta * (np.sqrt(1.0 + (r / delta) ** 2) - 1.0)


def _pseudo_huber_slope(r, delta):
    return r / np.sqrt(1.0 + (r / delta) ** 2)


@dataclasses.dataclass
class IdentificationResult:
    """Identified parameters, like Table 5.1, with 1-sigma uncertainties."""

    success: bool
    reason: str
    parameters: SpringGraspParams
    initial_guess: SpringGraspParams
    # 1-sigma of each parameter in PARAMETER_NAMES order (K_iy from the gauge).
    std: dict
    # Summed absolute error sum |r| over all 4N coordinates [m], and the mean [m].
    l1_cost: float
    mean_abs_error: float
    # Mean absolute error per finger (x and y together) [m].
    finger_mean_abs_error: np.ndarray
    # Robust residual sigma 1.4826 MAD [m].
    residual_sigma: float
    # Stiffness gauge: K_ix + K_iy fixed at these sums [N/m].
    stiffness_sums: np.ndarray
    samples: int
    simulated_samples: int
    solver: str
    solver_status: str
    solve_time: float
    simulations: int
    # Simulated heights (N, 2) and fingertip points (N, 2, 2) at all samples with the
    # identified parameters [m].
    fitted_heights: np.ndarray | None = None
    fitted_points: np.ndarray | None = None

    def summary(self, truth: SpringGraspParams | None = None) -> dict:
        """JSON-ready summary: values, 1-sigma, and (given ``truth``) the errors in sigma."""
        theta = _params_to_theta(self.parameters)
        out = {
            "success": self.success,
            "reason": self.reason,
            "solver": self.solver,
            "solver_status": self.solver_status,
            "solve_time_s": self.solve_time,
            "samples": self.samples,
            "simulated_samples": self.simulated_samples,
            "simulations": self.simulations,
            "l1_cost_m": self.l1_cost,
            "mean_abs_error_m": self.mean_abs_error,
            "finger_mean_abs_error_m": [float(v) for v in self.finger_mean_abs_error],
            "residual_sigma_m": self.residual_sigma,
            "stiffness_gauge_sums_N_per_m": [float(v) for v in self.stiffness_sums],
            "identified": {n: float(v) for n, v in zip(PARAMETER_NAMES, theta)},
            "std": dict(self.std),
            "initial_guess": {n: float(v) for n, v in
                              zip(PARAMETER_NAMES, _params_to_theta(self.initial_guess))},
        }
        if truth is not None:
            gauge_truth = self.gauge_truth(truth)
            out["truth"] = {n: float(v) for n, v in zip(PARAMETER_NAMES,
                                                         _params_to_theta(truth))}
            out["truth_in_gauge"] = {n: float(v) for n, v in zip(PARAMETER_NAMES, gauge_truth)}
            out["error_in_sigma"] = {
                n: float((theta[j] - gauge_truth[j]) / self.std[n]) if self.std[n] > 0 else None
                for j, n in enumerate(PARAMETER_NAMES)
            }
        return out

    def gauge_truth(self, truth: SpringGraspParams) -> np.ndarray:
        """``truth`` with each stiffness scaled to this fit's gauge K_ix + K_iy = sum_i."""
        theta = _params_to_theta(truth)
        for i, (a, b) in enumerate(((1, 2), (3, 4))):
            factor = self.stiffness_sums[i] / (theta[a] + theta[b])
            theta[a] *= factor
            theta[b] *= factor
        return theta

    def table(self, truth: SpringGraspParams | None = None) -> str:
        """A Table 5.1-style text table (initial guess, identified +- 1 sigma, truth)."""
        theta0 = _params_to_theta(self.initial_guess)
        theta = _params_to_theta(self.parameters)
        truth_theta = None if truth is None else _params_to_theta(truth)
        units = ("-", "N/m", "N/m", "N/m", "N/m", "mm", "mm", "mm", "mm")
        scale = (1, 1, 1, 1, 1, 1e3, 1e3, 1e3, 1e3)
        head = f"{'parameter':<10} {'unit':<5} {'initial guess':>14} {'identified':>22}"
        if truth_theta is not None:
            head += f" {'truth':>10} {'truth, gauge':>13}"
        lines = [head, "-" * len(head)]
        gauge_truth = None if truth is None else self.gauge_truth(truth)
        for j, name in enumerate(PARAMETER_NAMES):
            s = scale[j]
            ident = f"{theta[j] * s:.4f} +- {self.std[name] * s:.4f}"
            line = f"{name:<10} {units[j]:<5} {theta0[j] * s:>14.4f} {ident:>22}"
            if truth_theta is not None:
                line += f" {truth_theta[j] * s:>10.4f} {gauge_truth[j] * s:>13.4f}"
            lines.append(line)
        lines.append(
            f"stiffness scale unobservable from kinematics: gauge K_ix + K_iy = "
            f"{self.stiffness_sums[0]:g}, {self.stiffness_sums[1]:g} N/m"
        )
        return "\n".join(lines)


def identify_spring_parameters(
    trajectory: FingertipTrajectory,
    *,
    obj: ExtrudedObject | None = None,
    initial_guess: SpringGraspParams | None = None,
    method: str = "least-squares",
    stride: int = 10,
    huber_delta: float = 1e-4,
    smoothing_window: float = 0.1,
    fd_step: float = 1e-4,
    max_iterations: int = 50,
) -> IdentificationResult:
    """Fit mu, K1, K2 (diagonal) and p01, p02 to a trajectory (Sec. 5.7.2).

    ``method``: "least-squares" (default): ``scipy.optimize.least_squares`` (trust-region
    reflective, soft_l1 loss = the pseudo-Huber cost) on the 7 identifiable parameters
    with the Jacobian from one batched simulation; or "snopt": the whole problem as one
    MathematicalProgram solved by SNOPT (quasi-Newton on finite-difference gradients;
    same minimiser, but 452 s against 13 s for the 5000-sample experiment on 2 cores).
    ``stride``: simulate every stride-th sample; ``huber_delta``: pseudo-Huber width [m];
    ``smoothing_window``: Savitzky-Golay window for the hand path [s]; ``fd_step``:
    finite-difference step in scaled units.
    """
    check_positive("huber_delta", huber_delta)
    check_positive("fd_step", fd_step)
    if int(stride) < 1:
        raise ValueError(f"stride = {stride!r} breaks 'stride >= 1'")
    if method not in METHODS:
        raise ValueError(f"method = {method!r} breaks 'method in {METHODS}'")
    obj = ExtrudedObject() if obj is None else obj
    guess = SpringGraspParams.initial_guess() if initial_guess is None else initial_guess
    theta0 = _params_to_theta(guess)
    model = _Model(trajectory, obj, int(stride), smoothing_window)
    for i in (1, 2):
        obj.check_contact_height(i, model.initial_heights[i - 1])
    scales = PARAMETER_SCALES
    n_params = theta0.size
    low = np.array([0.05, 10, 10, 10, 10, -0.05, -0.05, -0.05, -0.05])
    high = np.array([1.0, 1000, 1000, 1000, 1000, 0.05, 0.1, 0.05, 0.1])
    z_low, z_high = (low - theta0) / scales, (high - theta0) / scales
    # Gauge: K_ix + K_iy fixed (the stiffness scale is unobservable).
    gauge = np.zeros((2, n_params))
    gauge[0, 1:3] = scales[1:3]
    gauge[1, 3:5] = scales[3:5]
    start = time.perf_counter()
    if method == "least-squares":
        zs, status, success = _least_squares(model, theta0, scales, z_low, z_high,
                                             huber_delta, fd_step, max_iterations)
        solver = "scipy.optimize.least_squares (trust-region reflective, loss soft_l1)"
    else:
        zs, status, success = _snopt(model, theta0, scales, gauge, z_low, z_high, huber_delta,
                                     fd_step, max_iterations)
        solver = "SNOPT (MathematicalProgram)"
    elapsed = time.perf_counter() - start
    theta = theta0 + scales * zs
    params = _theta_to_params(theta)
    r = model.residuals(theta[None])[0]
    sigma = float(1.4826 * np.median(np.abs(r - np.median(r))))
    std = _lad_standard_errors(model, theta, sigma)
    per_finger = np.abs(r.reshape(-1, 2, 2)).mean(axis=(0, 2))
    fitted = model.heights(theta[None])[0]
    reason = "identified" if success else f"stopped: {status}"
    return IdentificationResult(
        success=success, reason=reason, parameters=params, initial_guess=guess, std=std,
        l1_cost=float(np.abs(r).sum()), mean_abs_error=float(np.abs(r).mean()),
        finger_mean_abs_error=per_finger, residual_sigma=sigma,
        stiffness_sums=np.array([theta0[1] + theta0[2], theta0[3] + theta0[4]]),
        samples=trajectory.samples, simulated_samples=int(model.sim_t.size),
        solver=solver, solver_status=status, solve_time=elapsed,
        simulations=model.evaluations, fitted_heights=fitted,
        fitted_points=obj.contact_geometry(fitted)[0],
    )


def _least_squares(model, theta0, scales, z_low, z_high, delta, fd_step, max_iterations):
    """``scipy.optimize.least_squares`` with the soft_l1 loss (the pseudo-Huber cost with
    width ``delta``) on the 7 identifiable parameters (the gauge eliminates K_iy), within
    the parameter box; the Jacobian by forward differences in one batched simulation."""
    from scipy.optimize import least_squares

    reduced = [0, 1, 3, 5, 6, 7, 8]  # mu, K1_x, K2_x, p01, p02 (scaled units z)
    n = theta0.size

    def full(x):
        z = np.zeros(n)
        z[reduced] = x
        z[2], z[4] = -x[1], -x[2]  # K_ix + K_iy fixed: the gauge
        return z

    # Box on the reduced variables: K_iy = sum - K_ix must stay in its own box too.
    low = z_low[reduced].copy()
    high = z_high[reduced].copy()
    low[1:3] = np.maximum(low[1:3], -z_high[[2, 4]])
    high[1:3] = np.minimum(high[1:3], -z_low[[2, 4]])

    def residuals(x):
        return model.residuals((theta0 + scales * full(x))[None])[0]

    def jacobian(x):
        xs = np.vstack([x, x + fd_step * np.eye(x.size)])
        rs = model.residuals(theta0 + scales * np.array([full(v) for v in xs]))
        return ((rs[1:] - rs[0]) / fd_step).T

    result = least_squares(residuals, np.zeros(len(reduced)), jac=jacobian,
                           bounds=(low, high), loss="soft_l1", f_scale=delta,
                           x_scale=1.0, max_nfev=4 * int(max_iterations))
    return full(result.x), result.message, bool(result.status > 0)


def _snopt(model, theta0, scales, gauge, z_low, z_high, delta, fd_step, max_iterations):
    """The whole fit as one MathematicalProgram solved by SNOPT (FD gradients)."""
    n_params = theta0.size
    cache: dict = {}

    def cost_and_gradient(zv: np.ndarray) -> tuple[float, np.ndarray]:
        key = zv.tobytes()
        if key in cache:
            return cache[key]
        thetas = theta0 + scales * np.vstack([zv, zv + fd_step * np.eye(n_params)])
        c = _pseudo_huber(model.residuals(thetas), delta).sum(axis=1)
        cache.clear()
        cache[key] = (float(c[0]), (c[1:] - c[0]) / fd_step)
        return cache[key]

    def cost(z):
        if z.dtype == object:
            zv = np.array([v.value() for v in z])
            value, grad = cost_and_gradient(zv)
            derivs = np.array([v.derivatives() for v in z])
            return AutoDiffXd(value, grad @ derivs)
        return cost_and_gradient(np.asarray(z, dtype=float))[0]

    prog = MathematicalProgram()
    z = prog.NewContinuousVariables(n_params, "z")
    prog.AddBoundingBoxConstraint(z_low, z_high, z)
    prog.AddLinearEqualityConstraint(gauge, np.zeros(2), z)
    prog.AddCost(cost, z)
    prog.SetInitialGuess(z, np.zeros(n_params))
    solver = SnoptSolver()
    options = SolverOptions()
    options.SetOption(solver.solver_id(), "Major iterations limit", 4 * int(max_iterations))
    options.SetOption(solver.solver_id(), "Major optimality tolerance", 1e-5)
    result = solver.Solve(prog, None, options)
    return result.GetSolution(z), str(result.get_solution_result()), bool(result.is_success())


def _reduced_to_full(theta: np.ndarray, phi: np.ndarray, sums: np.ndarray) -> np.ndarray:
    out = theta.copy()
    out[0], out[1], out[3] = phi[0], phi[1], phi[2]
    out[2], out[4] = sums[0] - phi[1], sums[1] - phi[2]
    out[5:9] = phi[3:7]
    return out


def _lad_standard_errors(model: _Model, theta: np.ndarray, sigma: float) -> dict:
    """1-sigma from (pi/2) sigma^2 (J^T J)^-1, J in the 7 identifiable parameters."""
    sums = np.array([theta[1] + theta[2], theta[3] + theta[4]])
    phi = np.array([theta[0], theta[1], theta[3], *theta[5:9]])
    steps = np.array([1e-4, 0.1, 0.1, 1e-5, 1e-5, 1e-5, 1e-5])
    rows = []
    for j in range(phi.size):
        for sign in (1.0, -1.0):
            p = phi.copy()
            p[j] += sign * steps[j]
            rows.append(_reduced_to_full(theta, p, sums))
    r = model.residuals(np.array(rows))
    jac = ((r[0::2] - r[1::2]) / (2 * steps[:, None])).T
    cov = (math.pi / 2) * sigma**2 * np.linalg.pinv(jac.T @ jac)
    std_phi = np.sqrt(np.maximum(np.diag(cov), 0.0))
    std = {
        "mu": std_phi[0], "K1_x": std_phi[1], "K1_y": std_phi[1], "K2_x": std_phi[2],
        "K2_y": std_phi[2], "p01_x": std_phi[3], "p01_y": std_phi[4], "p02_x": std_phi[5],
        "p02_y": std_phi[6],
    }
    return {k: float(v) for k, v in std.items()}


def stiffness_scale_sensitivity(trajectory: FingertipTrajectory, *,
                                params: SpringGraspParams | None = None,
                                obj: ExtrudedObject | None = None, factor: float = 1.2,
                                stride: int = 10) -> float:
    """Largest fingertip change [m] when both stiffnesses are scaled by ``factor``.

    Zero up to round-off: the stationary-object kinematics are scale-free in K.
    """
    params = SpringGraspParams() if params is None else params
    obj = ExtrudedObject() if obj is None else obj
    model = _Model(trajectory, obj, stride, 0.1)
    theta = _params_to_theta(params)
    scaled = theta.copy()
    scaled[1:5] *= factor
    heights = model.heights(np.vstack([theta, scaled]))
    return float(np.max(np.abs(heights[0] - heights[1])))
