"""The finger contact position map (FCmap) and the most robust curve, Sec. 5.7.3.1-5.7.3.2.

For the planar system of Sec. 5.7 (Table 5.1's fingers on the extruded object of
``drake_slide.extruded_object``, mu_e = 1, weight 10.1 N) a grasp is fixed by the
contact heights ``(y_f1^B, y_f2^B)``. With both fingers sliding towards the goal their
forces lie on known cone edges, so the hand position is unique (Eq. 5.40), and the
contact forces follow from the springs (Eqs. 5.38, 5.1). A grid point is *feasible*
when both fingers push (positive normal force, assumption 4) and the external contacts
can balance the object, tested by the linear program (5.41)

    min 1^T beta  s.t.  W-hat beta = -w_c - w_g,  beta >= 0.

:class:`ForceBalanceLP` is that LP as one ``MathematicalProgram`` solved by CLP and
re-solved for each grid point with the right-hand side updated in place. (We measured a
single stacked block-diagonal LP over all points too: with pydrake 1.51 it is slower,
~0.1 ms per point against ~0.04 ms, and Drake's CLP interface fails with
``vector::reserve`` beyond ~24,000 rows, so the stacked form cannot take a 100 x 100
grid.) The same-run baseline is scipy's ``linprog`` per point.

The most robust curve xi* (Sec. 5.7.3.2) is, for each y_f1, the y_f2 that maximises the
distance d of the normalised required external wrench to the faces of the wrench cone:
``max_{y2, d} d  s.t.  perp-W-hat w-hat_e(y1, y2) >= d`` solved by SNOPT through
``MathematicalProgram`` from the best grid point, then fitted by a polynomial so that
the path program can differentiate it.
"""

# No ``from __future__ import annotations``: yaml_load_typed needs real field types.

import dataclasses
import time

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.solvers import ClpSolver, MathematicalProgram, SnoptSolver

from drake_slide.checks import as_float_array, check_in_range, check_positive
from drake_slide.extruded_object import ExtrudedObject
from drake_slide.object_mechanics import (
    contact_wrench,
    gravity_wrench,
    wrench_basis,
    wrench_cone_distance,
    wrench_cone_faces,
)
from drake_slide.params import SpringGraspParams

__all__ = [
    "FCMap",
    "ForceBalanceLP",
    "RegraspStatics",
    "RobustCurve",
    "SpringRegraspConfig",
    "check_goal_feasible",
    "compute_fcmap",
    "external_wrench_basis",
    "grasp_feasibility",
    "hand_position",
    "initial_hand_position",
    "linprog_force_balance",
    "most_robust_curve",
    "regrasp_statics",
]


@dataclasses.dataclass
class SpringRegraspConfig:
    """The planar spring-sliding regrasp of Sec. 5.7.3 (defaults: the thesis' example)."""

    # Friction coefficient mu_e between the object and the table [-].
    table_friction: float = 1.0
    # Weight of the object (the thesis' gravity -10.1 N) [N].
    object_weight: float = 10.1
    # Sides n_c of the external friction pyramids (2 in the plane).
    pyramid_sides: int = 2
    # Weight kappa of the peak sliding speed in the path program (5.42) [s].
    kappa: float = 0.5
    # Duration T1 of the sticking phase [s].
    sticking_time: float = 5.0
    # Duration T2 of the sliding phase [s].
    sliding_time: float = 15.0
    # Grid points per axis of the FCmap.
    grid_size: int = 100
    # Contact-height range of the FCmap, both axes [m].
    grid_low: float = 0.02
    grid_high: float = 0.2
    # Start S and goal G contact heights [y_f1^B, y_f2^B] [m].
    start: np.ndarray = dataclasses.field(default_factory=lambda: np.array([0.1684, 0.169]))
    goal: np.ndarray = dataclasses.field(default_factory=lambda: np.array([0.055, 0.035]))
    # Least robustness distance d required along the planned path's pieces 1 and 3 [-].
    min_distance: float = 0.005
    # Least duration of each of the three sliding pieces [s].
    min_piece_time: float = 0.5
    # Constraint samples per piece in the path program.
    path_samples: int = 12
    # Sample step of the planned trajectories and of the forward simulation [s].
    simulation_step: float = 0.01
    # Spring fingers (Table 5.1, "optimal" column).
    fingers: SpringGraspParams = dataclasses.field(default_factory=SpringGraspParams)
    # The extruded object (our definition; see drake_slide.extruded_object).
    extruded_object: ExtrudedObject = dataclasses.field(default_factory=ExtrudedObject)

    def __post_init__(self):
        self.validate()

    def validate(self) -> None:
        """Raise ``ValueError`` naming the first field that is out of range."""
        check_positive("table_friction", self.table_friction)
        check_positive("object_weight", self.object_weight)
        if self.pyramid_sides != 2:
            raise ValueError(f"pyramid_sides = {self.pyramid_sides!r} breaks 'n_c = 2' (planar)")
        for name in ("kappa", "sticking_time", "sliding_time", "min_piece_time",
                     "simulation_step"):
            check_positive(name, getattr(self, name))
        check_positive("min_distance", self.min_distance, allow_zero=True)
        check_in_range("grid_size", self.grid_size, 2, 2000)
        check_in_range("path_samples", self.path_samples, 3, 200)
        if 3 * self.min_piece_time >= self.sliding_time:
            raise ValueError(
                f"min_piece_time = {self.min_piece_time!r} breaks '3 min_piece_time < "
                f"sliding_time = {self.sliding_time}'"
            )
        self.fingers.validate()
        self.extruded_object.validate()
        obj = self.extruded_object
        check_in_range("grid_low", self.grid_low, obj.min_contact_height, obj.side_height)
        check_in_range("grid_high", self.grid_high, self.grid_low, obj.side_height,
                       low_open=True)
        self.start = as_float_array("start", self.start, (2,))
        self.goal = as_float_array("goal", self.goal, (2,))
        for name in ("start", "goal"):
            value = getattr(self, name)
            for i in range(2):
                check_in_range(f"{name}[{i}]", value[i], self.grid_low, self.grid_high)
        for i in range(2):
            if self.goal[i] == self.start[i]:
                raise ValueError(
                    f"goal[{i}] = {self.goal[i]!r} breaks 'goal[{i}] != start[{i}]': every "
                    "finger must slide (the hand position of Eq. 5.40 needs both on cone edges)"
                )

    @property
    def sliding_directions(self) -> np.ndarray:
        """Sign of each finger's sliding along +y of B: sgn(G - S) (Sec. 5.7.3.1)."""
        return np.sign(self.goal - self.start)

    @property
    def grid(self) -> np.ndarray:
        return np.linspace(self.grid_low, self.grid_high, int(self.grid_size))


@dataclasses.dataclass
class RegraspStatics:
    """Statics of one or many grasps (y_f1, y_f2) with both fingers on their cone edges."""

    # Contact points p_fi^B (..., 2 fingers, 2) [m].
    contacts: np.ndarray
    # Inward unit normals (..., 2, 2).
    normals: np.ndarray
    # Cone edges the forces lie on, unit (..., 2, 2).
    edges: np.ndarray
    # Hand position p_h (Eq. 5.40) (..., 2) [m].
    hand: np.ndarray
    # Anchors p_ai = p_h + p_0i^H (Eq. 5.38, R_h = I) (..., 2, 2) [m].
    anchors: np.ndarray
    # Contact forces on the object f_ci (Eq. 5.1) (..., 2, 2) [N].
    forces: np.ndarray
    # Normal forces f_ci . n_i (..., 2) [N].
    normal_forces: np.ndarray
    # Finger wrench w_c and the required external wrench w_e = -w_c - w_g (..., 3).
    finger_wrench: np.ndarray
    required_wrench: np.ndarray
    # Determinant of the 2x2 matrix of Eq. (5.40) (singular: no unique hand position).
    determinant: np.ndarray


def _perp(v):
    """Rotate planar vectors by +90 degrees."""
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def regrasp_statics(y1, y2, *, config: SpringRegraspConfig, directions=None,
                    edge_weight=None) -> RegraspStatics:
    """Hand position (5.40), anchors (5.38), forces (5.1) and wrenches (5.31-5.32).

    ``y1``, ``y2`` broadcast; float or AutoDiffXd arrays. ``directions`` are the fingers'
    sliding signs along +y of B (default sgn(G - S)). ``edge_weight`` scales mu in the
    edge direction n + w mu t (1: cone edge; 0: the normal, used for the initial grasp).
    """
    obj = config.extruded_object
    mu = config.fingers.mu
    dirs = config.sliding_directions if directions is None else np.asarray(directions, float)
    weight = 1.0 if edge_weight is None else float(edge_weight)
    y1, y2 = np.broadcast_arrays(np.asarray(y1), np.asarray(y2))
    contacts, normals, edges, rows, deltas = [], [], [], [], []
    for i, y in ((1, y1), (2, y2)):
        k = config.fingers.stiffnesses[i - 1]
        p0 = config.fingers.rest_points[i - 1]
        p = obj.contact_point(i, y)
        n = obj.normal(i, y)
        t_up = -obj.tangent_down(i, y)
        e = n + (weight * mu * dirs[i - 1]) * t_up
        q = _perp(e)
        row = np.stack([q[..., 0] * k[0, 0] + q[..., 1] * k[1, 0],
                        q[..., 0] * k[0, 1] + q[..., 1] * k[1, 1]], axis=-1)
        rel = p - p0
        contacts.append(p)
        normals.append(n)
        edges.append(e / np.sqrt(e[..., 0] ** 2 + e[..., 1] ** 2)[..., None])
        rows.append(row)
        deltas.append(row[..., 0] * rel[..., 0] + row[..., 1] * rel[..., 1])
    (a, b), (c, d) = (rows[0][..., 0], rows[0][..., 1]), (rows[1][..., 0], rows[1][..., 1])
    det = a * d - b * c
    hand = np.stack([(d * deltas[0] - b * deltas[1]) / det,
                     (-c * deltas[0] + a * deltas[1]) / det], axis=-1)  # Eq. (5.40)
    anchors, forces, normal_forces = [], [], []
    for i in range(2):
        k = config.fingers.stiffnesses[i]
        anchor = hand + config.fingers.rest_points[i]  # Eq. (5.38), R_h = I
        rel = anchor - contacts[i]
        force = np.stack([k[0, 0] * rel[..., 0] + k[0, 1] * rel[..., 1],
                          k[1, 0] * rel[..., 0] + k[1, 1] * rel[..., 1]], axis=-1)  # (5.1)
        anchors.append(anchor)
        forces.append(force)
        normal_forces.append(force[..., 0] * normals[i][..., 0]
                             + force[..., 1] * normals[i][..., 1])
    w_c = contact_wrench(point=contacts[0], force=forces[0]) + contact_wrench(
        point=contacts[1], force=forces[1])
    w_g = gravity_wrench(weight=config.object_weight, center_of_mass=obj.center_of_mass())
    return RegraspStatics(
        contacts=np.stack(contacts, axis=-2), normals=np.stack(normals, axis=-2),
        edges=np.stack(edges, axis=-2), hand=hand, anchors=np.stack(anchors, axis=-2),
        forces=np.stack(forces, axis=-2), normal_forces=np.stack(normal_forces, axis=-1),
        finger_wrench=w_c, required_wrench=-w_c - w_g, determinant=det,
    )


def hand_position(y1, y2, *, config: SpringRegraspConfig, directions=None) -> np.ndarray:
    """Hand position p_h putting both forces on their sliding cone edges, Eq. (5.40)."""
    return regrasp_statics(y1, y2, config=config, directions=directions).hand


def initial_hand_position(heights, *, config: SpringRegraspConfig) -> np.ndarray:
    """Hand position of the initial sticking grasp at ``heights`` (our definition).

    The hand sits a distance delta behind the sliding hand position of Eq. (5.40), along
    y against the sliding direction (above it, for fingers sliding down), with delta the
    mean of the two fingers' shifts that put their forces on the cone axes (f_t = 0; each
    is closed form since f_t is affine in the shift). Both forces are then near the
    centres of their cones, and the sticking phase's straight hand path loads them onto
    the sliding edges, as in Fig. 5.1. (Forces exactly along both normals would need
    Eq. (5.40) with the normals, singular on the nearly vertical sides.) Raises
    ``ValueError`` when a force is not strictly inside its cone there.
    """
    h = as_float_array("heights", heights, (2,))
    dirs = config.sliding_directions
    if dirs[0] != dirs[1]:
        raise ValueError(
            f"sliding directions = {dirs} break 'both fingers slide the same way in y' "
            "(needed for the initial grasp's vertical offset)"
        )
    statics = regrasp_statics(h[0], h[1], config=config)
    shift_dir = np.array([0.0, -dirs[0]])
    obj = config.extruded_object
    shifts = []
    for i in range(2):
        t = obj.tangent_down(i + 1, h[i])
        f_t = statics.forces[i] @ t
        rate = (config.fingers.stiffnesses[i] @ shift_dir) @ t
        shifts.append(-f_t / rate)
    hand = statics.hand + float(np.mean(shifts)) * shift_dir
    for i in range(2):
        anchor = hand + config.fingers.rest_points[i]
        force = config.fingers.stiffnesses[i] @ (anchor - statics.contacts[i])
        n = statics.normals[i]
        f_n = float(force @ n)
        f_t = float(np.linalg.norm(force - f_n * n))
        if not (f_n > 0 and f_t < config.fingers.mu * f_n):
            raise ValueError(
                f"heights = {h} break 'initial grasp strictly inside both cones': finger "
                f"{i + 1} has f_N = {f_n:.3g} N, |f_t| = {f_t:.3g} N (mu = {config.fingers.mu})"
            )
    return hand


class ForceBalanceLP:
    """The force-balance LP (5.41) as one MathematicalProgram, re-solved with new rhs."""

    def __init__(self, basis):
        self.basis = as_float_array("basis", basis)
        rows, cols = self.basis.shape
        self.prog = MathematicalProgram()
        self.beta = self.prog.NewContinuousVariables(cols, "beta")
        self.balance = self.prog.AddLinearEqualityConstraint(
            self.basis, np.zeros(rows), self.beta)
        self.prog.AddBoundingBoxConstraint(np.zeros(cols), np.full(cols, np.inf), self.beta)
        self.prog.AddLinearCost(np.ones(cols), 0.0, self.beta)
        self.solver = ClpSolver()
        if not self.solver.available():
            raise RuntimeError("CLP is not available in this pydrake build")
        self.solver_name = "CLP (MathematicalProgram)"

    def solve(self, required_wrench) -> tuple[bool, np.ndarray]:
        """Solve (5.41) for one required external wrench; returns (feasible, beta)."""
        w = as_float_array("required_wrench", required_wrench, (self.basis.shape[0],))
        self.balance.evaluator().UpdateCoefficients(self.basis, w)
        result = self.solver.Solve(self.prog)
        if not result.is_success():
            return False, np.full(self.basis.shape[1], np.nan)
        return True, result.GetSolution(self.beta)

    def solve_many(self, required_wrenches) -> tuple[np.ndarray, np.ndarray]:
        """Solve (5.41) for (N, rows) wrenches; returns feasible (N,) and beta (N, cols)."""
        w = np.asarray(required_wrenches, dtype=float)
        feasible = np.zeros(w.shape[0], dtype=bool)
        beta = np.full((w.shape[0], self.basis.shape[1]), np.nan)
        update = self.balance.evaluator().UpdateCoefficients
        solve = self.solver.Solve
        for idx in range(w.shape[0]):
            update(self.basis, w[idx])
            result = solve(self.prog)
            if result.is_success():
                feasible[idx] = True
                beta[idx] = result.GetSolution(self.beta)
        return feasible, beta


def linprog_force_balance(basis, required_wrenches) -> tuple[np.ndarray, np.ndarray]:
    """Baseline: (5.41) per point with scipy.optimize.linprog (HiGHS)."""
    from scipy.optimize import linprog

    w = np.asarray(required_wrenches, dtype=float)
    cols = basis.shape[1]
    feasible = np.zeros(w.shape[0], dtype=bool)
    beta = np.full((w.shape[0], cols), np.nan)
    for idx in range(w.shape[0]):
        res = linprog(np.ones(cols), A_eq=basis, b_eq=w[idx], bounds=(0, None), method="highs")
        if res.status == 0:
            feasible[idx] = True
            beta[idx] = res.x
    return feasible, beta


def external_wrench_basis(config: SpringRegraspConfig) -> np.ndarray:
    """W-hat of the object's table contacts (Eqs. 5.29-5.30)."""
    points, normals = config.extruded_object.external_contacts()
    return wrench_basis(points=points, normals=normals, mu=config.table_friction,
                        n_c=config.pyramid_sides)


@dataclasses.dataclass
class FCMap:
    """Finger contact position map over a grid of (y_f1, y_f2), Fig. 5.10."""

    # Grid of contact heights (both axes) [m]; index [i, j] is (y1 = grid[i], y2 = grid[j]).
    grid: np.ndarray
    # Feasible: both fingers push and the LP (5.41) has a solution (n, n).
    feasible: np.ndarray
    # Both normal forces positive and Eq. (5.40) solvable (n, n).
    pushing: np.ndarray
    # Robustness distance d of w-hat_e to the faces of WC_e (NaN where not pushing).
    distance: np.ndarray
    # LP solution beta (n, n, m n_c) (NaN where infeasible).
    beta: np.ndarray
    # Normal forces (n, n, 2) [N] and hand positions (n, n, 2) [m].
    normal_forces: np.ndarray
    hands: np.ndarray
    # W-hat and the inward unit face normals of WC_e.
    basis: np.ndarray
    face_normals: np.ndarray
    # Number of LPs solved, their wall time, and the whole map's wall time [s].
    lp_solves: int
    lp_time: float
    total_time: float
    solver: str

    @property
    def feasible_fraction(self) -> float:
        return float(np.mean(self.feasible))


def compute_fcmap(config: SpringRegraspConfig, *, solver: str = "clp") -> FCMap:
    """The FCmap of Fig. 5.10: feasibility LP (5.41) at every grid point.

    ``solver`` is "clp" (one MathematicalProgram re-solved per point) or "linprog" (the
    scipy baseline). LPs are solved only where both fingers push; elsewhere the grasp is
    infeasible by assumption 4.
    """
    start = time.perf_counter()
    grid = config.grid
    statics = regrasp_statics(grid[:, None], grid[None, :], config=config)
    pushing = (np.all(statics.normal_forces > 0, axis=-1)
               & (np.abs(statics.determinant) > 1e-12) & np.isfinite(statics.determinant))
    basis = external_wrench_basis(config)
    faces = wrench_cone_faces(basis)
    required = statics.required_wrench
    idx = np.flatnonzero(pushing.ravel())
    flat_required = required.reshape(-1, 3)[idx]
    lp_start = time.perf_counter()
    if solver == "clp":
        lp = ForceBalanceLP(basis)
        ok, beta_pts = lp.solve_many(flat_required)
        solver_name = lp.solver_name
    elif solver == "linprog":
        ok, beta_pts = linprog_force_balance(basis, flat_required)
        solver_name = "scipy.optimize.linprog (HiGHS)"
    else:
        raise ValueError(f"solver = {solver!r} breaks 'solver in (\"clp\", \"linprog\")'")
    lp_time = time.perf_counter() - lp_start
    n = grid.size
    feasible = np.zeros(n * n, dtype=bool)
    feasible[idx] = ok
    beta = np.full((n * n, basis.shape[1]), np.nan)
    beta[idx] = beta_pts
    distance = np.where(pushing, wrench_cone_distance(wrench=required, face_normals=faces),
                        np.nan)
    return FCMap(
        grid=grid, feasible=feasible.reshape(n, n), pushing=pushing, distance=distance,
        beta=beta.reshape(n, n, -1), normal_forces=statics.normal_forces, hands=statics.hand,
        basis=basis, face_normals=faces, lp_solves=int(idx.size), lp_time=lp_time,
        total_time=time.perf_counter() - start, solver=solver_name,
    )


def grasp_feasibility(heights, *, config: SpringRegraspConfig) -> tuple[bool, str, float]:
    """Feasibility of one grasp by (5.40)-(5.41): (feasible, reason, distance d)."""
    h = as_float_array("heights", heights, (2,))
    statics = regrasp_statics(h[0], h[1], config=config)
    if not abs(float(statics.determinant)) > 1e-12:
        return False, "Eq. (5.40) is singular: no unique hand position", float("nan")
    forces = statics.normal_forces
    if np.any(forces <= 0):
        i = int(np.argmin(forces))
        return (False, f"finger {i + 1} would pull (normal force {forces[i]:.3g} N <= 0)",
                float("nan"))
    basis = external_wrench_basis(config)
    ok, _ = ForceBalanceLP(basis).solve(statics.required_wrench)
    d = float(wrench_cone_distance(wrench=statics.required_wrench,
                                   face_normals=wrench_cone_faces(basis)))
    if not ok:
        return False, "the table contacts cannot balance the object (LP 5.41 infeasible)", d
    return True, "feasible", d


def check_goal_feasible(config: SpringRegraspConfig) -> float:
    """Refuse (ValueError) a start or goal outside the FCmap's feasible region; return d(G).

    This is the planning algorithm's first step (Sec. 5.7.3.2).
    """
    for name, value in (("start", config.start), ("goal", config.goal)):
        ok, reason, d = grasp_feasibility(value, config=config)
        if not ok:
            raise ValueError(
                f"{name} = {value} breaks 'inside the FCmap's feasible region': {reason}; "
                "the regrasp cannot be achieved with the current external contacts"
            )
    return grasp_feasibility(config.goal, config=config)[2]


@dataclasses.dataclass
class RobustCurve:
    """The most robust curve xi* of Sec. 5.7.3.2 and its polynomial fit y2 = q(y1)."""

    # Points (y1, y2*) where a feasible y2 exists, and their distances d* (K,).
    y1: np.ndarray
    y2: np.ndarray
    distance: np.ndarray
    # Polynomial coefficients of q (numpy.polyval order, highest power first).
    coefficients: np.ndarray
    # Largest |y2* - q(y1)| of the fit [m].
    fit_error: float
    # Wall time and SNOPT solves.
    solve_time: float
    solves: int

    @property
    def domain(self) -> tuple[float, float]:
        return float(self.y1[0]), float(self.y1[-1])

    def value(self, u):
        """q(u): y2 on xi* for y1 = u (float or AutoDiffXd)."""
        return _polyval(self.coefficients, u)

    def slope(self, u):
        """dq/du."""
        return _polyval(np.polyder(self.coefficients), u)


def _polyval(coefficients, u):
    """Horner evaluation that accepts AutoDiffXd arrays (numpy.polyval does not)."""
    out = 0.0 * u + coefficients[0]
    for c in coefficients[1:]:
        out = out * u + c
    return out


def _distance_constraints(config, faces, y1):
    def constraint(z):
        statics = regrasp_statics(np.array([y1]), z[0:1], config=config)
        w = statics.required_wrench[0]
        norm = np.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
        margins = faces @ (w / norm) - z[1]
        return np.concatenate([margins, statics.normal_forces[0]])

    return constraint


def most_robust_curve(config: SpringRegraspConfig, fcmap: FCMap, *,
                      degree: int = 5) -> RobustCurve:
    """xi*: for each y_f1 of the grid, the y_f2 maximising d (the max-d program).

    Each program ``max d s.t. perp-W-hat w-hat_e(y1, y2) >= d, f_N > 0`` starts from the
    grid point of largest d and is solved by SNOPT.
    """
    start = time.perf_counter()
    grid = fcmap.grid
    faces = fcmap.face_normals
    solver = SnoptSolver()
    ys1, ys2, ds = [], [], []
    solves = 0
    for i, y1 in enumerate(grid):
        column = np.where(fcmap.feasible[i], fcmap.distance[i], -np.inf)
        j = int(np.argmax(column))
        if not np.isfinite(column[j]) or column[j] <= 0:
            continue
        prog = MathematicalProgram()
        z = prog.NewContinuousVariables(2, "z")
        prog.AddBoundingBoxConstraint([grid[0], 0.0], [grid[-1], 1.0], z)
        prog.AddConstraint(_distance_constraints(config, faces, float(y1)),
                           np.zeros(faces.shape[0] + 2), np.full(faces.shape[0] + 2, np.inf),
                           z, description="face_distance_and_pushing")
        prog.AddLinearCost(np.array([0.0, -1.0]), 0.0, z)
        prog.SetInitialGuess(z, [grid[j], column[j]])
        result = solver.Solve(prog)
        solves += 1
        y2, d = result.GetSolution(z)
        if not result.is_success() or d < column[j] - 1e-9:
            y2, d = grid[j], column[j]
        ys1.append(float(y1))
        ys2.append(float(y2))
        ds.append(float(d))
    # Keep the points whose optimum is inside the grid range (at a bound the curve is
    # clipped by the grid, not by robustness).
    margin = 1e-6
    keep = [idx for idx, v in enumerate(ys2) if grid[0] + margin < v < grid[-1] - margin]
    ys1 = [ys1[idx] for idx in keep]
    ys2 = [ys2[idx] for idx in keep]
    ds = [ds[idx] for idx in keep]
    if len(ys1) < degree + 2:
        raise ValueError(
            f"the FCmap has {len(ys1)} columns with a feasible point, breaks '>= {degree + 2}' "
            "needed to fit the most robust curve"
        )
    y1a, y2a = np.array(ys1), np.array(ys2)
    coefficients = np.polyfit(y1a, y2a, degree)
    fit_error = float(np.max(np.abs(np.polyval(coefficients, y1a) - y2a)))
    return RobustCurve(
        y1=y1a, y2=y2a, distance=np.array(ds), coefficients=coefficients,
        fit_error=fit_error, solve_time=time.perf_counter() - start, solves=solves,
    )


def autodiff_values(x) -> np.ndarray:
    """Float values of an AutoDiffXd (or float) array."""
    arr = np.asarray(x)
    if arr.dtype != object:
        return arr.astype(float)
    return np.vectorize(lambda v: v.value() if isinstance(v, AutoDiffXd) else float(v),
                        otypes=[float])(arr)
