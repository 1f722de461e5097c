"""The 15-variable dynamic regrasp planner as a Drake MathematicalProgram (Secs. 4.5, 4.7).

Design variables (Sec. 4.5.2), in this order:
``z = [T1, T2, T3, q_o(0), q_o(T1), qdot_o(T1), q_o(T_total)]`` (3 + 4 x 3 = 15).

The motion has three phases:

1. **Sticking**, t in [0, T1]: q_o(t) is the cubic with q_o(0), zero velocity, q_o(T1)
   and qdot_o(T1) at its ends; the finger moves rigidly with the object at r_init.
2. **Sliding**, t in [T1, T1 + T2]: r_f^B(t) is the cubic from r_init to r_goal with zero
   relative velocity at both ends, r^B = r_init + (r_goal - r_init) sigma(tau),
   sigma = 3 tau^2 - 2 tau^3 (the thesis' straight path), or, when that needs more than
   the limits, a detoured path r^B + 4 sigma (1 - sigma) b bowed by ``slide_bulge`` b at
   mid-slide (:func:`detour_bulges`; first b = lambda (r_goal - r_init)_xy, the
   translation leading the rotation, ``slide_leads``), or, when no detour is within the
   limits either, the straight path with its progress re-timed, sigma(w(tau)) with
   w = tau + a tau (1 - tau) (``slide_warps``). The hand motion follows from integrating
   the inverse dynamics (Sec. 4.4.2) from the hand state at T1. Because Gamma is 0-homogeneous and
   the relative velocity's body-frame direction (r_goal - r_init, plus 4 (1 - 2 sigma) b
   on a detour) depends on tau alone, the frictional
   wrench *in body axes* is a known function of tau alone; the object's angle and
   position then follow by quadrature (Chebyshev spectral integration), which makes the
   integration exact to ~1e-12 and cheap to differentiate.
3. **Sticking**, t in [T1 + T2, T_total]: q_o(t) is the cubic from the state at the end of
   sliding to q_o(T_total) at rest; the finger is at r_goal.

Constraints, all named (``description=``) so a failed solve reports which ones failed
and by how much: the required frictional wrench (Eq. 4.13) inside the grasp limit
surface of the pinch with a margin in both sticking phases (``stick_phase1``,
``stick_phase3``; gauge <= 1 - margin); and along the whole motion the 3R arm's
``workspace`` (reach, away from the stretched singularity), ``joint_position``,
``joint_velocity`` and ``joint_acceleration`` limits (Table 4.1, scaled by a margin).
The boundary conditions r_f^B(T1) = r_init, r_f^B(T1 + T2) = r_goal and rest at both
ends hold by construction.

The thesis solved this "root-finding problem" with fmincon from a heuristic guess. We
solve it with SNOPT (default) or IPOPT from the same kind of heuristic guesses
(documented in :func:`initial_guess`), in two stages. The first picks, among the many
feasible plans, the gentlest: it minimises the utilisation s (the largest fraction of
the Table 4.1 rate limits the motion uses) + ``time_weight`` x total time. The robust
second solve starts from it and maximises the slip-onset margin m (the planned slide
still starts when the true friction is (1 + m) times the planned one) with s allowed up
to ``limit_scale``. When that solve stops at its iteration limit just outside the
constraints with a larger margin (7 of 22 measured replans and feasible problems), a
short restoration solve from there, with m capped a little below what it reached,
recovers a feasible robust plan (5 of those 7) instead of falling back to the first
plan's floor margin (:func:`robustify`).
Derivatives are exact (forward-mode dual numbers, vectorised over all samples).
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings

import numpy as np
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.solvers import IpoptSolver, MathematicalProgram, SnoptSolver, SolverOptions

from drake_slide.checks import as_float_array, check_in_range
from drake_slide.dual import Dual, const_matmul, seed, stack
from drake_slide.limit_surface import GraspLimitSurface
from drake_slide.params import ArmLimits, PinchGraspParams
from drake_slide.pinch import PinchGrasp, check_pad_on_plate
from drake_slide.planar_dynamics import relative_to_world
from drake_slide.units import wrap_angle
from planning.pinch.arm3r import Arm3R
from planning.pinch.gauge_batch import GaugeRows
from planning.pinch.plan import DynamicRegraspPlan, PlanValidation, hermite

__all__ = [
    "PlannerConfig",
    "RegraspProblem",
    "chebyshev_integration_matrix",
    "plan_dynamic_regrasp",
]

SOLVERS = ("snopt", "ipopt", "slsqp")
# Largest offset of a detoured sliding path from the straight line [m], and the least
# relative speed along it, as a fraction of the straight path's (see _check_path).
MAX_SLIDE_BULGE = 0.03
MIN_PATH_SPEED_FRACTION = 0.1
CONSTRAINT_NAMES = (
    "stick_phase1",
    "stick_phase3",
    "slip_onset",
    "workspace",
    "joint_position",
    "joint_velocity",
    "joint_acceleration",
)


@dataclasses.dataclass
class PlannerConfig:
    """Settings of the dynamic regrasp program (all SI)."""

    # "snopt" (default), "ipopt", or "slsqp" (scipy, the fmincon-like baseline).
    solver: str = "snopt"
    # Sample points per sticking phase and Chebyshev nodes of the sliding phase.
    n_stick_samples: int = 8
    n_slide_nodes: int = 12
    # Required wrench must satisfy gauge <= 1 - stick_margin in the sticking phases.
    stick_margin: float = 0.15
    # Over the first quarter of the slide the wrench that sticking would need must
    # satisfy gauge >= 1 + slip_margin: the slide still starts if the real friction is
    # up to that fraction higher than planned (the role of a_f > a_o in Theorem 1).
    slip_margin: float = 0.1
    # After a plan within the limits is found, a second solve spends the remaining arm
    # budget (s <= limit_scale) on robustness: it maximises the slip margin up to this.
    max_slip_margin: float = 0.5
    # Major-iteration budget of that robust solve (its result is kept only if feasible
    # and better, so it need not converge tightly).
    robust_max_iterations: int = 60
    # SNOPT "Major step limit" of the robust solve and its restoration (0: SNOPT's
    # default, 2): a line search's step is at most this times (1 + |x|). Why: the robust
    # solve starts with SNOPT's identity Hessian, and its first QP step sends m from the
    # floor to near max_slip_margin at once, landing far outside the rows (worst row
    # 0.3-17 in their units from 1e-3); then it crawls to its iteration limit (the
    # evaluation traces of the 50 feasible problems). Measured (24 Dec, plans with
    # validation, alternating 0 / 0.05 / 0.02, the same process): the 50 feasible
    # problems 50/50 each, evaluations median 272 -> 241 / 222, p95 1137 -> 842 / 973,
    # fewer on 37 / 34 of 50; wall mean 3.88 -> 3.54 / 3.70 s, p95 10.3 -> 8.0 / 9.4 s,
    # median 2.6 s all three; slip margin mean 0.434 -> 0.422 / 0.435 (three problems
    # at the 0.1 floor with 0.05, none before). random20 20/20 either way (evaluations
    # median 358 -> 331); replans p95 1.88 -> 1.65 s; the thesis plan the same (72 -> 71
    # evaluations, margin 0.50).
    robust_step_limit: float = 0.05
    # When that solve stops (iteration limit) at a point slightly outside the constraints
    # with a larger margin m_r, a restoration solve of at most this many major iterations
    # from there, with m capped at slip_margin + robust_restore_fraction (m_r -
    # slip_margin), recovers a feasible robust plan (0 disables; see robustify).
    robust_restore_iterations: int = 40
    robust_restore_fraction: float = 0.8
    # A robust solve that ends outside the constraints (its iteration limit) hands the
    # restoration its iterate of largest m whose rows were all within this of their
    # bounds (and s <= limit_scale), if there was one (0 disables: the restoration starts
    # from the last iterate; m is capped as above either way). Why: on
    # feasible problems 6 and 16 of seed 0 the robust solve passed points within 1e-4 of
    # every bound at m = 0.47-0.50 and then wandered to its 60-iteration limit outside
    # them (rows 1e-3..0.02 out); the restoration from that last point failed, so the
    # first solve was resumed and the robust solve run again (607 and 829 evaluations;
    # with it 320 and 496). With the two changes above, on the 190 problems of the seed
    # 0-4 feasible sets and random20 (25 Dec, one run each): 190/190 before and after,
    # evaluations 77405 -> 63442 (fewer on 55, more on 6), seed 0's p95 918 -> 506, slip
    # margin mean 0.450 -> 0.471 (none at the floor; one before).
    robust_keep_best: float = 1e-3
    # With robust_stop_at_max such an iterate with m at max_slip_margin also ends the robust
    # solve there (the rest of the solve could only shorten the motion); off by default.
    # Why it is off: the plan is then where SNOPT's path crosses the bound, not an
    # optimum, and round-off moves it by a lot. The thesis plan: with the stop, the dual
    # and the compiled rows give phase times [0.183, 0.181, 0.302] and [0.181, 0.181,
    # 0.303] s, and with another CPU's round-off simulated (OPENBLAS_CORETYPE=Sandybridge,
    # NPY_DISABLE_CPU_FEATURES=X86_V3) the dual rows [0.342, 0.181, 0.297]; without it all
    # four [0.1797, 0.1808, 0.3029] (the margin 0.5 either way). What it would save
    # (25 Dec, the 190 problems of the seed 0-4 feasible sets and random20, one run each):
    # 190/190 either way, evaluations 63442 -> 58877 (median 155 -> 128.5; fewer on 131,
    # more on 9), seed 0's p95 506 -> 433; slip margin mean 0.471 -> 0.470.
    robust_stop_at_max: bool = False
    # Fraction of the Table 4.1 velocity/acceleration limits used by the planner.
    limit_scale: float = 0.9
    # Joint position margin kept from the mechanical stops (room for tracking error) [rad].
    position_margin: float = 0.05
    # Bounds on each phase duration [s].
    min_phase_time: float = 0.03
    max_phase_time: float = 4.0
    # Heuristic initial guess (see RegraspProblem.initial_guess): spin rates [rad/s],
    # sliding durations [s], the point the object circles [m], the angular acceleration
    # scale of the spin-up [rad/s^2] and the fraction of the friction capacity used.
    guess_spin_rates: tuple = (8.0, 11.0)
    guess_slide_times: tuple = (0.2, 0.3)
    guess_spin_centre: tuple = (0.7, 0.0)
    guess_spin_acceleration: float = 60.0
    guess_stick_fraction: float = 0.7
    # Sliding durations of the push (no spin) candidates for short slides [s]; empty
    # disables them.
    guess_push_slide_times: tuple = (0.04, 0.08)
    # Regrasps smaller than this [m, rad] start from the push candidates first.
    push_first_below: tuple = (3e-3, math.radians(3.0))
    # ... and so do larger ones whose best push guess scores (violation + utilisation)
    # at least this many times lower than the best spin guess (0 = size alone decides;
    # the detoured paths are always ordered by size). On 45 of the 50 feasible problems
    # the best push guess scored 5-2000x lower, yet a spin guess started. Same-run A/B
    # against 0, alternating (evaluations are machine-independent): the 50 feasible
    # problems 50/50 either way, evaluations median 250 -> 173 (fewer on 26, more on 7);
    # 30 untouched ones (seed 2) 30/30, median 237 -> 146, p95 1101 -> 758; 30 more
    # (seed 1) 28/30 either way; random20 20/20, median 300 -> 204; the thesis plan and
    # the small corrections unchanged (ratio 2.9; below push_first_below). Ratio 4 lost
    # feasible problem 25, and ordering the detours by score lost seed 1's problem 11.
    push_first_score_ratio: float = 10.0
    # Peak offset of the sliding path from the straight r_init -> r_goal line at
    # mid-slide, body axes [m] (r^B = r_init + sigma delta + 4 sigma (1 - sigma) b).
    slide_bulge: tuple = (0.0, 0.0)
    # Time warp a of the sliding path's progress: sigma = 3 w^2 - 2 w^3 on the warped
    # time w = tau + a tau (1 - tau) (|a| < 1, monotone; 0 is the thesis' cubic). a > 0
    # front-loads the slide (its fastest relative motion comes earlier), a < 0 delays it.
    slide_warp: float = 0.0
    # When neither the straight path nor a detour is within the limits, the straight path
    # is tried once more with each of these slide_warp values (empty: none). Why: of the
    # 60 held-out feasible-by-construction problems (seeds 1, 2) the planner missed two,
    # both made by motions that slide twice; the slide's timing shape, not its path,
    # excluded one of them (seed 1 problem 10: 0.94 x the limits straight and along every
    # detour; a = 0.5 plans it within 0.9 x in 163 evaluations; a = -0.5 needs 1.22 x).
    # The other (seed 1 problem 5, 45 mm and 53 deg) stays out of reach at any a in
    # +-0.25, +-0.5, +-0.8 (1.14-8.6 x); slide_leads (below) reach both, and run first.
    # Tried after the compass detours (and the leads), so every problem those solve gets
    # the same plan as without warps.
    slide_warps: tuple = (0.5, -0.5)
    # Before those warps, detours along the regrasp itself: bulge b = lambda x (r_goal -
    # r_init)_xy for each lambda here, so that the translation's progress sigma + 4 lambda
    # sigma (1 - sigma) leads (lambda > 0) or lags the rotation's sigma (|lambda| <= 0.25
    # keeps it monotone; a regrasp with under 1 mm of translation has no lead to try).
    # Why: the other held-out miss (seed 1 problem 5: 45 mm and 53 deg, 1.02 x the limits
    # straight, 1.12-3.9 x along the compass detours, 1.48 x re-timed) is planned within
    # 0.9 x at lambda = 0.2 in 109 evaluations (0.1: 0.91 x; -0.1: 1.06 x), and so is
    # problem 10 (165 evaluations; -0.2: 1.11 x). Its generating motion's slide has the
    # translation ahead of the rotation (3 mm and 12 deg off the straight path at 70 %).
    # The first leads_before_detours of them go before the compass detours.
    slide_leads: tuple = (0.2, -0.2)
    # How many of those leads (the first ones) are tried before the compass detours; the
    # rest come after them. Measured (25 Dec, one run each, evaluations): on the 17 of
    # the 130 feasible and random20 problems whose straight path misses, 0 / 1 / 2 early
    # leads: the 10 feasible-by-construction ones (seeds 0, 1, 2) 24954 / 12984 / 14003
    # evaluations (116 / 61 / 76 s; 1 early lead fewer on 8 of 10, 0.40-0.25 x on 5), the
    # 7 of random20 12256 / 15220 / 17472 (60 / 70 / 85 s; more on all 7, +1 to +137 %).
    # The arm-made regrasps are what the planner is for, so 1.
    leads_before_detours: int = 1
    # When the straight path needs more than the limits, up to max_detours detoured paths
    # of peak offset detour_size [m] are tried (see detour_bulges); 0 disables.
    detour_size: float = 8e-3
    max_detours: int = 4
    # ... only when the straight path's best motion needs at most this times limit_scale
    # (measured: the detours that reached the three failed feasible problems cut the
    # utilisation by 1.1-1.9 x, the best detour of random problem 14 by 2.8 x, from 2.51
    # to 0.91 x Table 4.1; a problem needing 12.6 x is hopeless).
    detour_below_utilisation: float = 4.0
    # When no detour is within the limits, the one that came nearest is tried once more
    # at detour_growth x detour_size if it needed at most give_up_utilisation x
    # limit_scale (<= 1 disables). Measured on random problem 14: its best 8 mm detour
    # (-45 deg) needs 0.91 x Table 4.1 (allowed 0.9), at 11 and 14 mm (-45 and -60 deg)
    # it plans and validates; at 4 mm it needs more (1.03-1.15 x).
    detour_growth: float = 1.5
    # Solve from up to this many best-scored guesses until one is within the limits.
    max_starts: int = 3
    # Each detoured or re-timed path (above) first gets this many of its max_starts;
    # when none of the paths is within the limits, their remaining starts are tried in a
    # last pass, in the same order (so no start is dropped, only deferred). Why: the
    # paths that plan mostly plan at their first or second start, and a path that misses
    # mostly misses at every start. Measured (25 Dec) on the 24 problems of the seed 0-4
    # feasible sets and random20 whose straight path misses, every start of every path
    # solved once and the orders replayed from those results: 3 (all starts of a path
    # before the next path) 43737 evaluations, max 4287 per problem; 2: 32909, max 2856;
    # 1: 47707, max 6995 (seed 1's problem 10 plans only at a second start); all 24
    # planned in each order.
    detour_starts: int = 2
    # Relative poses closer than this are "already there" [m, rad].
    min_regrasp: tuple = (2e-4, math.radians(0.05))
    # A start whose solve *converged* (a local minimum of the utilisation, not an
    # iteration limit) to a motion needing more than this times limit_scale of the rate
    # limits ends the search (the next starts are not tried). math.inf disables it.
    # Measured: applied to every start that merely ended there (50 major iterations per
    # start), it rejected 8 of the first 12 feasible-by-construction problems; the
    # converged-only rule rejected none of the first 10 (9 were solved at start 1).
    give_up_utilisation: float = 1.3
    # The same rule for the starts of each detoured or re-timed path; math.inf (the
    # default): every such path gets all max_starts. Why: at 1.3 it rejected a problem
    # known to be feasible (seed 4's problem 10, 4.6 mm and 6.4 deg: the [0, -8] mm
    # detour's first start converged above 1.3 x, its second plans). Measured (25 Dec, one
    # run each) on the 24 problems of the seed 0-4 feasible sets and random20 whose
    # straight path misses, 1.3 -> inf: feasible 16 -> 17 of 17 planned, 25844 -> 22722
    # evaluations (120 -> 100 s; fewer on 3, more on 3, the same on 11); random20's 7 all
    # planned either way, 15220 -> 21590 evaluations (74 -> 102 s, more on 6 of 7).
    detour_give_up_utilisation: float = math.inf
    # Major iterations per start, and SNOPT's optimality tolerance (a feasible plan
    # within the limits is what matters, not the exact minimum of s).
    max_iterations: int = 300
    optimality_tolerance: float = 1e-4
    # The first solve (SNOPT or IPOPT) stops at the first iterate within the limits (s
    # <= limit_scale) whose program rows are all within this of their bounds, and the
    # robust solve starts there (it restores feasibility to feasibility_tolerance
    # itself); when the robust solve gives no plan, the first solve resumes from that
    # point without the stop. 0 disables (every first solve runs to SNOPT's optimum).
    # Why: the first 1e-6-feasible iterate within the limits is SNOPT's last (the 50
    # feasible problems), but one within 1e-3 comes 30-60 % earlier; the rest of the
    # solve lowers s, which the robust solve then spends again on the margin.
    early_stop_tolerance: float = 1e-3
    # A plan that holds its constraints at the samples but breaks one between them (the
    # validation) is re-solved with the samples doubled, up to this many times (each
    # level from the previous level's plan, then afresh; 0 = no refinement, the plan
    # fails). Why 2: random problem 9 (a detoured slide) still breaks joint 1's
    # acceleration limit by 0.82 rad/s^2 between the samples at 2x, and plans valid at 4x.
    refine_levels: int = 2
    # With refine_stop_unfeasible, the next level runs only when this one found a plan
    # feasible at its own samples (validated, if not valid); otherwise the refinement
    # ends there. Why: a coarse plan whose rows hold only at its samples needs more than
    # the limits at 2x (station correction 141 of the 25 Dec loop grids: s = 0.925 at 2x,
    # 1.63 at 4x, 0.9 allowed), and the 4x level, started from the same coarse plan, is
    # that problem made harder: on the 399 problems of the feasible, random, replan and
    # station sets every refined plan came from a level that followed a feasible one (or
    # from level 1), while four of five station "no"s spent 57-86 % of their refinement in
    # a 4x level's afresh solves after an infeasible 2x level (README, "Planner, issue 11").
    refine_stop_unfeasible: bool = True
    # Before that refinement, a plan whose only failures are joint velocity or
    # acceleration limits broken between the samples is re-solved by the robust solve
    # alone, from the plan, with s capped at limit_scale x s / peak (peak: the plan's
    # largest joint rate / its limit on the validation's 1 ms grid), so that the dense
    # motion would peak at limit_scale if the overshoot between the samples stayed; up to
    # this many times (0: straight to the refinement). Why: the robust solve spends the
    # arm's budget up to s = limit_scale at the samples, and between them joint 1's
    # acceleration peaked above the limit (feasible problem 48 of seed 0: 1.04 x; the
    # refinement at 2x the samples took 990 evaluations and 6-10 s, the capped robust
    # solve 14 evaluations, 0.16 s, dense peak 0.79 x, slip margin 0.39 -> 0.27).
    rate_repairs: int = 2
    # Fraction of the Table 4.1 velocity/acceleration limits a plan may use is
    # ``limit_scale`` (above); constraint tolerance used to declare success (in constraint units).
    feasibility_tolerance: float = 1e-6
    # Cost = s (fraction of the rate limits used) + time_weight * (T1 + T2 + T3) [1/s].
    time_weight: float = 0.05
    # The utilisation is not pushed below this (no gain from idling the arm further).
    utilisation_floor: float = 0.0
    # Weight of a small quadratic pull toward the start point (scaled variables); it
    # gives curvature to directions the linear cost leaves flat.
    regularisation: float = 0.0
    # SNOPT "Scale option" (0: none; 1, 2 measured no faster here).
    snopt_scale_option: int = 0
    # SNOPT "Elastic weight" (0: SNOPT's default): the weight of the linearised
    # constraints' infeasibility in the QP subproblems once they are infeasible (elastic
    # mode, where the slow first solves stall out of reach). Measured on the 50 feasible
    # problems (plans with validation): 1000 cut the evaluations' p95 1670 -> 1082 and
    # median 455 -> 428 but lost problem 24 (49/50); 100 kept 50/50 with median 390, p95
    # 1800; the thesis plan is unchanged by either, 10 / 9 of 10 replans; random20 19/20
    # with 100 (14 solved, 1 lost), 20/20 with 1000 but its median evaluations 680 ->
    # 1069. No consistent gain: SNOPT's default is kept.
    snopt_elastic_weight: float = 0.0
    # SNOPT "Hessian frequency": its quasi-Newton Hessian is reset to the identity after
    # this many BFGS updates (0: SNOPT's default, 999999, i.e. never). Measured (24 Dec,
    # alternating, the same process): the 50 feasible problems with the dual rows 50/50
    # either way, median evaluations 453 -> 352, p95 1666 -> 1536, mean wall 5.3 -> 4.2 s,
    # fewer on 38 problems, more on 12; with the compiled rows 404 -> 324, p95 2226 -> 1140
    # (10: 335 / 1503, 40: 400 / 1406); replans median 172 -> 146, p95 550 -> 421; random20
    # 18 -> 19 of 20 solved, median 778 -> 486; the thesis plan the same to 1e-8.
    snopt_hessian_frequency: int = 20
    # Rate limits as one row s^2 - (value / lim)^2 >= 0 per sample (see program_rows)
    # instead of two linear ones.
    squared_rate_rows: bool = False
    # Give the solver all named constraint groups as one constraint (one Python callback
    # and one AutoDiff conversion per evaluation instead of seven); the failure report
    # still names the groups (by row ranges). False: one constraint per group.
    merged_constraints: bool = True
    # How the solvers' rows and Jacobian are evaluated: "dual" (numpy forward-mode duals,
    # ~4.5 ms of Python per evaluation) or "jax" (the same rows compiled by XLA,
    # planning/pinch/jax_rows.py: ~0.8 ms; same values to 1e-14). Measured on the 50
    # feasible problems (24 Dec, one process, alternating): wall median 3.85 -> 2.38 s;
    # but the first plan of a process pays importing jax and tracing (4-5 s with the
    # compilation cached on disk, 12.5 s with an empty cache, against 0.7 s for a dual
    # plan), so a single plan is slower: "dual" stays the default.
    evaluator: str = "dual"

    def __post_init__(self):
        if self.evaluator not in ("jax", "dual"):
            raise ValueError(f"evaluator = {self.evaluator!r} is not one of ['jax', 'dual']")
        if self.evaluator == "jax":
            import importlib.util

            if importlib.util.find_spec("jax") is None:
                raise ValueError("evaluator = 'jax' needs the jax package: "
                                 "pip install 'drake-slide[jax]'")
        if self.solver not in SOLVERS:
            raise ValueError(f"solver = {self.solver!r} is not one of {list(SOLVERS)}")
        if self.n_stick_samples < 4 or self.n_slide_nodes < 8:
            raise ValueError(
                f"n_stick_samples = {self.n_stick_samples}, n_slide_nodes = "
                f"{self.n_slide_nodes} break '>= 4' / '>= 8'"
            )
        check_in_range("stick_margin", self.stick_margin, 0.0, 0.9)
        check_in_range("slip_margin", self.slip_margin, 0.0, 5.0)
        check_in_range("max_slip_margin", self.max_slip_margin, 0.0, 5.0)
        check_in_range("robust_restore_fraction", self.robust_restore_fraction, 0.0, 1.0)
        for name in ("robust_max_iterations", "robust_restore_iterations", "refine_levels",
                     "rate_repairs"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 0:
                raise ValueError(f"{name} = {value!r} breaks 'an integer >= 0'")
        for name in ("give_up_utilisation", "detour_give_up_utilisation"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and value > 0):  # NaN fails too
                raise ValueError(f"{name} = {value!r} breaks '> 0' (math.inf disables)")
        check_in_range("limit_scale", self.limit_scale, 0.1, 1.0)
        check_in_range("early_stop_tolerance", self.early_stop_tolerance, 0.0, 0.1)
        check_in_range("robust_keep_best", self.robust_keep_best, 0.0, 0.1)
        check_in_range("robust_step_limit", self.robust_step_limit, 0.0, 10.0)
        check_in_range("snopt_elastic_weight", self.snopt_elastic_weight, 0.0)
        if not isinstance(self.snopt_hessian_frequency, int) or self.snopt_hessian_frequency < 0:
            raise ValueError(f"snopt_hessian_frequency = {self.snopt_hessian_frequency!r} "
                             "breaks 'an integer >= 0'")
        check_in_range("min_phase_time", self.min_phase_time, 0.001, self.max_phase_time)
        bulge = as_float_array("slide_bulge", self.slide_bulge, (2,))
        if np.hypot(*bulge) > MAX_SLIDE_BULGE:
            raise ValueError(f"slide_bulge = {list(self.slide_bulge)} m breaks '|slide_bulge| <= "
                             f"{MAX_SLIDE_BULGE:g} m' (the object is 0.12 m x 0.09 m)")
        check_in_range("slide_warp", self.slide_warp, -0.9, 0.9)
        for k, warp in enumerate(as_float_array("slide_warps", self.slide_warps).reshape(-1)):
            check_in_range(f"slide_warps[{k}]", float(warp), -0.9, 0.9)
        for k, lead in enumerate(as_float_array("slide_leads", self.slide_leads).reshape(-1)):
            check_in_range(f"slide_leads[{k}]", float(lead), -0.25, 0.25)
        check_in_range("detour_size", self.detour_size, 0.0, MAX_SLIDE_BULGE)
        check_in_range("detour_growth", self.detour_growth, 0.0,
                       MAX_SLIDE_BULGE / max(self.detour_size, 1e-9))
        check_in_range("detour_below_utilisation", self.detour_below_utilisation, 0.0)
        if not isinstance(self.leads_before_detours, int) or self.leads_before_detours < 0:
            raise ValueError(f"leads_before_detours = {self.leads_before_detours!r} breaks "
                             "'an integer >= 0'")
        for name in ("max_starts", "detour_starts"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} = {value!r} breaks 'an integer >= 1'")
        if not isinstance(self.max_detours, int) or not 0 <= self.max_detours <= 8:
            raise ValueError(f"max_detours = {self.max_detours!r} breaks 'an integer in [0, 8]'")
        check_in_range("push_first_score_ratio", self.push_first_score_ratio, 0.0, 1e6)
        for name in ("guess_spin_rates", "guess_slide_times"):
            values = as_float_array(name, getattr(self, name))
            if values.ndim != 1 or values.size == 0:
                raise ValueError(f"{name} = {getattr(self, name)} breaks 'a non-empty list'")


def chebyshev_integration_matrix(n: int):
    """Nodes tau (n,) on [0, 1] (Chebyshev-Lobatto) and S with (S f)(tau_i) = int_0^tau_i f.

    Spectrally accurate for smooth f (the interpolating polynomial is integrated exactly).
    """
    k = np.arange(n)
    x = -np.cos(np.pi * k / (n - 1))
    vander = np.polynomial.chebyshev.chebvander(x, n - 1)
    inv = np.linalg.inv(vander)
    integ = np.zeros((n, n))
    for j in range(n):
        coeffs = np.polynomial.chebyshev.chebint(np.eye(n)[j], lbnd=-1.0)
        integ[:, j] = np.polynomial.chebyshev.chebval(x, coeffs)
    # d tau = dx / 2.
    return 0.5 * (x + 1.0), 0.5 * integ @ inv


def _barycentric_weights(n: int) -> np.ndarray:
    w = np.ones(n)
    w[0] = w[-1] = 0.5
    w[1::2] *= -1.0
    return w


def _chebyshev_interpolate(nodes, values, tau):
    """Barycentric interpolation of values (n, ...) at Chebyshev-Lobatto nodes to tau (m,)."""
    w = _barycentric_weights(len(nodes))
    diff = tau[:, None] - nodes[None, :]
    exact = np.isclose(diff, 0.0, atol=1e-14)
    diff = np.where(exact, 1.0, diff)
    c = w[None, :] / diff
    c = np.where(exact.any(axis=1, keepdims=True), exact.astype(float), c)
    c /= c.sum(axis=1, keepdims=True)
    return np.tensordot(c, values, axes=(1, 0))


def _hermite_basis(s):
    """Cubic Hermite basis h00, h01, h11 and their first two s-derivatives."""
    h00 = 2 * s**3 - 3 * s**2 + 1
    h01 = -2 * s**3 + 3 * s**2
    h10 = s**3 - 2 * s**2 + s
    h11 = s**3 - s**2
    d = (6 * s**2 - 6 * s, -6 * s**2 + 6 * s, 3 * s**2 - 4 * s + 1, 3 * s**2 - 2 * s)
    dd = (12 * s - 6, -12 * s + 6, 6 * s - 4, 6 * s - 2)
    return (h00, h01, h10, h11), d, dd


def _cubic_segment(q0, v0, q1, v1, duration, s):
    """Cubic Hermite q(t), qdot, qddot at normalised times s (m,) (floats or Duals)."""
    (h00, h01, h10, h11), (d00, d01, d10, d11), (e00, e01, e10, e11) = _hermite_basis(s)

    def combine(b00, b01, b10, b11, power):
        # q = b00 q0 + b01 q1 + T (b10 v0 + b11 v1); each s-derivative divides by T.
        pos_part = _outer(b00, q0) + _outer(b01, q1)
        vel_part = _outer(b10, v0) + _outer(b11, v1)
        if power == 0:
            return pos_part + vel_part * duration
        if power == 1:
            return pos_part / duration + vel_part
        return pos_part / (duration * duration) + vel_part / duration

    return (
        combine(h00, h01, h10, h11, 0),
        combine(d00, d01, d10, d11, 1),
        combine(e00, e01, e10, e11, 2),
    )


def _warped(tau, warp):
    """w = tau + a tau (1 - tau) and its first two tau-derivatives (a = ``warp``)."""
    return tau + warp * tau * (1 - tau), 1 + warp * (1 - 2 * tau), -2 * warp + 0 * tau


def _progress_derivatives(tau, warp=0.0):
    """d sigma / d tau and d2 sigma / d tau2 of sigma = 3 w^2 - 2 w^3, w = _warped(tau)."""
    w, wd, wdd = _warped(tau, warp)
    s1 = 6 * w - 6 * w**2
    return s1 * wd, (6 - 12 * w) * wd**2 + s1 * wdd


def _slide_path(r_init, delta, bulge, tau, warp=0.0):
    """sigma(tau) = 3 w^2 - 2 w^3 (w = tau warped by ``slide_warp``; w = tau by default)
    and the sliding path r^B(tau): the straight line r_init + sigma delta plus, when
    slide_bulge = b != 0, the detour 4 sigma (1 - sigma) b (peak b at mid-slide, body
    axes, no rotation part)."""
    w = _warped(tau, warp)[0]
    sigma = 3 * w**2 - 2 * w**3
    hump = 4.0 * sigma * (1.0 - sigma)
    return sigma, r_init[None] + sigma[:, None] * delta[None] + hump[:, None] * bulge


def _outer(weights, vec):
    """weights (m,) times vec (3,) -> (m, 3) for floats or Duals."""
    if isinstance(vec, Dual):
        return Dual(weights[:, None] * vec.val[None, :], weights[:, None, None] * vec.grad[None])
    return weights[:, None] * np.asarray(vec)[None, :]


def _rows(x):
    """Broadcast a (3,) value to the row shape used below."""
    return x


@dataclasses.dataclass
class PhaseSamples:
    """Object and hand motion at the constraint samples of one evaluation."""

    t: np.ndarray  # absolute times (float values)
    q_o: object
    q_o_dot: object
    q_o_ddot: object
    q_f: object
    q_f_dot: object
    q_f_ddot: object


class RegraspProblem:
    """Precomputed data and the evaluation of every constraint for one regrasp.

    ``evaluate(z)`` works on floats and on :class:`Dual` z (exact Jacobians).
    """

    def __init__(self, r_init, r_goal, *, params: PinchGraspParams, arm: Arm3R,
                 config: PlannerConfig):
        self.params = params
        self.arm = arm
        self.config = config
        self.r_init = as_float_array("r_init", r_init, (3,))
        self.r_goal = as_float_array("r_goal", r_goal, (3,)).copy()  # its angle is wrapped
        self.pinch = PinchGrasp(params)
        self._check_grasp("r_init", self.r_init)
        self._check_grasp("r_goal", self.r_goal)
        delta = self.r_goal - self.r_init
        delta[2] = wrap_angle(delta[2])  # shortest rotation
        # The goal angle is taken as its equivalent nearest r_init (e.g. 540 deg -> 180 deg
        # from 164 deg), so the plan, its validation and the reported goal agree.
        self.r_goal[2] = self.r_init[2] + delta[2]
        self.delta = delta
        tol_p, tol_th = config.min_regrasp
        if np.hypot(delta[0], delta[1]) < tol_p and abs(delta[2]) < tol_th:
            raise ValueError(
                f"r_goal - r_init = [{delta[0]:.2e} m, {delta[1]:.2e} m, "
                f"{math.degrees(delta[2]):.3f} deg] breaks 'a regrasp of at least {tol_p:g} m or "
                f"{math.degrees(tol_th):g} deg': the grasp is already at the goal, nothing to plan"
            )
        # Sticking-phase sample points and the grasp limit surfaces in body axes.
        self.s_stick = np.linspace(0.0, 1.0, config.n_stick_samples)
        self.gls_init = self.pinch.grasp_limit_surface(self.r_init[:2])
        self.gls_goal = self.pinch.grasp_limit_surface(self.r_goal[:2])
        # Sliding phase: nodes, quadrature and the body-axes frictional wrench w^B(tau).
        self.tau, self.S = chebyshev_integration_matrix(config.n_slide_nodes)
        tau = self.tau
        bulge = np.array([config.slide_bulge[0], config.slide_bulge[1], 0.0])
        self.sigma, self.r_B = _slide_path(self.r_init, delta, bulge, tau, config.slide_warp)
        self.sigma_d, self.sigma_dd = _progress_derivatives(tau, config.slide_warp)
        # d r^B / d tau = sigma_d * path_dir, d2 r^B / d tau2 = sigma_dd * path_dir +
        # sigma_d^2 * path_dir', with path_dir = delta + 4 (1 - 2 sigma) b.
        self.path_dir = delta[None] + (4.0 * (1.0 - 2.0 * self.sigma))[:, None] * bulge
        self.path_dir_d = np.broadcast_to(-8.0 * bulge, (len(tau), 3))
        # So d r^B / d tau and d2 r^B / d tau2 at the nodes (constants; / T2, / T2^2 give
        # the relative velocity and acceleration).
        self.r_B_d = self.sigma_d[:, None] * self.path_dir
        self.r_B_dd = (self.sigma_dd[:, None] * self.path_dir
                       + (self.sigma_d**2)[:, None] * self.path_dir_d)
        if np.any(bulge):
            self._check_path(bulge)
        self.onset_nodes = np.nonzero(self.tau <= 0.25 + 1e-12)[0]
        self.gls_onset = [self.pinch.grasp_limit_surface(self.r_B[i, :2]) for i in self.onset_nodes]
        # All gauges of one evaluation in one batched Newton solve: rows of phase 1 (the
        # GLS at r_init), phase 3 (at r_goal) and the onset nodes (one GLS each).
        n_s, n_on = config.n_stick_samples, len(self.onset_nodes)
        self.gauge_rows = GaugeRows(
            [self.gls_init, self.gls_goal] + self.gls_onset,
            [0] * n_s + [1] * n_s + list(range(2, 2 + n_on)))
        # The relative velocity's body-axes direction along the path (Gamma is
        # 0-homogeneous, so the speed sigma_d / T2 does not matter).
        f_finger = self.pinch.friction_wrench(self.r_B[:, :2], self.path_dir)  # F+, body axes
        x, y = self.r_B[:, 0], self.r_B[:, 1]
        self.w_body = np.stack(
            [f_finger[:, 0], f_finger[:, 1],
             f_finger[:, 2] - y * f_finger[:, 0] + x * f_finger[:, 1]],
            axis=1,
        )
        inertia = params.object_inertia
        self.wz1 = self.S @ self.w_body[:, 2] / inertia  # int theta_ddot d tau (per T2)
        self.wz2 = self.S @ self.wz1
        self.g_over_m = params.gravity_wrench[:2] / params.object_mass
        # ([z, s] bytes, robustify's result) of the robust solve run from an early-stopped
        # first solve (see _finish_early).
        self._robust_from_early = None
        self._check_reach()

    def _check_reach(self):
        """Refuse, before any solve, a rotation the arm's joint rates cannot drive.

        The hand turns at theta_f_dot = q1_dot + q4_dot + q6_dot (planar 3R), so
        |theta_f_dot| <= W = limit_scale (v1 + v4 + v6) (Table 4.1). Mid-slide
        (tau = 1/2) theta_f_dot = omega_1 + T2 A + 1.5 dtheta / T2 with omega_1 the rate
        at T1 (|omega_1| <= W, the grasp is stuck there), A = int_0^1/2 theta_o_ddot d tau
        / T2 the known friction spin of the object (Eq. 4.13 in body axes) and 1.5 dtheta /
        T2 the peak relative rate of sigma. When A and dtheta have the same sign, the
        last two terms add to at least 2 sqrt(1.5 A dtheta) for every T2, so
        1.5 A dtheta <= W^2 is necessary.
        """
        lim = self.arm.limits
        rate = self.config.limit_scale * float(np.sum(np.minimum(lim.velocity_max,
                                                                 -lim.velocity_min)))
        spin = float(np.interp(0.5, self.tau, self.wz1))
        need = 1.5 * spin * float(self.delta[2])
        if need > rate * rate:
            raise ValueError(
                f"r_goal - r_init rotates by {math.degrees(self.delta[2]):.1f} deg: mid-slide "
                f"the hand must turn at >= {2 * math.sqrt(need):.2f} rad/s more than at T1, "
                f"beyond twice the joint_velocity limit of the hand's rotation (joints 1 + 4 + "
                f"6: {self.config.limit_scale:g} x {rate / self.config.limit_scale:g} rad/s)"
            )

    def _check_path(self, bulge):
        """Refuse a slide_bulge whose detour leaves the allowed grasps (gamma_max, pad on
        the plate) anywhere along the sliding path, or nearly stops the relative motion
        inside the slide (checked on 41 points).

        The relative twist's direction is delta + 4 (1 - 2 sigma) b; a bulge along a
        rotation-free delta can cancel it mid-slide, where the contact would stick
        again. Its size is measured with the angle scaled by the pad radius (the
        speed of the pad's rim); below MIN_PATH_SPEED_FRACTION of delta's it is refused.
        """
        _, path = _slide_path(self.r_init, self.delta, bulge, np.linspace(0.0, 1.0, 41))
        # |delta + 4 u b| (scaled) over u = 1 - 2 sigma in [-1, 1]: least at u* (closed form).
        scale = np.array([1.0, 1.0, self.params.patch_radius])
        d, b = self.delta * scale, bulge * scale
        u = float(np.clip(-(d @ b) / (4.0 * (b @ b)), -1.0, 1.0))
        fraction = float(np.linalg.norm(d + 4.0 * u * b) / np.linalg.norm(d))
        if fraction < MIN_PATH_SPEED_FRACTION:
            sigma_low = 0.5 * (1.0 - u)
            raise ValueError(
                f"slide_bulge = [{bulge[0] * 1e3:.1f} mm, {bulge[1] * 1e3:.1f} mm] nearly stops "
                f"the relative motion at sigma = {sigma_low:.2f} (its direction's size falls "
                f"to {fraction:.2f} of the straight path's, limit {MIN_PATH_SPEED_FRACTION:g}): "
                "the contact would stick mid-slide")
        for r in path:
            try:
                self._check_grasp("slide path point", r)
            except ValueError as err:
                raise ValueError(
                    f"slide_bulge = [{bulge[0] * 1e3:.1f} mm, {bulge[1] * 1e3:.1f} mm] takes the "
                    f"sliding path off the allowed grasps: {err}") from None

    def _check_grasp(self, name, r):
        gamma = float(np.hypot(r[0], r[1]))
        if gamma > self.pinch.gamma_max:
            raise ValueError(
                f"{name} = [{r[0]:.4f} m, {r[1]:.4f} m, {math.degrees(r[2]):.1f} deg] puts the "
                f"finger at gamma = {gamma:.4f} m, beyond gamma_max = {self.pinch.gamma_max:.4f} m "
                "(Eq. B.12): the pinch would drop the object"
            )
        lx, ly = 0.5 * self.params.object_size
        if abs(r[0]) > lx or abs(r[1]) > ly:
            raise ValueError(
                f"{name} = [{r[0]:.4f} m, {r[1]:.4f} m] puts the finger centre outside the "
                f"{2 * lx:.3f} m x {2 * ly:.3f} m object (|x| <= {lx:g}, |y| <= {ly:g})"
            )
        check_pad_on_plate(f"{name} = [{r[0]:.4f} m, {r[1]:.4f} m]", r[0], r[1],
                           self.params.patch_radius, self.params.object_size)

    # -- the motion -------------------------------------------------------------------
    @staticmethod
    def unpack(z):
        return z[0], z[1], z[2], z[3:6], z[6:9], z[9:12], z[12:15]

    def motion(self, z, *, s_stick=None, tau=None):
        """Object and hand motion of the three phases at the sample points.

        Returns three :class:`PhaseSamples`. ``s_stick`` / ``tau`` override the sample
        points (floats only for ``tau``: it re-interpolates the sliding phase).
        """
        t1, t2, t3, q0, q1, v1, q_end = self.unpack(z)
        s = self.s_stick if s_stick is None else s_stick
        zero = q0 * 0.0
        # Phase 1 (sticking).
        qo1, qod1, qodd1 = _cubic_segment(q0, zero, q1, v1, t1, s)
        qf1, qfd1, qfdd1 = self._attached(qo1, qod1, qodd1, self.r_init)
        # Phase 2 (sliding): object by quadrature of the known body-axes wrench.
        theta = q1[2] + v1[2] * t2 * self.tau + t2 * t2 * self.wz2
        theta_d = v1[2] + t2 * self.wz1
        theta_dd = Dual.constant(self.w_body[:, 2] / self.params.object_inertia, z.n) if isinstance(
            z, Dual) else self.w_body[:, 2] / self.params.object_inertia
        c, sn = np.cos(theta), np.sin(theta)
        m = self.params.object_mass
        ax = (c * self.w_body[:, 0] - sn * self.w_body[:, 1]) / m + self.g_over_m[0]
        ay = (sn * self.w_body[:, 0] + c * self.w_body[:, 1]) / m + self.g_over_m[1]
        acc = stack([ax, ay], axis=-1) if isinstance(z, Dual) else np.stack([ax, ay], axis=-1)
        int1 = const_matmul(self.S, acc)
        int2 = const_matmul(self.S, int1)
        ones = np.ones_like(self.tau)
        pos = _outer(ones, q1[0:2]) + _outer(self.tau, v1[0:2]) * t2 + int2 * (t2 * t2)
        vel = _outer(np.ones_like(self.tau), v1[0:2]) + int1 * t2
        if isinstance(z, Dual):
            qo2 = stack([pos[:, 0], pos[:, 1], theta], axis=-1)
            qod2 = stack([vel[:, 0], vel[:, 1], theta_d], axis=-1)
            qodd2 = stack([acc[:, 0], acc[:, 1], theta_dd], axis=-1)
        else:
            qo2 = np.column_stack([pos, theta])
            qod2 = np.column_stack([vel, theta_d])
            qodd2 = np.column_stack([acc, theta_dd])
        r_B_d, r_B_dd = self.r_B_d, self.r_B_dd
        if isinstance(t2, Dual):
            rel_d, rel_dd = _scale_rows(r_B_d, 1.0 / t2), _scale_rows(r_B_dd, 1.0 / (t2 * t2))
        else:
            rel_d, rel_dd = r_B_d / t2, r_B_dd / (t2 * t2)
        r_f, r_f_d, r_f_dd = relative_to_world(
            self.r_B, rel_d, rel_dd, qo2[:, 2], qod2[:, 2], qodd2[:, 2])
        qf2, qfd2, qfdd2 = qo2 + r_f, qod2 + r_f_d, qodd2 + r_f_dd
        # Phase 3 (sticking) from the end of sliding to rest at q_o(T_total).
        q2_end, v2_end = qo2[-1], qod2[-1]
        qo3, qod3, qodd3 = _cubic_segment(q2_end, v2_end, q_end, zero, t3, s)
        qf3, qfd3, qfdd3 = self._attached(qo3, qod3, qodd3, self.r_goal)
        tv = [float(_val(t1)), float(_val(t2)), float(_val(t3))]
        times = (s * tv[0], tv[0] + self.tau * tv[1], tv[0] + tv[1] + s * tv[2])
        return (
            PhaseSamples(times[0], qo1, qod1, qodd1, qf1, qfd1, qfdd1),
            PhaseSamples(times[1], qo2, qod2, qodd2, qf2, qfd2, qfdd2),
            PhaseSamples(times[2], qo3, qod3, qodd3, qf3, qfd3, qfdd3),
        )

    def _attached(self, q_o, q_o_dot, q_o_ddot, r_B):
        """Finger motion rigidly attached to the object at relative pose r_B (Eqs. 4.18-4.20
        with r^B constant: r_f = T r, r_f_dot = thd T' r, r_f_ddot = -thd^2 T r + thdd T' r)."""
        px, py, dpx, dpy = _rotated(r_B, q_o[..., 2])
        w, a = q_o_dot[..., 2], q_o_ddot[..., 2]
        w2 = w * w
        r_f = _stack_cols(px, py, 0.0 * w + r_B[..., 2])
        r_f_d = _stack_cols(w * dpx, w * dpy, 0.0 * w)
        r_f_dd = _stack_cols(a * dpx - w2 * px, a * dpy - w2 * py, 0.0 * w)
        return q_o + r_f, q_o_dot + r_f_d, q_o_ddot + r_f_dd

    def required_wrench_body(self, samples: PhaseSamples):
        """M q_o_ddot - g rotated into body axes (Eq. 4.13)."""
        p = self.params
        fx = p.object_mass * samples.q_o_ddot[..., 0] - p.gravity_wrench[0]
        fy = p.object_mass * samples.q_o_ddot[..., 1] - p.gravity_wrench[1]
        fz = p.object_inertia * samples.q_o_ddot[..., 2] - p.gravity_wrench[2]
        c, s = np.cos(samples.q_o[..., 2]), np.sin(samples.q_o[..., 2])
        items = [c * fx + s * fy, -s * fx + c * fy, fz]
        return stack(items, axis=-1) if isinstance(fx, Dual) else np.stack(items, axis=-1)

    def _raw(self, x) -> dict:
        """The quantities every constraint is made of, at x = [z (15), s(, m)]: gauges of
        the required wrenches (Eq. 4.12-4.13), the elbow cosine (reach) and the joint
        motion at all samples. Works on floats and Duals."""
        z = x[:15]
        ph1, ph2, ph3 = self.motion(z)
        # Required wrenches of both sticking phases and of the onset nodes, one gauge solve.
        wrenches = _concat([self.required_wrench_body(ph1), self.required_wrench_body(ph3),
                            self._onset_wrench(ph2)])
        pose = _concat([ph1.q_f, ph2.q_f, ph3.q_f])
        pose_d = _concat([ph1.q_f_dot, ph2.q_f_dot, ph3.q_f_dot])
        pose_dd = _concat([ph1.q_f_ddot, ph2.q_f_ddot, ph3.q_f_ddot])
        return {
            "gauge": _batched_gauge(self.gauge_rows, wrenches),
            "elbow_cosine": self.arm.elbow_cosine(pose),
            "joints": self.arm.joint_motion(pose, pose_d, pose_dd, clip=True),
        }

    def constraints(self, x, *, raw: dict | None = None) -> dict:
        """Named constraint values at x = [z (15), s], each an array that must be >= 0.

        s is the fraction of the Table 4.1 velocity and acceleration limits the motion may
        use; those constraints read s lim_min <= value <= s lim_max, normalised by the
        limit. Works on floats and Duals.
        """
        util = x[15]
        margin = x[16] if len(x) > 16 else self.config.slip_margin
        raw = self._raw(x) if raw is None else raw
        gauge = raw["gauge"]
        n_s = self.config.n_stick_samples
        keep = 1.0 - self.config.stick_margin
        out = {
            "stick_phase1": keep - gauge[:n_s],
            "stick_phase3": keep - gauge[n_s:2 * n_s],
            "slip_onset": gauge[2 * n_s:] - (1.0 + margin),
        }
        cmax = math.cos(self.arm.min_elbow_angle)
        c2 = raw["elbow_cosine"]
        out["workspace"] = _concat([(cmax - c2).reshape(-1), (c2 + cmax).reshape(-1)])
        motion = raw["joints"]
        lim = self.arm.limits
        q = motion.q
        pm = self.config.position_margin
        out["joint_position"] = _concat([
            (q - (lim.position_min + pm)).reshape(-1), ((lim.position_max - pm) - q).reshape(-1)])
        for name, value, low, high in (
            ("joint_velocity", motion.qd, lim.velocity_min, lim.velocity_max),
            ("joint_acceleration", motion.qdd, lim.acceleration_min, lim.acceleration_max),
        ):
            upper = (high * util - value) / high
            lower = (value - low * util) / (-low)
            out[name] = _concat([upper.reshape(-1), lower.reshape(-1)])
        return out

    def program_rows(self, x) -> dict:
        """The constraints as MathematicalProgram rows: name -> (value, lower, upper).

        The same sets as :meth:`constraints` with fewer rows: the joint positions and the
        elbow cosine get two-sided constant bounds (one row per sample instead of two),
        and symmetric rate limits |value| <= s lim read s^2 - (value / lim)^2 >= 0 (one
        row; equivalent for s >= 0, which the bounds on s keep).
        """
        raw = self._raw(x)
        full = self.constraints(x, raw=raw)
        inf = np.inf
        rows = {}
        for name in ("stick_phase1", "stick_phase3", "slip_onset"):
            v = full[name]
            rows[name] = (v, np.zeros(v.shape), np.full(v.shape, inf))
        cmax = math.cos(self.arm.min_elbow_angle)
        c2 = raw["elbow_cosine"].reshape(-1)
        rows["workspace"] = (c2, np.full(c2.shape, -cmax), np.full(c2.shape, cmax))
        motion = raw["joints"]
        lim = self.arm.limits
        pm = self.config.position_margin
        q = motion.q
        n = _val(q).shape[0]
        rows["joint_position"] = (q.reshape(-1), np.tile(lim.position_min + pm, n),
                                  np.tile(lim.position_max - pm, n))
        util = x[15]
        for name, value, low, high in (
            ("joint_velocity", motion.qd, lim.velocity_min, lim.velocity_max),
            ("joint_acceleration", motion.qdd, lim.acceleration_min, lim.acceleration_max),
        ):
            if self.config.squared_rate_rows and np.allclose(-low, high):
                r = value * (1.0 / high)
                v = (util * util - r * r).reshape(-1)
            else:
                v = full[name]
            rows[name] = (v, np.zeros(v.shape), np.full(v.shape, inf))
        return rows

    def _onset_wrench(self, ph2: PhaseSamples):
        """Body-axes wrench that sticking would need at the onset nodes (first quarter of
        the slide) for the planned hand motion (Eq. 4.13 with the object rigidly attached
        at r^B(tau): theta_o = theta_f - theta_r, CM acceleration from Eq. 4.20)."""
        idx = self.onset_nodes
        r_B = self.r_B[idx]
        q_f, qdd_f = ph2.q_f[idx], ph2.q_f_ddot[idx]
        qd_w = ph2.q_f_dot[idx][:, 2]
        theta = q_f[:, 2] - r_B[:, 2]
        px, py, dpx, dpy = _rotated(r_B, theta)
        w2 = qd_w * qd_w
        a = qdd_f[:, 2]
        qdd_o = _stack_cols(qdd_f[:, 0] - (a * dpx - w2 * px), qdd_f[:, 1] - (a * dpy - w2 * py),
                            a)
        samples = PhaseSamples(np.zeros(len(idx)), _stack_cols(q_f[:, 0], q_f[:, 1], theta),
                               None, qdd_o, None, None, None)
        return self.required_wrench_body(samples)

    def utilisation(self, z) -> float:
        """Largest |joint velocity or acceleration| / limit over the samples (floats)."""
        ph = self.motion(np.asarray(z, dtype=float))
        pose = np.concatenate([p.q_f for p in ph])
        pose_d = np.concatenate([p.q_f_dot for p in ph])
        pose_dd = np.concatenate([p.q_f_ddot for p in ph])
        return _utilisation(self.arm.joint_motion(pose, pose_d, pose_dd, clip=True),
                            self.arm.limits)

    # -- heuristic initial guess -------------------------------------------------------
    def spin_guess(self, *, omega: float, t2: float, theta1: float, centre) -> np.ndarray:
        """One candidate of the heuristic initial guess (see :meth:`initial_guess`).

        The object spins at ``omega`` through the slide; with the body-fixed friction
        acceleration a^B its centre then circles ``centre`` at radius |a| / omega^2.
        """
        cfg = self.config
        p = self.params
        w_mid = self.w_body[len(self.tau) // 2]
        a_body = w_mid[:2] / p.object_mass
        alpha = w_mid[2] / p.object_inertia

        def rot(theta):
            c, s = math.cos(theta), math.sin(theta)
            return np.array([[c, -s], [s, c]])

        def state(theta, rate):
            # Circle kinematics p = c - R(theta) a / w^2, pdot = -(1/w) J R(theta) a.
            ra = rot(theta) @ a_body
            pos = np.asarray(centre, float) - ra / rate**2
            vel = -np.array([-ra[1], ra[0]]) / rate
            return np.array([pos[0], pos[1], theta]), np.array([vel[0], vel[1], rate])

        omega1 = omega - 0.5 * alpha * t2  # so the mid-slide rate is omega
        q1, v1 = state(theta1, omega1)
        theta2 = theta1 + omega1 * t2 + 0.5 * alpha * t2 * t2
        q2, v2 = state(theta2, omega1 + alpha * t2)
        a_stick = cfg.guess_stick_fraction * self.pinch.max_friction_force / p.object_mass
        alpha_stick = cfg.guess_stick_fraction * cfg.guess_spin_acceleration
        t1 = max(1.5 * abs(v1[2]) / alpha_stick, 1.5 * float(np.hypot(v1[0], v1[1])) / a_stick,
                 4 * cfg.min_phase_time)
        t3 = max(1.5 * abs(v2[2]) / alpha_stick, 1.5 * float(np.hypot(v2[0], v2[1])) / a_stick,
                 4 * cfg.min_phase_time)
        q0 = q1 - 0.5 * v1 * t1
        q_end = q2 + 0.5 * v2 * t3
        times = np.clip([t1, t2, t3], cfg.min_phase_time, cfg.max_phase_time)
        return np.concatenate([times, q0, q1, v1, q_end])

    def push_guess(self, *, t2: float, theta1: float, centre) -> np.ndarray:
        """A candidate without spin for short slides (small corrections): the object's
        velocity turns from -a T2 / 2 to +a T2 / 2 under the friction acceleration a
        (Eq. 4.13 in body axes at mid-slide, held in world axes at angle theta1), so it
        moves little; the sticking phases speed up from and slow down to rest within
        guess_stick_fraction of the friction capacity."""
        cfg = self.config
        p = self.params
        w_mid = self.w_body[len(self.tau) // 2]
        c, s = math.cos(theta1), math.sin(theta1)
        a = np.array([c * w_mid[0] - s * w_mid[1], s * w_mid[0] + c * w_mid[1]]) / p.object_mass
        alpha = w_mid[2] / p.object_inertia
        v1 = np.array([-0.5 * a[0] * t2, -0.5 * a[1] * t2, -0.5 * alpha * t2])
        v2 = -v1
        q1 = np.array([centre[0], centre[1], theta1])
        q2 = q1 + v1 * t2 + 0.5 * np.array([a[0], a[1], alpha]) * t2 * t2
        a_stick = cfg.guess_stick_fraction * self.pinch.max_friction_force / p.object_mass
        alpha_stick = cfg.guess_stick_fraction * cfg.guess_spin_acceleration
        t1 = max(1.5 * abs(v1[2]) / alpha_stick, 1.5 * float(np.hypot(v1[0], v1[1])) / a_stick,
                 4 * cfg.min_phase_time)
        t3 = t1
        q0 = q1 - 0.5 * v1 * t1
        q_end = q2 + 0.5 * v2 * t3
        times = np.clip([t1, t2, t3], cfg.min_phase_time, cfg.max_phase_time)
        return np.concatenate([times, q0, q1, v1, q_end])

    def candidate_guesses(self) -> list:
        """Spin-template candidates over rate, slide time and phase, and push candidates
        over guess_push_slide_times and phase (see initial_guess)."""
        cfg = self.config
        out = [self.push_guess(t2=t2, theta1=theta1, centre=cfg.guess_spin_centre)
               for t2 in cfg.guess_push_slide_times
               for theta1 in np.linspace(0.0, 2 * math.pi, 4, endpoint=False)]
        for omega in cfg.guess_spin_rates:
            for sign in (1.0, -1.0):
                for t2 in cfg.guess_slide_times:
                    for theta1 in np.linspace(0.0, 2 * math.pi, 4, endpoint=False):
                        out.append(self.spin_guess(omega=sign * omega, t2=t2, theta1=theta1,
                                                   centre=cfg.guess_spin_centre))
        return out

    def violation(self, z) -> float:
        """Guess score: summed violations of the hard constraints plus the utilisation."""
        x = np.concatenate([np.asarray(z, float), [1.0]])
        raw = self._raw(x)
        util = _utilisation(raw["joints"], self.arm.limits)
        if not np.isfinite(util):
            return np.inf
        total = util
        values = self.constraints(x, raw=raw)
        for name in ("stick_phase1", "stick_phase3", "slip_onset", "workspace",
                     "joint_position"):
            total += 10.0 * float(np.sum(np.maximum(0.0, -values[name])))
        return total

    def initial_guess(self, *, count: int = 1):
        """The heuristic initial guess of the 15 design variables (documented heuristics).

        While sliding, friction accelerates the object by a = w^B / M, a known direction in
        body axes (|a| ~ mu (|f_N1| + f_N2) / m ~ 15 m/s^2 for Table 4.2). Held in one
        world direction for the whole slide, that would change the object's (and hand's)
        velocity by |a| T2, more than the WAM can give. So the guess spins the object:
        at rate omega the body-fixed acceleration turns with it and the centre of mass
        only circles a point at radius |a| / omega^2 with speed |a| / |omega|
        (:meth:`spin_guess`). The sticking phases spin up from rest and back down within
        guess_stick_fraction of the friction capacity (linear) and of
        guess_spin_acceleration (angular), like the 1-DOF template's first and last
        phases (Sec. 4.1.3). Candidates over guess_spin_rates (both senses),
        guess_slide_times and four spin phases are scored by constraint violation plus
        rate-limit utilisation. A short slide needs no spin: the push candidates
        (:meth:`push_guess`) hold the friction acceleration in one direction for
        guess_push_slide_times. The starts alternate between the best of each family,
        push first for regrasps smaller than ``push_first_below`` or whose best push
        guess scores ``push_first_score_ratio`` times lower than the best spin guess,
        spin first otherwise.
        """
        cfg = self.config
        n_push = len(cfg.guess_push_slide_times) * 4
        families = ([], [])  # (push, spin)
        candidates = self.candidate_guesses()
        if cfg.evaluator == "jax" and not cfg.squared_rate_rows:
            scores = _jax_rows(self).scores(np.array(candidates))  # all in one call
        else:
            scores = [self.violation(z) for z in candidates]
        for k, (z, score) in enumerate(zip(candidates, scores)):
            score = float(score)
            if np.isfinite(score):
                families[0 if k < n_push else 1].append((score, k, z))
        for family in families:
            family.sort(key=lambda item: item[:2])
        push_first = (math.hypot(self.delta[0], self.delta[1]) < cfg.push_first_below[0]
                      and abs(self.delta[2]) < cfg.push_first_below[1])
        if cfg.push_first_score_ratio > 0 and families[0]:
            push_first |= (not families[1] or families[0][0][0] * cfg.push_first_score_ratio
                           <= families[1][0][0])
        first, second = families if push_first else families[::-1]
        order = []
        for i in range(max(len(first), len(second))):
            order += [item for item in (first[i:i + 1] + second[i:i + 1])]
        if not order:
            raise ValueError("no heuristic initial guess has finite constraint values")
        if count == 1:
            return order[0][2]
        return [z for _, _, z in order[:count]]


def _val(x):
    return x.val if isinstance(x, Dual) else x


def _jax_rows(problem: RegraspProblem):
    """The problem's compiled rows (planning.pinch.jax_rows.JaxRows), built once."""
    rows = getattr(problem, "_jax_rows_cache", None)
    if rows is None:
        from planning.pinch.jax_rows import JaxRows

        rows = problem._jax_rows_cache = JaxRows(problem)
    return rows


def _row(x):
    """(3,) -> (1, 3) for floats or Duals."""
    return x.reshape(1, 3) if isinstance(x, Dual) else np.asarray(x).reshape(1, 3)


def _stack3(a, b, c):
    if any(isinstance(v, Dual) for v in (a, b, c)):
        return stack([a, b, c], axis=-1)
    return np.array([a, b, c], dtype=float)


def _scale_rows(rows, factor: Dual):
    """Constant rows (m, 3) times a scalar Dual."""
    return Dual(rows * factor.val, rows[..., None] * factor.grad)


def _concat(items):
    if isinstance(items[0], Dual):
        return Dual(np.concatenate([x.val for x in items]), np.concatenate([x.grad for x in items]))
    return np.concatenate(items)


def _utilisation(m, lim) -> float:
    """Largest joint velocity or acceleration / its Table 4.1 limit (float motion)."""
    ratios = [m.qd / lim.velocity_max, m.qd / lim.velocity_min,
              m.qdd / lim.acceleration_max, m.qdd / lim.acceleration_min]
    return float(np.max(np.concatenate(ratios)))


def _rotated(r_B, theta):
    """T(theta) r and dT/dtheta r for constant r_B (..., 3): (px, py, dpx, dpy)."""
    c, sn = np.cos(theta), np.sin(theta)
    x, y = r_B[..., 0], r_B[..., 1]
    px, py = c * x - sn * y, sn * x + c * y
    return px, py, -py, px


def _stack_cols(a, b, c):
    if any(isinstance(v, Dual) for v in (a, b, c)):
        return stack([a, b, c], axis=-1)
    return np.stack([a, b, c], axis=-1)


def _batched_gauge(rows: GaugeRows, wrench):
    """Gauges of wrench rows (float or Dual) with per-row surfaces; derivative u* . dw."""
    gauge, normal = rows.solve(_val(wrench))
    if isinstance(wrench, Dual):
        return Dual(gauge, np.einsum("mi,mij->mj", normal, wrench.grad))
    return gauge


def _gauge(gls: GraspLimitSurface, wrench):
    """Gauge of wrench rows (float or Dual); derivative u* . d wrench (envelope theorem)."""
    values = _val(wrench)
    result = gls.solve_gauge(values)
    if isinstance(wrench, Dual):
        grad = np.einsum("mi,mij->mj", result.normal, wrench.grad)
        return Dual(result.gauge, grad)
    return result.gauge


# -- MathematicalProgram wrapper --------------------------------------------------------


class _EarlyStop(Exception):
    """Raised from the solver callback to end a first solve early (Drake re-raises it as
    a RuntimeError once SNOPT has returned; the point is in _Evaluator.stop_point)."""


class _Evaluator:
    """Caches one evaluation of all constraints per decision-variable value: the Dual
    rows of :meth:`RegraspProblem.program_rows`, or (``evaluator: jax``) the same rows
    compiled by :mod:`planning.pinch.jax_rows`, split into the same named groups."""

    def __init__(self, problem: RegraspProblem):
        self.problem = problem
        self._key = None
        self._values = None
        self.evaluations = 0
        self._jax = None
        self._layout = None  # (name, start, stop, lower, upper) of each group
        # Early stop of a first solve (PlannerConfig.early_stop_tolerance): armed with the
        # tolerance, the first new point [z, s] within it and within the limits is kept
        # in stop_point and the solve is ended by raising _EarlyStop from the callback.
        self.stop_tolerance = 0.0
        self.stop_point = None
        self.stop_reason = ""
        # Robust solve (PlannerConfig.robust_keep_best): armed with a tolerance, the point
        # [z, s, m] with the largest m among those within it and within the limits.
        self.keep_tolerance = 0.0
        self.best_point = None
        self.best_excess = math.inf
        self.keep_stop_margin = math.inf  # ... and it ends the solve at a margin this large

    def values(self, z_float: np.ndarray) -> dict:
        """name -> (Dual value, lower, upper) of the program rows at z_float."""
        key = z_float.tobytes()
        if key != self._key:
            self._values = self._evaluate(z_float)
            self._key = key
            self.evaluations += 1
            if self.stop_tolerance > 0 and self.stop_point is None:
                self._check_stop(z_float)
            if self.keep_tolerance > 0:
                self._keep_best(z_float)
        return self._values

    def _excess(self, z_float: np.ndarray, size: int) -> float:
        """The worst row's excess at this point of a program of ``size`` variables (the
        rows just evaluated), or inf when the point is not a candidate: another program,
        s above limit_scale or a phase time outside its bounds."""
        cfg = self.problem.config
        if z_float.shape[0] != size or not z_float[15] <= cfg.limit_scale:
            return math.inf
        times = z_float[:3]
        if np.any(times < cfg.min_phase_time) or np.any(times > cfg.max_phase_time):
            return math.inf
        return max(0.0, *_row_excess(self._values).values())

    def _keep_best(self, z_float: np.ndarray) -> None:
        if (z_float.shape[0] == 17 and self.best_point is not None
                and not z_float[16] > self.best_point[16]):
            return
        worst = self._excess(z_float, 17)
        if worst <= self.keep_tolerance:
            self.best_point, self.best_excess = np.array(z_float), worst
            if z_float[16] >= self.keep_stop_margin:
                # The margin is at its upper bound: nothing left to gain (but time).
                self.stop_point = self.best_point
                self.stop_reason = (f"m = {z_float[16]:.3f} at its bound with the rows "
                                    f"within {worst:.1e} of theirs")
                raise _EarlyStop(self.stop_reason)

    def _check_stop(self, z_float: np.ndarray) -> None:
        worst = self._excess(z_float, 16)
        if worst <= self.stop_tolerance:
            self.stop_point = np.array(z_float)
            self.stop_reason = f"rows within {worst:.1e} of their bounds at s = {z_float[15]:.3f}"
            raise _EarlyStop(self.stop_reason)

    def _evaluate(self, z_float: np.ndarray) -> dict:
        problem = self.problem
        if problem.config.evaluator != "jax" or problem.config.squared_rate_rows:
            return problem.program_rows(seed(z_float))
        if self._layout is None:
            # The bounds and group sizes once from the Dual rows (constants of the
            # problem), then every evaluation compiled.
            rows = problem.program_rows(seed(z_float))
            layout, start = [], 0
            for name in CONSTRAINT_NAMES:
                value, lower, upper = rows[name]
                stop = start + value.val.shape[0]
                layout.append((name, start, stop, lower, upper))
                start = stop
            self._layout = layout
            self._jax = _jax_rows(problem)
            return rows
        val, jac = self._jax.rows_and_jacobian(z_float)
        return {name: (Dual(val[a:b], jac[a:b]), lower, upper)
                for name, a, b, lower, upper in self._layout}

    def make(self, names):
        """One constraint of the rows of the groups ``names``, in that order."""
        def constraint(z):
            if z.dtype == object:
                zv = ExtractValue(z).ravel()
                dz = ExtractGradient(z)
                rows = self.values(zv)
                val = np.concatenate([rows[n][0].val for n in names])
                grad = np.concatenate([rows[n][0].grad for n in names])
                return InitializeAutoDiff(val, grad @ dz)
            rows = self.values(np.asarray(z, dtype=float))
            return np.concatenate([rows[n][0].val for n in names])

        return constraint


def _objective_weights(problem: RegraspProblem, robust: bool = False) -> np.ndarray:
    """Linear cost c . x: time_weight per second of motion plus the utilisation s
    (first solve, x = [z, s]) or minus the slip margin m (robust solve, x = [z, s, m])."""
    c = np.zeros(17 if robust else 16)
    c[:3] = problem.config.time_weight
    if robust:
        c[16] = -1.0
    else:
        c[15] = 1.0
    return c


def _variable_bounds(problem: RegraspProblem, robust: bool, margin_cap: float | None = None):
    """Bounds of x = [z, s] (first solve) or [z, s, m] (robust solve; m <= margin_cap when
    given, else max_slip_margin)."""
    cfg = problem.config
    low = np.full(17 if robust else 16, -np.inf)
    high = np.full_like(low, np.inf)
    low[:3], high[:3] = cfg.min_phase_time, cfg.max_phase_time
    if robust:
        low[15], high[15] = 0.0, cfg.limit_scale
        low[16], high[16] = cfg.slip_margin, (
            cfg.max_slip_margin if margin_cap is None else margin_cap)
    else:
        low[15] = cfg.utilisation_floor
    return low, high


def _start(problem: RegraspProblem, guess: np.ndarray) -> np.ndarray:
    util = problem.utilisation(guess)
    floor = problem.config.utilisation_floor
    s0 = min(max(util, 0.05, floor), 1e3) if np.isfinite(util) else 1e3
    return np.concatenate([guess, [s0]])


def _build_program(problem: RegraspProblem, x0: np.ndarray, robust: bool = False,
                   margin_cap: float | None = None, polish: bool = False):
    cfg = problem.config
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(15, "z")
    util = prog.NewContinuousVariables(1, "s")
    xs = np.concatenate([x, util])
    if robust:
        xs = np.concatenate([xs, prog.NewContinuousVariables(1, "m")])
    low, high = _variable_bounds(problem, robust, margin_cap)
    prog.AddBoundingBoxConstraint(low[:3], high[:3], x[:3]).evaluator(
    ).set_description("phase_time_bounds")
    prog.AddBoundingBoxConstraint(low[15:], high[15:], xs[15:]).evaluator(
    ).set_description("utilisation_and_margin_bounds")
    evaluator = _Evaluator(problem)
    rows = evaluator.values(np.asarray(x0, float))
    if cfg.merged_constraints:
        lower = np.concatenate([rows[n][1] for n in CONSTRAINT_NAMES])
        upper = np.concatenate([rows[n][2] for n in CONSTRAINT_NAMES])
        binding = prog.AddConstraint(evaluator.make(CONSTRAINT_NAMES), lower, upper, xs,
                                     description="regrasp_rows")
        binding.evaluator().set_description("regrasp_rows")
    else:
        for name in CONSTRAINT_NAMES:
            _, lower, upper = rows[name]
            binding = prog.AddConstraint(evaluator.make((name,)), lower, upper, xs,
                                         description=name)
            binding.evaluator().set_description(name)
    if not polish:  # polish: a feasibility problem (no cost), see robustify
        prog.AddLinearCost(_objective_weights(problem, robust), 0.0, xs)
    if cfg.regularisation > 0:
        scale = np.array([0.1] * 3 + [0.05, 0.05, 0.3] * 2 + [0.5, 0.5, 3.0] + [0.05, 0.05, 0.3])
        prog.AddQuadraticErrorCost(np.diag(cfg.regularisation / scale**2), x0[:15], x)
    prog.SetInitialGuess(xs, x0)
    return prog, xs, evaluator


def residuals(problem: RegraspProblem, z: np.ndarray) -> dict:
    """Largest violation of each named constraint at z (<= 0 satisfied), with the joint
    velocity and acceleration limits at ``limit_scale`` of Table 4.1 (in limit fractions)."""
    x = np.concatenate([np.asarray(z[:15], float), [problem.config.limit_scale]])
    out = {name: float(-np.min(v)) for name, v in problem.constraints(x).items()}
    t = np.asarray(z[:3])
    cfg = problem.config
    out["phase_time_bounds"] = float(
        max(np.max(cfg.min_phase_time - t), np.max(t - cfg.max_phase_time)))
    return out


def _one_sided(value: Dual, lower, upper) -> Dual:
    """Rows lower <= value <= upper as [value - lower; upper - value] >= 0 (finite bounds)."""
    parts = []
    lo, up = np.isfinite(lower), np.isfinite(upper)
    if np.any(lo):
        parts.append(value[lo] - lower[lo])
    if np.any(up):
        parts.append(upper[up] - value[up])
    return _concat(parts)


def _solve_slsqp(problem: RegraspProblem, x0: np.ndarray, robust: bool,
                 margin_cap: float | None, iterations: int):
    """The same program with scipy's SLSQP (the Python counterpart of fmincon SQP)."""
    from scipy.optimize import minimize

    evaluator = _Evaluator(problem)
    c = _objective_weights(problem, robust)
    cons = []
    for name in CONSTRAINT_NAMES:
        cons.append({
            "type": "ineq",
            "fun": (lambda v, n=name: _one_sided(*evaluator.values(v)[n]).val),
            "jac": (lambda v, n=name: _one_sided(*evaluator.values(v)[n]).grad),
        })
    low, high = _variable_bounds(problem, robust, margin_cap)
    bounds = [(None if not np.isfinite(lo) else lo, None if not np.isfinite(hi) else hi)
              for lo, hi in zip(low, high)]
    res = minimize(
        lambda v: float(c @ v), x0, jac=lambda v: c, method="SLSQP", bounds=bounds,
        constraints=cons,
        options={"maxiter": iterations, "ftol": 1e-9},
    )
    return res.x, bool(res.success), str(res.message), evaluator.evaluations


def _solve_once(problem: RegraspProblem, guess: np.ndarray | None = None, *,
                x0: np.ndarray | None = None, robust: bool = False,
                margin_cap: float | None = None, iterations: int | None = None,
                early_stop: bool = False, keep_best: bool = False, polish: bool = False):
    """One solve from a heuristic guess (or from x0); ``margin_cap`` bounds the robust
    solve's m from above and ``iterations`` overrides the iteration budget. With
    ``early_stop`` a first solve by SNOPT or IPOPT ends at the first iterate within
    ``early_stop_tolerance`` (status ``kEarlyStop``; see PlannerConfig). With
    ``keep_best`` a robust solve that ends outside the constraints returns its iterate of
    largest margin within ``robust_keep_best`` of the bounds instead (if any); ``polish``
    drops the cost (a feasibility problem from x0)."""
    x0 = _start(problem, guess) if x0 is None else x0
    cfg = problem.config
    if iterations is None:
        iterations = cfg.robust_max_iterations if robust else cfg.max_iterations
    if cfg.solver == "slsqp":
        x, ok, status, evaluations = _solve_slsqp(problem, x0, robust, margin_cap, iterations)
        return x, ok, status, evaluations
    prog, xs, evaluator = _build_program(problem, x0, robust, margin_cap, polish)
    options = SolverOptions()
    if cfg.solver == "snopt":
        solver = SnoptSolver()
        options.SetOption(solver.solver_id(), "Major iterations limit", iterations)
        # No gradient check at the start (SNOPT's default "cheap test" costs an extra
        # evaluation per solve): the Jacobians are exact (tests compare them with finite
        # differences). The iterates are the same (the thesis plan bit for bit).
        options.SetOption(solver.solver_id(), "Verify level", -1)
        options.SetOption(solver.solver_id(), "Major feasibility tolerance", 1e-7)
        options.SetOption(solver.solver_id(), "Major optimality tolerance",
                          cfg.optimality_tolerance)
        if cfg.snopt_scale_option:
            options.SetOption(solver.solver_id(), "Scale option", cfg.snopt_scale_option)
        if robust and cfg.robust_step_limit > 0:
            options.SetOption(solver.solver_id(), "Major step limit",
                              float(cfg.robust_step_limit))
        if cfg.snopt_hessian_frequency > 0:
            options.SetOption(solver.solver_id(), "Hessian frequency",
                              int(cfg.snopt_hessian_frequency))
        if cfg.snopt_elastic_weight > 0:
            options.SetOption(solver.solver_id(), "Elastic weight",
                              float(cfg.snopt_elastic_weight))
    else:
        solver = IpoptSolver()
        options.SetOption(solver.solver_id(), "max_iter", iterations)
        options.SetOption(solver.solver_id(), "print_level", 0)
        options.SetOption(solver.solver_id(), "tol", 1e-6)
        options.SetOption(solver.solver_id(), "constr_viol_tol", 1e-8)
    if not solver.available():
        raise ValueError(f"solver = {cfg.solver!r} is not available in this pydrake build")
    if early_stop and not robust and cfg.early_stop_tolerance > 0:
        evaluator.stop_tolerance = cfg.early_stop_tolerance
    if keep_best and robust and cfg.robust_keep_best > 0:
        evaluator.keep_tolerance = cfg.robust_keep_best
        if cfg.robust_stop_at_max:
            evaluator.keep_stop_margin = (cfg.max_slip_margin if margin_cap is None
                                          else margin_cap) - 1e-9
    try:
        result = solver.Solve(prog, x0, options)
    except (_EarlyStop, RuntimeError):
        # IPOPT's wrapper passes the callback's _EarlyStop on; SNOPT's re-raises it as a
        # RuntimeError (with the message) once SNOPT has returned.
        if evaluator.stop_point is None:
            raise
        return (evaluator.stop_point, True, f"kEarlyStop ({evaluator.stop_reason})",
                evaluator.evaluations)
    x = result.GetSolution(xs)
    status = str(result.get_solution_result()).split(".")[-1]
    if not result.is_success():
        if cfg.merged_constraints:
            groups = _violated_groups(problem, x, cfg.feasibility_tolerance)
        else:
            failed = result.GetInfeasibleConstraintNames(prog, tol=cfg.feasibility_tolerance)
            groups = sorted({name.split("[")[0] for name in failed})
        if groups:
            status += "; infeasible: " + ", ".join(groups)
        best = evaluator.best_point
        if best is not None and not _acceptable(problem, x[:15]):
            status += (f"; kept its iterate with the largest margin within "
                       f"{evaluator.best_excess:.1e} of the bounds (m = {best[16]:.3f})")
            x = best
    return x, bool(result.is_success()), status, evaluator.evaluations


def _row_excess(rows: dict) -> dict:
    """name -> the most any row of that group is outside its bounds (<= 0: all inside),
    from the (value, lower, upper) of :meth:`RegraspProblem.program_rows`."""
    out = {}
    for name in CONSTRAINT_NAMES:
        value, lower, upper = rows[name]
        value = _val(value)
        out[name] = max(float(np.max(lower - value)), float(np.max(value - upper)))
    return out


def _violated_groups(problem: RegraspProblem, x: np.ndarray, tol: float) -> list:
    """Names of the constraint groups with a row outside its bounds by more than tol at
    x (what ``GetInfeasibleConstraintNames`` reports for separate constraints)."""
    if not np.all(np.isfinite(x)):
        return []
    excess = _row_excess(problem.program_rows(np.asarray(x, float)))
    return sorted(name for name, e in excess.items() if e > tol)


def _acceptable(problem: RegraspProblem, x: np.ndarray) -> bool:
    if not np.all(np.isfinite(x)):
        return False
    res = residuals(problem, x[:15])
    return max(res.values()) <= problem.config.feasibility_tolerance


def solve_program(problem: RegraspProblem, *, guess: np.ndarray | None = None,
                  stats: dict | None = None, starts: tuple | None = None):
    """Solve; returns (x = [z, s], solver_success, status, evaluations, solve seconds).

    Without ``guess`` it starts from the best-scored heuristic guess and, while the
    result is not within the limits, from the next ones (up to ``max_starts``),
    keeping the best (lowest utilisation among feasible, else lowest violation);
    ``starts = (first, stop)`` runs only those of the max_starts guesses (scored once
    per problem, see :func:`_start_guesses`).
    It gives up early (``PlannerConfig.give_up_utilisation``) when a start converges to
    a motion needing far more than the limits allow. ``stats`` (a dict) receives the
    evaluation count, the starts tried and the seconds of each stage.
    """
    start = time.perf_counter()
    stats = {} if stats is None else stats
    times = stats.setdefault("stage_times", {})
    cfg = problem.config
    first = 0
    if guess is not None:
        guesses = np.atleast_2d(np.asarray(guess, float)[:15])
    else:
        guesses = _start_guesses(problem, times)
        first, stop = (0, len(guesses)) if starts is None else starts
        guesses = guesses[first:stop]
        if len(guesses) == 0:
            raise ValueError(f"starts = {starts} selects none of the {cfg.max_starts} starts")
    best = None
    total_evaluations = 0
    stats["gave_up"] = ""
    for attempt, g in enumerate(guesses, start=first):
        t0 = time.perf_counter()
        x, ok, status, evaluations = _solve_once(problem, g, early_stop=True)
        times[f"solve_start{attempt + 1}"] = time.perf_counter() - t0
        if status.startswith("kEarlyStop"):
            x, status, more = _finish_early(problem, x, status, times)
            evaluations += more
        stats["starts_tried"] = stats.get("starts_tried", 0) + 1
        total_evaluations += evaluations
        good = _acceptable(problem, x)
        key = (0 if good else 1, float(x[15]) if good else problem.violation(x[:15]))
        if best is None or key < best[0]:
            best = (key, x, ok, status + (f" (start {attempt + 1})" if attempt else ""))
        if good:
            break
        util = float(x[15]) if np.all(np.isfinite(x)) else math.inf
        converged = status.startswith("kSolutionFound")
        if converged and util > cfg.give_up_utilisation * cfg.limit_scale:
            stats["gave_up"] = (
                f"gave up after start {attempt + 1}: SNOPT converged to a least-utilisation "
                f"motion needing {util:.2f} x the rate limits, over give_up_utilisation = "
                f"{cfg.give_up_utilisation:g} x the allowed {cfg.limit_scale:g}")
            break
    _, x, ok, status = best
    stats["evaluations"] = stats.get("evaluations", 0) + total_evaluations
    return x, ok, status, total_evaluations, time.perf_counter() - start


def _start_guesses(problem: RegraspProblem, times: dict) -> np.ndarray:
    """The max_starts best-scored heuristic guesses of the problem, (k, 15), scored once
    (the scoring's seconds go into ``times["guess_scoring"]``)."""
    guesses = getattr(problem, "_start_guesses", None)
    if guesses is None:
        t0 = time.perf_counter()
        # initial_guess(count=1) returns one array, not a list: make rows either way.
        guesses = np.atleast_2d(problem.initial_guess(count=problem.config.max_starts))
        problem._start_guesses = guesses
        times["guess_scoring"] = time.perf_counter() - t0
    return guesses


def _finish_early(problem: RegraspProblem, x: np.ndarray, status: str, times: dict):
    """A first solve stopped early at x = [z, s] (within early_stop_tolerance and the
    limits): the robust solve from there. When it gives a plan, returns its [z, s] (within
    feasibility_tolerance) and keeps its result for :func:`robustify`, which returns it
    for that x without solving again; otherwise the first solve resumes from x without
    the stop. Returns (x, status, evaluations)."""
    t0 = time.perf_counter()
    robust = robustify(problem, x)
    times["robust_solve"] = times.get("robust_solve", 0.0) + time.perf_counter() - t0
    xr, status_r, evaluations, _ = robust
    if xr is not None:
        out = np.array(xr[:16])
        problem._robust_from_early = (out.tobytes(), (xr, status_r, 0, 0.0))
        return out, status + ", then the robust solve from there", evaluations
    t0 = time.perf_counter()
    xp, _, status_p, more = _solve_once(problem, x0=x)
    times["resumed_solve"] = times.get("resumed_solve", 0.0) + time.perf_counter() - t0
    return (xp, f"{status}; the robust solve from there gave no plan ({status_r}); "
            f"resumed: {status_p}", evaluations + more)


def robustify(problem: RegraspProblem, x: np.ndarray):
    """Second solve: maximise the slip margin m with s <= limit_scale, from a plan x = [z, s].

    Returns (x_robust = [z, s, m] or None when it did not improve, status, evaluations,
    seconds). The first solve found the least arm a plan needs; this one spends the
    rest on making the slide start even with friction up to m above the planner's
    (the relative accelerations grow, like a_f > a_o in Theorem 1), so executions with
    under-estimated friction undershoot less.
    """
    cfg = problem.config
    start = time.perf_counter()
    if cfg.max_slip_margin <= cfg.slip_margin:
        return None, "robust solve disabled", 0, 0.0
    cached = getattr(problem, "_robust_from_early", None)
    if cached is not None and cached[0] == np.asarray(x[:16], float).tobytes():
        # Solved already from the early-stopped first solve (its effort counted there).
        return cached[1]
    x0 = np.concatenate([x[:15], [min(float(x[15]), cfg.limit_scale), cfg.slip_margin]])
    xr, ok, status, evaluations = _solve_once(problem, x0=x0, robust=True, keep_best=True)
    if (cfg.robust_restore_iterations > 0
            and ("kept its iterate" in status or status.startswith("kEarlyStop"))
            and np.all(np.isfinite(xr)) and not _acceptable(problem, xr[:15])):
        # A kept iterate (robust_keep_best) is within 1e-3 of every bound: first only
        # restore feasibility from it (no cost, m at most its own value).
        xp, _, status_p, evaluations_p = _solve_once(
            problem, x0=xr, robust=True, margin_cap=float(xr[16]),
            iterations=cfg.robust_restore_iterations, polish=True)
        evaluations += evaluations_p
        status += f"; feasibility restored from there: {status_p}"
        if np.all(np.isfinite(xp)) and _acceptable(problem, xp[:15]):
            xr = xp
    if (cfg.robust_restore_iterations > 0 and np.all(np.isfinite(xr))
            and not _acceptable(problem, xr[:15]) and xr[16] > cfg.slip_margin + 1e-3):
        # Measured on the small-correction replans: the robust solve often ends at its
        # iteration limit with m near max_slip_margin and rows outside by 1e-6..4e-3;
        # discarding that point wasted the solve and left the margin at its floor.
        cap = cfg.slip_margin + cfg.robust_restore_fraction * (float(xr[16]) - cfg.slip_margin)
        xs, _, status_s, evaluations_s = _solve_once(
            problem, x0=xr, robust=True, margin_cap=cap,
            iterations=cfg.robust_restore_iterations)
        evaluations += evaluations_s
        status += f"; restoration from m = {xr[16]:.2f}, capped at {cap:.2f}: {status_s}"
        xr = xs
    elapsed = time.perf_counter() - start
    if not (np.all(np.isfinite(xr)) and _acceptable(problem, xr[:15])) or xr[16] <= cfg.slip_margin:
        return None, status, evaluations, elapsed
    return xr, status, evaluations, elapsed


def plan_dynamic_regrasp(
    r_init,
    r_goal,
    *,
    params: PinchGraspParams | None = None,
    arm: Arm3R | None = None,
    config: PlannerConfig | None = None,
    validate: bool = True,
    refine: bool = True,
    knot_dt: float = 2e-3,
) -> DynamicRegraspPlan:
    """Plan the hand motion that slides the pinched object from r_init to r_goal (Sec. 4.5).

    ``r_init``, ``r_goal`` = [x, y, theta] of the finger relative to the object, in the
    object's body frame [m, m, rad]. Returns a :class:`DynamicRegraspPlan`; a failed or
    infeasible solve returns ``success=False`` with the reason (the best utilisation
    found and the binding constraints) and the residual of every named constraint (never
    a half-valid plan). Bad input raises ``ValueError`` before any solve.
    With ``validate`` the plan is forward-simulated by the analytic pinch simulator
    (:func:`planning.pinch.validation.validate_plan`) and an invalid plan is a failure.
    The result records the evaluation count, the starts tried and the seconds of each
    stage (``stage_times``: guess_scoring, solve_start<k>, robust_solve, validation,
    refine).
    """
    params = PinchGraspParams() if params is None else params
    arm = Arm3R() if arm is None else arm
    config = PlannerConfig() if config is None else config
    problem = RegraspProblem(r_init, r_goal, params=params, arm=arm, config=config)
    stats = {"stage_times": {}}
    x, ok, status, evaluations, elapsed = solve_program(problem, stats=stats)
    straight_util = float(x[15]) if np.isfinite(x[15]) else 0.0
    if (not _acceptable(problem, x)
            and (config.max_detours > 0 or len(config.slide_warps) or len(config.slide_leads))
            and straight_util <= config.detour_below_utilisation * config.limit_scale):
        # The straight sliding path needs more than the limits, but not hopelessly more:
        # try detoured paths, then re-timed straight ones.
        detoured = _solve_detoured(problem, stats)
        elapsed += detoured["seconds"]
        evaluations += detoured["evaluations"]
        if detoured["found"] is not None:
            problem, x, status = detoured["found"]
            config = problem.config
        else:
            stats["detours"] = detoured["report"]
    z = x[:15]
    utilisation = float(x[15])
    res = residuals(problem, z)
    res["utilisation"] = utilisation
    failed = [f"{k} violated by {v:.3g}" for k, v in res.items()
              if k not in ("utilisation", "slip_margin") and v > config.feasibility_tolerance]
    base = dict(
        r_init=problem.r_init, r_goal=problem.r_goal, params=params, limits=arm.limits,
        solver=config.solver, solver_status=status, solve_time=elapsed,
        constraint_residuals=res, decision_variables=z,
        slide_bulge=np.asarray(config.slide_bulge, float), slide_warp=float(config.slide_warp),
    )

    def record(plan):
        plan.evaluations = stats.get("evaluations", 0)
        plan.starts_tried = stats.get("starts_tried", 0)
        plan.stage_times = dict(stats["stage_times"])
        return plan

    if failed or not np.all(np.isfinite(z)):
        reason = f"{config.solver} did not find a feasible plan ({status}): " + "; ".join(failed)
        if utilisation > config.limit_scale:
            reason += (f"; the best motion found needs {utilisation:.2f} x the Table 4.1 joint "
                       f"velocity/acceleration limits (allowed {config.limit_scale:g})")
        binding = binding_constraints(problem, x)
        if binding:
            reason += "; binding there: " + ", ".join(binding)
        if stats.get("gave_up"):
            reason += "; " + stats["gave_up"]
        if stats.get("detours"):
            reason += "; " + stats["detours"]
        return record(DynamicRegraspPlan(
            success=False, reason=reason, phase_times=np.zeros(3), q_object=None, q_hand=None,
            r_f_B=None, joint_q=None, **base,
        ))
    t0 = time.perf_counter()
    xr, status_r, evaluations_r, elapsed_r = robustify(problem, x)
    stats["stage_times"]["robust_solve"] = (stats["stage_times"].get("robust_solve", 0.0)
                                            + time.perf_counter() - t0)
    stats["evaluations"] += evaluations_r
    elapsed += elapsed_r
    evaluations += evaluations_r
    margin = config.slip_margin
    if xr is not None:
        z, margin = xr[:15], float(xr[16])
        res = residuals(problem, z)
        res["utilisation"] = float(xr[15])
        base.update(decision_variables=z, constraint_residuals=res,
                    solver_status=status + "; robust solve: " + status_r)
    res["slip_margin"] = margin
    base["solve_time"] = elapsed
    plan, unreachable = _built(problem, z, knot_dt=knot_dt, **base)
    if plan is not None:
        plan.reason = (f"solved by {config.solver} in {elapsed:.3f} s ({evaluations} "
                       f"evaluations); slip margin {margin:.2f}")
    if validate or plan is None:
        from planning.pinch.validation import validate_plan

        if plan is None:
            validation = unreachable
        else:
            t0 = time.perf_counter()
            validation = plan.validation = validate_plan(
                plan, joint_margins=exact_joint_margins(problem, plan.decision_variables))
            stats["stage_times"]["validation"] = time.perf_counter() - t0
        if not validation.valid and plan is not None and config.rate_repairs > 0:
            t0 = time.perf_counter()
            repaired, repair_status = _rate_repaired(problem, xr if xr is not None else x,
                                                     plan, knot_dt, base, stats)
            stats["stage_times"]["rate_repair"] = time.perf_counter() - t0
            if repaired is not None:
                return record(repaired)
            base["solver_status"] = repair_status  # the refinement's status goes on from it
        if not validation.valid and refine and config.refine_levels > 0:
            # Constraints hold at the samples but not everywhere: re-solve with twice the
            # samples (up to refine_levels times), starting from this solution.
            t0 = time.perf_counter()
            out = _refined(problem, z, elapsed, knot_dt, base, validation, stats)
            stats["stage_times"]["refine"] = time.perf_counter() - t0
            return record(out)
        if not validation.valid:
            return record(DynamicRegraspPlan(
                success=False,
                reason="plan failed validation: " + "; ".join(validation.failures),
                phase_times=np.zeros(3), q_object=None, q_hand=None, r_f_B=None, joint_q=None,
                validation=validation, **base,
            ))
    return record(plan)


def detour_bulges(problem: RegraspProblem) -> list:
    """The slide_bulge candidates [m] of a problem whose straight sliding path fails.

    The eight compass directions (body axes, 45 deg apart) at ``detour_size``, nearest
    first to the direction from the straight path's midpoint toward the object's centre
    of mass (the planner solves the first ``max_detours`` whose paths stay on the allowed
    grasps). Measured on the three feasible-by-construction
    problems the straight path cannot reach (8, 16, 24 of the seed-0 set, 1.0-1.7 x the
    limits), detours of 8 mm within 45-90 deg of that direction reach them within the
    limits (problem 8 at 45 and 90 deg, 16 at 225 and 270 deg, 24 at 315, 0 and 45 deg;
    the other directions need 0.9-5.4 x); halving the regrasp into two rest-to-rest
    regrasps along the line did not (each half of 8 and 16 needs 1.25-1.6 x).
    """
    cfg = problem.config
    if cfg.max_detours <= 0 or cfg.detour_size <= 0:
        return []
    mid = problem.r_init[:2] + 0.5 * problem.delta[:2]
    toward = math.atan2(-mid[1], -mid[0]) if np.hypot(*mid) > 1e-6 else 0.0
    angles = np.radians(np.arange(0.0, 360.0, 45.0))
    distance = np.abs(np.remainder(angles - toward + math.pi, 2 * math.pi) - math.pi)
    chosen = angles[np.argsort(distance, kind="stable")]
    # Rounded so that the axis directions have exact zeros (no -0.0 in reports).
    return [(round(cfg.detour_size * math.cos(a), 12) + 0.0,
             round(cfg.detour_size * math.sin(a), 12) + 0.0) for a in chosen]


def grown_detour(cfg: PlannerConfig, utilisation: float, bulge):
    """The nearest miss's bulge bowed ``detour_growth`` times further, or None: only when
    there was a miss (``bulge``), growth is on (> 1) and that miss needed at most
    ``give_up_utilisation`` x ``limit_scale`` of the rate limits."""
    if (bulge is None or cfg.detour_growth <= 1.0
            or not utilisation <= cfg.give_up_utilisation * cfg.limit_scale):
        return None
    return (bulge[0] * cfg.detour_growth, bulge[1] * cfg.detour_growth)


def _solve_detoured(problem: RegraspProblem, stats: dict) -> dict:
    """Solve the problem again along other sliding paths (one RegraspProblem each, same 15
    variables) until one is within the limits: the first ``leads_before_detours`` detours
    along the regrasp itself of ``slide_leads`` (the translation ahead of or behind the
    rotation), the compass detours of :func:`detour_bulges`, the nearest compass miss once
    more bowed ``detour_growth`` times further (if it needed at most
    ``give_up_utilisation`` x ``limit_scale``), the other leads, then the straight path
    re-timed by each of ``slide_warps`` (:func:`_progress_derivatives`). Each path gets
    its first ``detour_starts`` starts; when none is within the limits, the missed paths'
    remaining starts follow in the same order (a last pass).

    Returns {"found": (problem, x, status) or None, "evaluations", "seconds", "report"};
    the stage times go into stats["stage_times"] as ``detour<k>_<stage>`` and
    ``warp<k>_<stage>``.
    """
    start = time.perf_counter()
    cfg = problem.config
    first_pass = min(cfg.detour_starts, cfg.max_starts)
    evaluations = 0
    missed = []  # [kind ("detour" / "warp"), label, utilisation, variant, prefix, suffix]
    off, compass_missed = 0, 0
    nearest = (math.inf, None)  # (utilisation, bulge) of the best compass detour tried

    def solve_variant(kind, label, suffix, **fields):
        """The problem with these PlannerConfig fields, solved from its first starts: the
        found tuple; None after a miss (recorded in ``missed``, its utilisation returned
        through the record) or when its path leaves the allowed grasps (``"off"``)."""
        nonlocal evaluations
        try:
            variant = RegraspProblem(problem.r_init, problem.r_goal, params=problem.params,
                                     arm=problem.arm, config=dataclasses.replace(
                                         cfg, give_up_utilisation=cfg.detour_give_up_utilisation,
                                         **fields))
        except ValueError:
            return "off"
        prefix = f"{kind}{sum(m[0] == kind for m in missed) + 1}_"
        x, _, status, n, _ = _solve_into(variant, stats, prefix, starts=(0, first_pass))
        evaluations += n
        if _acceptable(variant, x):
            return variant, x, status + suffix
        util = float(x[15]) if np.all(np.isfinite(x)) else math.inf
        missed.append([kind, label, util, variant, prefix, suffix])
        return None

    def attempt(bulge, lead=None):
        """Solve along one bulge: the found tuple, or None (and the miss recorded)."""
        nonlocal off, nearest, compass_missed
        label = f"[{bulge[0] * 1e3:.1f}, {bulge[1] * 1e3:.1f}] mm"
        if lead is not None:
            label += f" (lead {lead:g})"
        out = solve_variant("detour", label, f"; detoured slide path, slide_bulge {label}",
                            slide_bulge=bulge, push_first_score_ratio=0.0)
        if out == "off":
            off += 1
            return None
        if out is None and lead is None:
            compass_missed += 1
            if missed[-1][2] < nearest[0]:
                nearest = (missed[-1][2], bulge)
        return out

    all_leads = np.asarray(cfg.slide_leads, float).reshape(-1)
    if np.hypot(*problem.delta[:2]) < 1e-3:
        all_leads = all_leads[:0]  # under 1 mm of translation: no lead to try
    early = min(cfg.leads_before_detours, all_leads.size)

    def leads(chosen):
        """The translation ahead of (or behind) the rotation (PlannerConfig.slide_leads)."""
        for lead in chosen:
            if lead == 0.0:
                continue  # the straight path, solved above
            along = lead * problem.delta[:2]
            out = attempt((float(along[0]) + 0.0, float(along[1]) + 0.0), lead=float(lead))
            if out is not None:
                return out
        return None

    found = leads(all_leads[:early])
    for bulge in detour_bulges(problem):
        if found is not None or compass_missed == cfg.max_detours:
            break
        found = attempt(bulge)
    grown = grown_detour(cfg, *nearest)
    if found is None and grown is not None:
        found = attempt(grown)
    if found is None:
        found = leads(all_leads[early:])
    for warp in np.asarray(cfg.slide_warps, float).reshape(-1):
        if found is not None:
            break
        if warp == cfg.slide_warp and not np.any(cfg.slide_bulge):
            continue  # the path already solved above
        # The straight path with its progress re-timed (PlannerConfig.slide_warps).
        out = solve_variant("warp", f"{warp:g}", f"; straight slide path re-timed, slide_warp "
                            f"{warp:g}", slide_warp=float(warp), slide_bulge=(0.0, 0.0))
        found = None if out == "off" else out
    for record in missed:
        # The last pass: the remaining starts of every missed path, in the same order.
        kind, label, util, variant, prefix, suffix = record
        if found is not None or len(variant._start_guesses) <= first_pass:
            continue
        x, _, status, n, _ = _solve_into(variant, stats, prefix,
                                         starts=(first_pass, cfg.max_starts))
        evaluations += n
        if _acceptable(variant, x):
            found = variant, x, status + suffix + f" (start {first_pass + 1} or later)"
        elif np.all(np.isfinite(x)):
            record[2] = min(util, float(x[15]))
    if found is not None:
        return {"found": found, "evaluations": evaluations,
                "seconds": time.perf_counter() - start, "report": ""}
    tried = [f"{m[1]}: {m[2]:.2f} x" for m in missed if m[0] == "detour"]
    warped = [f"{m[1]}: {m[2]:.2f} x" for m in missed if m[0] == "warp"]
    report = ""
    if tried or off:
        report = ("detoured slide paths (slide_bulge) tried too: " + (", ".join(tried) or "none")
                  + (f" ({off} more leave the allowed grasps)" if off else ""))
    if warped:
        report += ("; " if report else "") + "re-timed slides (slide_warp) tried too: " + (
            ", ".join(warped))
    return {"found": found, "evaluations": evaluations,
            "seconds": time.perf_counter() - start, "report": report}


def _solve_into(problem: RegraspProblem, stats: dict, prefix: str, guess=None, starts=None):
    """:func:`solve_program` whose effort adds to ``stats`` (evaluations, starts) and
    whose stage times go in as ``<prefix><stage>`` beside the earlier ones."""
    sub = {"stage_times": {}}
    out = solve_program(problem, guess=guess, stats=sub, starts=starts)
    stats["evaluations"] = stats.get("evaluations", 0) + sub.get("evaluations", 0)
    stats["starts_tried"] = stats.get("starts_tried", 0) + sub.get("starts_tried", 0)
    for key, value in sub["stage_times"].items():
        # (a prefix's last-pass starts add to its first-pass stages)
        stats["stage_times"][prefix + key] = stats["stage_times"].get(prefix + key, 0.0) + value
    return out


def binding_constraints(problem: RegraspProblem, x: np.ndarray, *, tol: float = 1e-3) -> list:
    """Names of the constraints active or violated at x = [z, s(, m)] (margin <= tol in
    constraint units, rate limits at the utilisation s found): what limits the plan."""
    if not np.all(np.isfinite(x[:16])):
        return []
    values = problem.constraints(np.asarray(x[:16], float))
    return [name for name in CONSTRAINT_NAMES if float(np.min(values[name])) <= tol]


_RATE_KINDS = ("joint_velocity", "joint_acceleration")


def dense_utilisation(problem: RegraspProblem, z: np.ndarray, *, dt: float = 1e-3) -> float:
    """The largest joint velocity or acceleration / its Table 4.1 limit of the closed-form
    motion of ``z`` on a ``dt`` grid and at the phase boundaries (the validation's grid),
    not only at the optimiser's samples."""
    t1, t2, t3 = (float(v) for v in z[:3])
    total = t1 + t2 + t3
    t = np.unique(np.concatenate([np.arange(0.0, total, dt), [t1, t1 + t2, total]]))
    motion = dense_motion(problem, z, t)
    joints = problem.arm.joint_motion(motion["q_f"], motion["q_f_dot"], motion["q_f_ddot"])
    return _utilisation(joints, problem.arm.limits)


def _rate_repaired(problem, x, plan, knot_dt, base, stats):
    """A plan that breaks only joint rate limits between the samples, re-solved by the
    robust solve with s capped below limit_scale (PlannerConfig.rate_repairs): (the valid
    plan or None, the solver status with what the repair did); after None the
    refinement runs as before."""
    from planning.pinch.validation import validate_plan

    config = problem.config
    status = base["solver_status"]
    for attempt in range(config.rate_repairs):
        failures = plan.validation.failures
        if not failures or not all(f.startswith(_RATE_KINDS) for f in failures):
            return None, status
        z = plan.decision_variables
        peak = dense_utilisation(problem, z)
        s_plan = float(base["constraint_residuals"].get("utilisation", config.limit_scale))
        cap = config.limit_scale * min(s_plan, config.limit_scale) / peak
        if not (np.isfinite(cap) and cap > 0.1):
            return None, status
        capped = RegraspProblem(problem.r_init, problem.r_goal, params=problem.params,
                                arm=problem.arm,
                                config=dataclasses.replace(config, limit_scale=float(cap)))
        xr, status_r, evaluations, seconds = robustify(capped, np.asarray(x[:16], float))
        stats["evaluations"] += evaluations
        status += (f"; rate repair {attempt + 1}: between the samples the plan needs "
                   f"{peak:.3f} x the rate limits, robust solve with s <= {cap:.3f}: "
                   f"{status_r}")
        if xr is None:
            return None, status
        z, margin = xr[:15], float(xr[16])
        res = residuals(capped, z)
        res["utilisation"], res["slip_margin"] = float(xr[15]), margin
        base = dict(base, solver_status=status, solve_time=base["solve_time"] + seconds,
                    constraint_residuals=res, decision_variables=z)
        plan, unreachable = _built(capped, z, knot_dt=knot_dt, **base)
        if plan is None:
            return None, status
        plan.validation = validate_plan(
            plan, joint_margins=exact_joint_margins(capped, plan.decision_variables))
        if plan.validation.valid:
            plan.reason = (f"solved by {config.solver} in {base['solve_time']:.3f} s "
                           f"({stats['evaluations']} evaluations), the robust solve repeated "
                           f"with s <= {cap:.3f} (rates between the samples); slip margin "
                           f"{margin:.2f}")
            return plan, status
        problem, x = capped, xr
    return None, status


def _refined(problem, z, elapsed, knot_dt, base, first_validation, stats):
    """Re-solve with the samples doubled (level 1), and doubled again while the plan still
    fails validation (up to ``refine_levels``): at each level from the previous level's
    plan first, then, when that gives no valid plan, afresh from the heuristic guesses.
    Measured on random problem 9 (a detoured slide): refined from z its joint-1
    acceleration still broke the limit between the samples (22 Dec: afresh at 2x found a
    valid plan in 478 evaluations; 24 Dec, in a fresh venv whose round-off changes
    SNOPT's path, not: 0.82 rad/s^2 over, valid at 4x). Returns the valid plan, or a
    failure with the last validation."""
    from planning.pinch.validation import validate_plan

    config = problem.config
    status_so_far = base["solver_status"]
    start_z = z
    stopped = ""
    for level in range(1, config.refine_levels + 1):
        factor = 2 ** level
        finer_config = dataclasses.replace(
            config, n_stick_samples=factor * config.n_stick_samples,
            n_slide_nodes=factor * config.n_slide_nodes)
        finer = RegraspProblem(problem.r_init, problem.r_goal, params=problem.params,
                               arm=problem.arm, config=finer_config)
        prefix = "refine_" if level == 1 else f"refine{level}_"
        next_z = start_z
        for attempt in ("from the coarser plan", "afresh"):
            if attempt == "afresh":
                x, ok, status, evaluations, more = _solve_into(finer, stats, prefix + "afresh_")
            else:
                x, ok, status, evaluations, more = solve_program(finer, guess=start_z,
                                                                 stats=stats)
            elapsed += more
            zr = x[:15]
            res = residuals(finer, zr)
            res["utilisation"] = float(x[15])
            res["slip_margin"] = config.slip_margin
            feasible = all(v <= config.feasibility_tolerance for k, v in res.items()
                           if k not in ("utilisation", "slip_margin"))
            if feasible:
                xr, _, evaluations_r, more = robustify(finer, x)
                stats["evaluations"] += evaluations_r
                elapsed += more
                if xr is not None:
                    zr = xr[:15]
                    res = residuals(finer, zr)
                    res["utilisation"], res["slip_margin"] = float(xr[15]), float(xr[16])
            status_so_far += f"; refined {attempt} to {factor}x the samples: " + status
            base = dict(base, solver_status=status_so_far, solve_time=elapsed,
                        constraint_residuals=res, decision_variables=zr)
            failures = [k for k, v in res.items()
                        if k not in ("utilisation", "slip_margin")
                        and v > config.feasibility_tolerance]
            if failures:
                continue
            plan, unreachable = _built(finer, zr, knot_dt=knot_dt, **base)
            if plan is None:
                first_validation = unreachable
                continue
            plan.validation = validate_plan(
                plan, joint_margins=exact_joint_margins(finer, plan.decision_variables))
            if plan.validation.valid:
                plan.reason = (f"solved by {config.solver} in {elapsed:.3f} s, refined "
                               f"{attempt} to {finer_config.n_stick_samples}/"
                               f"{finer_config.n_slide_nodes} samples")
                return plan
            first_validation = plan.validation
            if next_z is start_z:
                next_z = zr  # the next level starts from this level's first feasible plan
        if next_z is start_z and config.refine_stop_unfeasible and level < config.refine_levels:
            stopped = (f"refinement stopped at {factor}x the samples: no plan feasible there "
                       "(the coarse plan's rows hold only at its samples)")
            base = dict(base, solver_status=status_so_far + "; " + stopped)
            break
        start_z = next_z
    return DynamicRegraspPlan(
        success=False,
        reason="plan failed validation: " + "; ".join(first_validation.failures + (
            [stopped] if stopped else [])),
        phase_times=np.zeros(3), q_object=None, q_hand=None, r_f_B=None, joint_q=None,
        validation=first_validation, **base,
    )


def exact_joint_margins(problem: RegraspProblem, z: np.ndarray):
    """``t -> joint-limit margins`` of the closed-form motion of ``z`` (for validation)."""

    def margins(t):
        motion = dense_motion(problem, z, t)
        joints = problem.arm.joint_motion(motion["q_f"], motion["q_f_dot"], motion["q_f_ddot"])
        return problem.arm.limit_margins(joints, scale=1.0)

    return margins


def dense_motion(problem: RegraspProblem, z: np.ndarray, t: np.ndarray):
    """Object and hand pose/velocity/acceleration at arbitrary times t (floats), (N, 3) each.

    Sticking phases are evaluated in closed form; the sliding phase is interpolated
    from its Chebyshev nodes (spectrally accurate).
    """
    t1, t2, t3 = z[:3]
    t = np.asarray(t, dtype=float)
    out = {k: np.zeros((t.size, 3)) for k in ("q_o", "q_o_dot", "q_o_ddot", "q_f", "q_f_dot",
                                               "q_f_ddot")}
    in1 = t < t1
    in3 = t > t1 + t2
    in2 = ~(in1 | in3)
    s1 = np.clip(t[in1] / t1, 0, 1)
    s3 = np.clip((t[in3] - t1 - t2) / t3, 0, 1)
    ph1, _, _ = problem.motion(z, s_stick=s1) if s1.size else (None, None, None)
    _, ph2, _ = problem.motion(z)
    _, _, ph3 = problem.motion(z, s_stick=s3) if s3.size else (None, None, None)
    tau = np.clip((t[in2] - t1) / t2, 0, 1)
    for key in out:
        if ph1 is not None:
            out[key][in1] = getattr(ph1, key)
        if ph3 is not None:
            out[key][in3] = getattr(ph3, key)
        if tau.size:
            out[key][in2] = _chebyshev_interpolate(problem.tau, getattr(ph2, key), tau)
    return out


def _built(problem: RegraspProblem, z: np.ndarray, *, knot_dt: float, **base):
    """(build_plan(...), None), or (None, a failed PlanValidation) when the hand motion
    leaves the arm's reach between the optimiser's samples (the inverse kinematics of the
    dense joint trajectory refuses it; seen once, with time_weight = 0, on a slide whose
    object spun through 10 rad). Treated like a failed validation: refined or refused."""
    try:
        return build_plan(problem, z, knot_dt=knot_dt, **base), None
    except ValueError as err:
        return None, PlanValidation(
            valid=False, failures=[f"between the optimiser's samples the hand motion leaves "
                                   f"the arm's reach: {err}"],
            final_error=np.full(3, np.nan), joint_limit_margin={}, sticking_held=False)


def build_plan(problem: RegraspProblem, z: np.ndarray, *, knot_dt: float,
               **base) -> DynamicRegraspPlan:
    """Pack the solution into PiecewisePolynomial trajectories on a common knot grid."""
    t1, t2, t3 = (float(v) for v in z[:3])
    total = t1 + t2 + t3
    pieces = []
    for start, duration in ((0.0, t1), (t1, t2), (t1 + t2, t3)):
        n = max(2, int(math.ceil(duration / knot_dt)) + 1)
        pieces.append(start + np.linspace(0.0, duration, n))
    knots = np.unique(np.concatenate(pieces))
    knots[-1] = total
    motion = dense_motion(problem, z, knots)
    r_B = np.zeros_like(motion["q_o"])
    r_B_dot = np.zeros_like(r_B)
    c, s = np.cos(motion["q_o"][:, 2]), np.sin(motion["q_o"][:, 2])
    dp = motion["q_f"][:, :2] - motion["q_o"][:, :2]
    dv = motion["q_f_dot"][:, :2] - motion["q_o_dot"][:, :2]
    w = motion["q_o_dot"][:, 2]
    r_B[:, 0] = c * dp[:, 0] + s * dp[:, 1]
    r_B[:, 1] = -s * dp[:, 0] + c * dp[:, 1]
    r_B[:, 2] = motion["q_f"][:, 2] - motion["q_o"][:, 2]
    # d/dt of R(-theta) dp = R(-theta) (dv - w J dp).
    ex = dv[:, 0] + w * dp[:, 1]
    ey = dv[:, 1] - w * dp[:, 0]
    r_B_dot[:, 0] = c * ex + s * ey
    r_B_dot[:, 1] = -s * ex + c * ey
    r_B_dot[:, 2] = motion["q_f_dot"][:, 2] - w
    joints = problem.arm.joint_motion(motion["q_f"], motion["q_f_dot"], motion["q_f_ddot"])
    return DynamicRegraspPlan(
        success=True,
        reason="",
        phase_times=np.array([t1, t2, t3]),
        q_object=hermite(knots, motion["q_o"], motion["q_o_dot"]),
        q_hand=hermite(knots, motion["q_f"], motion["q_f_dot"]),
        r_f_B=hermite(knots, r_B, r_B_dot),
        joint_q=hermite(knots, joints.q, joints.qd),
        **base,
    )


def warn_if_radians(name: str, theta_deg: float) -> None:
    """Warn when an angle given in degrees looks like radians (CLI helper)."""
    if 0.0 < abs(theta_deg) <= 2 * math.pi + 1e-9:
        warnings.warn(
            f"{name} theta = {theta_deg:g} deg looks like radians (|value| <= 2 pi); "
            "angles are in degrees at the command line",
            stacklevel=2,
        )


# Keep the limits type importable from here for callers building arms.
__all__ += ["ArmLimits", "dense_motion", "build_plan", "residuals", "solve_program",
            "warn_if_radians"]
