"""Robust spring-sliding regrasp plan (Sec. 5.7.3.2) and its quasistatic simulation (Fig. 5.11).

Planning algorithm (the thesis' steps):

1. Refuse a start or goal outside the FCmap's feasible region (LP 5.41).
2. Sticking phase, 0 <= t <= T1: a cubic hand path with zero end velocities from the
   initial grasp (forces along the normals, ``planning.spring.fcmap.initial_hand_position``)
   to the hand position of Eq. (5.40) at S, where both forces reach their sliding edges.
3. Sliding phase, 0 <= t2 <= T2: the contact path xi(t2) = (y_f1, y_f2) in three pieces,
   a cubic S -> S' (zero start velocity), constant speed v2 = L2 / T22 along the most
   robust curve xi* from S' to G', and a cubic G' -> G (zero end velocity), chosen by the
   nonlinear program (5.42)

       max_{S', G', T21, T22}  L2 - kappa V_max
       s.t. sgn(xi_dot) = sgn(G - S),  T21 + T22 <= T2,

   with V_max = sum_j max_t |xi_dot_j| written in epigraph form (two extra variables).
   S' and G' are parametrised by their y_f1 on xi* (y_f2 = q(y_f1), the polynomial fit
   of ``planning.spring.fcmap.most_robust_curve``); L2 is a 16-point Gauss-Legendre integral.
   Our additions, stated as constraints: pieces 1 and 3 stay in the feasible region with
   robustness d >= ``min_distance`` at sampled times, and every piece lasts at least
   ``min_piece_time``. Solved by SNOPT through ``MathematicalProgram`` (AutoDiff
   gradients of the mechanics).
4. Hand and anchor trajectories: p_h(t) = Eq. (5.40) at xi(t), p_ai = p_h + p_0i^H
   (Eq. 5.38), sampled every ``simulation_step`` and stored as cubic Hermite
   ``PiecewisePolynomial`` (velocities by the chain rule through (5.40)).

:func:`simulate_spring_plan` integrates the contacts from the anchor motions with the
forward mechanics (``drake_slide.spring_simulation``), optionally with different
("true") finger parameters, and reports the final fingertip errors against G, the
force-balance LP along the way and the robustness distance.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from pydrake.solvers import MathematicalProgram, SnoptSolver
from pydrake.trajectories import PiecewisePolynomial

from drake_slide.object_mechanics import contact_wrench, gravity_wrench, wrench_cone_distance
from drake_slide.params import SpringGraspParams
from drake_slide.spring_simulation import PlanarContactSimulation, simulate_planar_contacts
from planning.spring.fcmap import (
    FCMap,
    ForceBalanceLP,
    RobustCurve,
    SpringRegraspConfig,
    autodiff_values,
    check_goal_feasible,
    compute_fcmap,
    external_wrench_basis,
    initial_hand_position,
    most_robust_curve,
    regrasp_statics,
)

__all__ = [
    "SpringPlanSimulation",
    "SpringRegraspPlan",
    "plan_spring_regrasp",
    "simulate_spring_plan",
]

_GAUSS_NODES, _GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(16)


@dataclasses.dataclass
class SpringRegraspPlan:
    """A planned spring-sliding regrasp (sticking phase + three-piece sliding phase)."""

    success: bool
    reason: str
    config: SpringRegraspConfig
    fcmap: FCMap | None = None
    curve: RobustCurve | None = None
    # S' and G' on xi* [m], and the piece durations [T21, T22, T23] [s].
    s_prime: np.ndarray | None = None
    g_prime: np.ndarray | None = None
    piece_times: np.ndarray | None = None
    # Arc length L2 of xi* between S' and G' [m]; peak |xi_dot_j| per finger [m/s].
    arc_length: float = 0.0
    peak_speeds: np.ndarray | None = None
    objective: float = 0.0
    # Robustness distance d at the goal and its least value along the planned path.
    goal_distance: float = 0.0
    min_path_distance: float = 0.0
    # Samples on the plan clock t in [0, T1 + T2]: planned contact heights xi (N, 2),
    # hand position and velocity (N, 2).
    times: np.ndarray | None = None
    planned_heights: np.ndarray | None = None
    hand_positions: np.ndarray | None = None
    hand_velocities: np.ndarray | None = None
    # Cubic Hermite trajectories of the hand p_h(t) and the anchors p_a1(t), p_a2(t).
    hand: PiecewisePolynomial | None = None
    anchors: tuple | None = None
    initial_hand: np.ndarray | None = None
    # Solver details.
    solver: str = ""
    solver_status: str = ""
    solve_time: float = 0.0
    constraint_residuals: dict = dataclasses.field(default_factory=dict)

    @property
    def phase_times(self) -> np.ndarray:
        """[T1, T2] [s]."""
        return np.array([self.config.sticking_time, self.config.sliding_time])

    @property
    def total_time(self) -> float:
        return float(self.config.sticking_time + self.config.sliding_time)

    def require_success(self) -> None:
        if not self.success:
            raise ValueError(f"plan.success = False ({self.reason}); nothing to simulate")


class _ThreePiecePath:
    """The contact path xi(t2) of (5.42) as a function of z = [u_S, u_G, T21, T22]."""

    def __init__(self, config: SpringRegraspConfig, curve: RobustCurve):
        self.config = config
        self.curve = curve
        self.start = config.start
        self.goal = config.goal
        self.samples = int(config.path_samples)
        self.fractions = np.linspace(0.0, 1.0, self.samples)
        self.direction = float(config.sliding_directions[0])

    def tangent(self, u):
        """Unit tangent of xi* along finger 1's sliding direction sgn(G_1 - S_1)."""
        slope = self.curve.slope(u)
        inv = self.direction / np.sqrt(1.0 + slope * slope)
        return inv, slope * inv

    def arc_length(self, u_s, u_g):
        half = 0.5 * self.direction * (u_g - u_s)
        mid = 0.5 * (u_s + u_g)
        total = 0.0
        for node, weight in zip(_GAUSS_NODES, _GAUSS_WEIGHTS):
            slope = self.curve.slope(mid + half * node)
            total = total + weight * np.sqrt(1.0 + slope * slope)
        return half * total

    @staticmethod
    def hermite(p0, v0, p1, v1, duration, s):
        """Positions and velocities of a cubic Hermite piece at fractions s."""
        s2, s3 = s * s, s * s * s
        pos = ((2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * duration * v0
               + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * duration * v1)
        vel = ((6 * s2 - 6 * s) * p0 + (3 * s2 - 4 * s + 1) * duration * v0
               + (-6 * s2 + 6 * s) * p1 + (3 * s2 - 2 * s) * duration * v1) / duration
        return pos, vel

    def evaluate(self, z, fractions=None):
        """Pieces 1-3 sampled at ``fractions``; AutoDiffXd-safe in z."""
        s = self.fractions if fractions is None else fractions
        u_s, u_g, t21, t22 = z[0], z[1], z[2], z[3]
        t23 = self.config.sliding_time - t21 - t22
        length = self.arc_length(u_s, u_g)
        speed = length / t22
        ts1, ts2 = self.tangent(u_s)
        tg1, tg2 = self.tangent(u_g)
        q_s, q_g = self.curve.value(u_s), self.curve.value(u_g)
        pieces = {}
        pos1, vel1 = [], []
        pos3, vel3 = [], []
        for p_start, p_sp, v_sp, p_gp, v_gp, p_goal in (
                (self.start[0], u_s, speed * ts1, u_g, speed * tg1, self.goal[0]),
                (self.start[1], q_s, speed * ts2, q_g, speed * tg2, self.goal[1])):
            p, v = self.hermite(p_start, 0.0, p_sp, v_sp, t21, s)
            pos1.append(p)
            vel1.append(v)
            p, v = self.hermite(p_gp, v_gp, p_goal, 0.0, t23, s)
            pos3.append(p)
            vel3.append(v)
        u_mid = u_s + (u_g - u_s) * s
        t_mid1, t_mid2 = self.tangent(u_mid)
        pieces["pos1"], pieces["vel1"] = pos1, vel1
        pieces["pos3"], pieces["vel3"] = pos3, vel3
        pieces["vel2"] = [speed * t_mid1, speed * t_mid2]
        pieces["slope2"] = self.curve.slope(u_mid)
        pieces["u2"] = u_mid
        pieces["length"] = length
        pieces["speed"] = speed
        pieces["t23"] = t23
        return pieces


def _robustness(config, faces, y1, y2):
    statics = regrasp_statics(y1, y2, config=config)
    w = statics.required_wrench
    norm = np.sqrt(w[..., 0] ** 2 + w[..., 1] ** 2 + w[..., 2] ** 2)
    w_hat = w / norm[..., None]
    margins = w_hat @ faces.T
    return margins, statics.normal_forces


def _solve_path_program(config, curve, faces):
    """The nonlinear program (5.42) in z = [u_S, u_G, T21, T22, v1, v2]."""
    path = _ThreePiecePath(config, curve)
    t2 = config.sliding_time
    t_min = config.min_piece_time
    lo, hi = curve.domain
    prog = MathematicalProgram()
    z = prog.NewContinuousVariables(6, "z")
    big = 10.0
    prog.AddBoundingBoxConstraint([lo, lo, t_min, t_min, 0.0, 0.0],
                                  [hi, hi, t2, t2, big, big], z)
    prog.AddLinearConstraint(np.array([[0, 0, 1.0, 1.0, 0, 0]]), [-np.inf], [t2 - t_min], z)
    ns = path.samples

    sigma = config.sliding_directions

    def sign_constraints(x):
        # A cubic Hermite piece with one zero end velocity is monotone iff its other end
        # velocity and 3 (p1 - p0) / T - v_end have the sliding sign (both are the ends
        # of a linear factor of its velocity), so these are exact, not sampled.
        p = path.evaluate(x, fractions=np.array([0.0, 1.0]))
        t21, t23 = x[2], p["t23"]
        out = []
        for j in range(2):
            v_s, v_g = p["vel1"][j][1], p["vel3"][j][0]
            delta1 = p["pos1"][j][1] - p["pos1"][j][0]
            delta3 = p["pos3"][j][1] - p["pos3"][j][0]
            out += [sigma[j] * v_s, sigma[j] * (3 * delta1 / t21 - v_s),
                    sigma[j] * v_g, sigma[j] * (3 * delta3 / t23 - v_g)]
        q = path.evaluate(x)
        # Along xi* both components keep their signs iff sigma_1 sigma_2 q' >= 0.
        return np.concatenate([np.array(out), sigma[0] * sigma[1] * q["slope2"]])

    def speed_constraints(x):
        p = path.evaluate(x)
        out = []
        for key in ("vel1", "vel2", "vel3"):
            for j in range(2):
                out.append(x[4 + j] - sigma[j] * p[key][j])
        return np.concatenate(out)

    def robust_constraints(x):
        p = path.evaluate(x)
        out = []
        for key in ("pos1", "pos3"):
            margins, forces = _robustness(config, faces, p[key][0], p[key][1])
            out.append((margins - config.min_distance).ravel())
            out.append(forces.ravel())
        return np.concatenate(out)

    n_sign = 8 + ns
    prog.AddConstraint(sign_constraints, np.zeros(n_sign), np.full(n_sign, np.inf), z,
                       description="sign(xi_dot) = sign(G - S)")
    # G' beyond S' along the sliding direction of finger 1 (piece 2 has positive length).
    prog.AddLinearConstraint(np.array([[-sigma[0], sigma[0], 0, 0, 0, 0]]), [0.005], [np.inf],
                             z)
    n_speed = 6 * ns
    prog.AddConstraint(speed_constraints, np.zeros(n_speed), np.full(n_speed, np.inf), z,
                       description="V_max epigraph")
    n_rob = 2 * ns * (faces.shape[0] + 2)
    prog.AddConstraint(robust_constraints, np.zeros(n_rob), np.full(n_rob, np.inf), z,
                       description="pieces 1 and 3 robust (d >= min_distance, f_N > 0)")

    def cost(x):
        p = path.evaluate(x)
        return -p["length"] + config.kappa * (x[4] + x[5])

    prog.AddCost(cost, z)
    # Initial guess: S' a little past S along xi*, G' a little before G, generous speeds.
    grid_u = np.linspace(lo, hi, 2001)
    q = curve.value(grid_u)
    past_s = (sigma[0] * (config.start[0] - grid_u) >= 0) & (sigma[1] * (config.start[1] - q)
                                                             >= 0)
    before_g = (sigma[0] * (grid_u - config.goal[0]) >= 0) & (sigma[1] * (q - config.goal[1])
                                                              >= 0)
    order = np.argsort(sigma[0] * grid_u)  # along finger 1's sliding direction
    past_s, before_g, ordered_u = past_s[order], before_g[order], grid_u[order]
    u_s0 = ordered_u[past_s][0] + 0.01 * sigma[0] if np.any(past_s) else ordered_u[10]
    u_g0 = ordered_u[before_g][-1] - 0.01 * sigma[0] if np.any(before_g) else ordered_u[-10]
    guess = np.array([u_s0, u_g0, 2.0, t2 - 4.0, 0.05, 0.05])
    p0 = path.evaluate(guess)
    for j in range(2):
        peak = max(np.max(-sigma[j] * np.asarray(p0[key][j])) for key in ("vel1", "vel2", "vel3"))
        guess[4 + j] = max(peak, 0.0) * 1.2 + 1e-3
    prog.SetInitialGuess(z, guess)
    solver = SnoptSolver()
    start = time.perf_counter()
    result = solver.Solve(prog)
    elapsed = time.perf_counter() - start
    return prog, z, result, elapsed, path


def plan_spring_regrasp(config: SpringRegraspConfig, *, fcmap: FCMap | None = None,
                        curve: RobustCurve | None = None) -> SpringRegraspPlan:
    """Plan the robust sliding regrasp S -> G of Sec. 5.7.3.2 (refuses infeasible goals).

    Raises ``ValueError`` when S or G is outside the FCmap's feasible region (before any
    planning). Returns a plan with ``success=False`` and a reason when the path program
    fails.
    """
    goal_distance = check_goal_feasible(config)
    fcmap = compute_fcmap(config) if fcmap is None else fcmap
    curve = most_robust_curve(config, fcmap) if curve is None else curve
    faces = fcmap.face_normals
    prog, z, result, elapsed, path = _solve_path_program(config, curve, faces)
    solver_name = result.get_solver_id().name()
    status = str(result.get_solution_result())
    if not result.is_success():
        names = result.GetInfeasibleConstraintNames(prog)
        return SpringRegraspPlan(
            success=False, reason=f"path program (5.42) failed: {status}; infeasible: {names}",
            config=config, fcmap=fcmap, curve=curve, solver=solver_name, solver_status=status,
            solve_time=elapsed,
        )
    x = result.GetSolution(z)
    residuals = {}
    for binding in prog.GetAllConstraints():
        value = binding.evaluator().Eval(result.GetSolution(binding.variables()))
        lb, ub = binding.evaluator().lower_bound(), binding.evaluator().upper_bound()
        violation = float(np.max(np.concatenate([lb - value, value - ub, [-np.inf]])))
        name = binding.evaluator().get_description() or type(binding.evaluator()).__name__
        residuals[name] = max(violation, residuals.get(name, -np.inf))

    pieces = path.evaluate(x)
    s_prime = np.array([x[0], float(curve.value(x[0]))])
    g_prime = np.array([x[1], float(curve.value(x[1]))])
    piece_times = np.array([x[2], x[3], pieces["t23"]])
    times, heights, velocities = _sample_contact_path(config, curve, path, x)
    hand_pos, hand_vel, initial = _hand_trajectory(config, times, heights, velocities)
    # Dense check of the planned path: robustness and sign.
    sliding = times >= config.sticking_time
    margins, forces = _robustness(config, faces, heights[sliding, 0], heights[sliding, 1])
    min_distance = float(np.min(margins))
    speeds = np.max(np.abs(velocities), axis=0)
    sign_violation = float(np.max(-velocities * config.sliding_directions))
    sign_ok = sign_violation <= 1e-6 * max(float(np.max(speeds)), 1e-12)
    if min_distance < 0 or np.any(forces <= 0) or not sign_ok:
        reason = (f"planned path leaves the feasible region (min d = {min_distance:.3g}, "
                  f"min f_N = {np.min(forces):.3g} N, sign violation {sign_violation:.3g} m/s)")
        success = False
    else:
        reason = "planned"
        success = True
    hand = PiecewisePolynomial.CubicHermite(times, hand_pos.T, hand_vel.T)
    anchors = tuple(
        PiecewisePolynomial.CubicHermite(times, (hand_pos + p0).T, hand_vel.T)
        for p0 in config.fingers.rest_points
    )
    return SpringRegraspPlan(
        success=success, reason=reason, config=config, fcmap=fcmap, curve=curve,
        s_prime=s_prime, g_prime=g_prime, piece_times=piece_times,
        arc_length=float(autodiff_values(pieces["length"])), peak_speeds=speeds,
        objective=float(result.get_optimal_cost()), goal_distance=goal_distance,
        min_path_distance=min_distance, times=times, planned_heights=heights,
        hand_positions=hand_pos, hand_velocities=hand_vel, hand=hand, anchors=anchors,
        initial_hand=initial, solver=solver_name, solver_status=status, solve_time=elapsed,
        constraint_residuals=residuals,
    )


def _sample_contact_path(config, curve, path, x):
    """xi(t) and xi_dot(t) on the plan clock, every simulation_step (S during sticking)."""
    u_s, u_g, t21, t22 = (float(v) for v in x[:4])
    t1, t2 = config.sticking_time, config.sliding_time
    t23 = t2 - t21 - t22
    step = config.simulation_step
    count = int(round((t1 + t2) / step))
    times = np.linspace(0.0, t1 + t2, count + 1)
    heights = np.tile(config.start, (times.size, 1)).astype(float)
    velocities = np.zeros_like(heights)
    speed = float(path.arc_length(u_s, u_g)) / t22
    # Arc-length table of xi* from S' (s = 0) to G' for the constant-speed piece.
    u_table = np.linspace(u_s, u_g, 4001)
    slope = curve.slope(u_table)
    ds = np.sqrt(1.0 + slope**2)
    s_table = np.concatenate([[0.0], np.cumsum(0.5 * (ds[1:] + ds[:-1]) * abs(u_s - u_g)
                                                 / (u_table.size - 1))])
    tan_s = np.array(path.tangent(u_s), dtype=float)
    tan_g = np.array(path.tangent(u_g), dtype=float)
    sp = np.array([u_s, curve.value(u_s)])
    gp = np.array([u_g, curve.value(u_g)])
    for idx, t in enumerate(times):
        tau = t - t1
        if tau <= 0:
            continue
        if tau <= t21:
            p, v = path.hermite(config.start, np.zeros(2), sp, speed * tan_s, t21, tau / t21)
        elif tau <= t21 + t22:
            u = np.interp(speed * (tau - t21), s_table, u_table)
            p = np.array([u, curve.value(u)])
            v = speed * np.array(path.tangent(u), dtype=float)
        else:
            frac = min((tau - t21 - t22) / t23, 1.0)
            p, v = path.hermite(gp, speed * tan_g, config.goal, np.zeros(2), t23, frac)
        heights[idx], velocities[idx] = p, v
    return times, heights, velocities


def _hand_trajectory(config, times, heights, velocities, *, fd_step: float = 1e-7):
    """p_h(t) by Eq. (5.40) while sliding, the sticking-phase cubic before (Sec. 5.7.3.2)."""
    t1 = config.sticking_time
    initial = initial_hand_position(config.start, config=config)
    at_start = regrasp_statics(config.start[0], config.start[1], config=config).hand
    pos = np.empty_like(heights)
    vel = np.empty_like(heights)
    stick = times <= t1
    sigma = times[stick] / t1
    blend = 3 * sigma**2 - 2 * sigma**3
    pos[stick] = initial + blend[:, None] * (at_start - initial)
    vel[stick] = ((6 * sigma - 6 * sigma**2) / t1)[:, None] * (at_start - initial)
    slide = ~stick
    y1, y2 = heights[slide, 0], heights[slide, 1]
    pos[slide] = regrasp_statics(y1, y2, config=config).hand
    d1 = (regrasp_statics(y1 + fd_step, y2, config=config).hand
          - regrasp_statics(y1 - fd_step, y2, config=config).hand) / (2 * fd_step)
    d2 = (regrasp_statics(y1, y2 + fd_step, config=config).hand
          - regrasp_statics(y1, y2 - fd_step, config=config).hand) / (2 * fd_step)
    vel[slide] = d1 * velocities[slide, :1] + d2 * velocities[slide, 1:]
    return pos, vel, initial


@dataclasses.dataclass
class SpringPlanSimulation:
    """Quasistatic forward simulation of a plan (Fig. 5.11)."""

    # The contact simulation (P = 1).
    contacts: PlanarContactSimulation
    # Planned heights at the same times (N, 2) and the largest |simulated - planned| [m].
    planned_heights: np.ndarray
    max_tracking_error: np.ndarray
    # Final contact heights and fingertip points in B; errors against G [m].
    final_heights: np.ndarray
    final_height_errors: np.ndarray
    final_position_errors: np.ndarray
    # Travel distances along the sides S -> G [m].
    travel_distances: np.ndarray
    # Force balance along the way: LP (5.41) feasible at every sample, least robustness
    # distance d, least beta, least normal force.
    force_balance_ok: bool
    lp_feasible_fraction: float
    min_distance: float
    min_normal_force: float
    # Robustness distance d and LP (5.41) feasibility at every sample (N,).
    distance_along: np.ndarray
    lp_feasible: np.ndarray
    # Largest |f_t| - mu f_N over |f| while sliding (Eq. 5.13 residual).
    max_cone_residual: float
    # Sample times when each finger starts sliding [s] (NaN: never).
    slide_onset: np.ndarray
    healthy: bool
    wall_time: float


def simulate_spring_plan(plan: SpringRegraspPlan, *, fingers: SpringGraspParams | None = None,
                         substeps: int = 1) -> SpringPlanSimulation:
    """Integrate the plan's anchor motions with the forward mechanics (Fig. 5.11).

    ``fingers`` are the parameters of the simulated world (default: the plan's own), so
    a plan made with one model can be checked against another.
    """
    plan.require_success()
    start = time.perf_counter()
    config = plan.config
    obj = config.extruded_object
    world = config.fingers if fingers is None else fingers
    world.validate()
    k = np.stack(world.stiffnesses)
    p0 = np.stack(world.rest_points)
    sim = simulate_planar_contacts(
        obj=obj, mu=world.mu, stiffnesses=k, rest_points=p0, times=plan.times,
        hand_positions=plan.hand_positions, hand_velocities=plan.hand_velocities,
        initial_heights=config.start, substeps=substeps,
    )
    heights = sim.heights[0]
    forces = sim.forces[0]
    contacts = obj.contact_geometry(heights)[0]
    w_c = contact_wrench(point=contacts[:, 0], force=forces[:, 0]) + contact_wrench(
        point=contacts[:, 1], force=forces[:, 1])
    w_g = gravity_wrench(weight=config.object_weight, center_of_mass=obj.center_of_mass())
    required = -w_c - w_g
    basis = external_wrench_basis(config)
    feasible, beta = ForceBalanceLP(basis).solve_many(required)
    distance = wrench_cone_distance(wrench=required, face_normals=plan.fcmap.face_normals)
    goal_points = np.stack([obj.contact_point(1, config.goal[0]),
                            obj.contact_point(2, config.goal[1])])
    final = heights[-1]
    final_points = contacts[-1]
    travel = np.array([float(obj.arc_length(1, config.start[0], config.goal[0])),
                       float(obj.arc_length(2, config.start[1], config.goal[1]))])
    sliding = sim.sliding[0]
    scale = np.maximum(np.linalg.norm(forces, axis=-1), 1e-12)
    residual = np.abs(sim.cone_residual[0]) / scale
    max_residual = float(np.max(residual[sliding])) if np.any(sliding) else 0.0
    onset = np.array([plan.times[np.argmax(sliding[:, i])] if np.any(sliding[:, i])
                      else np.nan for i in range(2)])
    return SpringPlanSimulation(
        contacts=sim, planned_heights=plan.planned_heights,
        max_tracking_error=np.max(np.abs(heights - plan.planned_heights), axis=0),
        final_heights=final, final_height_errors=final - config.goal,
        final_position_errors=np.linalg.norm(final_points - goal_points, axis=-1),
        travel_distances=travel, force_balance_ok=bool(np.all(feasible)),
        lp_feasible_fraction=float(np.mean(feasible)), min_distance=float(np.min(distance)),
        distance_along=distance, lp_feasible=feasible,
        min_normal_force=float(np.min(sim.normal_force[0])), max_cone_residual=max_residual,
        slide_onset=onset, healthy=bool(sim.healthy[0]),
        wall_time=time.perf_counter() - start,
    )
