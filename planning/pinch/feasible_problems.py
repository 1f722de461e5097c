"""Regrasp problems that are feasible by construction (issue 11).

A problem (r_init, r_goal) is made by *running* an arm motion rather than by drawing a
goal: a seeded, smooth, rest-to-rest motion of the planar 3R arm (WAM joints 1, 4, 6,
Sec. 4.7, Table 4.1) inside the joint position limits and within ``rate_fraction`` of
the Table 4.1 velocity and acceleration limits is simulated forward with the analytic
pinch simulator (:func:`drake_slide.pinch_sim.simulate_pinch`, Secs. 4.3-4.4) from a
random sticking grasp. The grasp the object ends in is r_goal. So some arm motion within
the limits reaches r_goal from r_init; whether the planner's motion family (stick,
slide, stick; Sec. 4.5) contains one is what a benchmark on these problems measures.

A draw is kept only when

* the simulation succeeds (the object stays in the pinch, at rest at the end);
* the regrasp is significant (at least ``min_translation`` or ``min_rotation``);
* it slides in at most ``max_slides`` (3) intervals (the planner plans one sliding
  phase: a motion that slides more than once proves the regrasp reachable, not that
  the planner's family contains it; of the default 50, 12 slide once, 31 twice and
  7 three times, and the planner's three failures are among the latter);
* at a friction ``robust_mu_factor`` (1.15) times the planning mu the same motion
  still makes a significant regrasp (the motion does not rely on friction being
  exactly as planned).

The joint trajectory is ``q(tau) = q0 + dq s5(tau) + sum_k c_k sin^3(k pi tau)``,
tau = t / T, with s5 the quintic smoothstep: position, velocity and acceleration are
continuous, and velocity and acceleration vanish at both ends. T is chosen so the
largest velocity or acceleration ratio to Table 4.1 equals a drawn utilisation in
[``min_rate_fraction``, ``rate_fraction``].
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from pathlib import Path

import numpy as np

from drake_slide.params import PinchGraspParams
from drake_slide.pinch import (
    MAX_PAD_AREA_OFF_PLATE,
    PinchGrasp,
    gamma_max,
    pad_area_off_plate,
)
from drake_slide.pinch_sim import (
    HandMotion,
    SimulationBudgetExceeded,
    budgeted,
    simulate_pinch,
)
from drake_slide.planar_dynamics import sticking_object_motion, sticking_wrench
from planning.pinch.arm3r import Arm3R
from planning.pinch.plan import hermite

__all__ = ["FeasibleProblem", "FeasibleProblemConfig", "arm_motion", "cached_feasible_problems",
           "feasible_problems"]


@dataclasses.dataclass(frozen=True)
class FeasibleProblemConfig:
    """How feasible-by-construction problems are drawn (all SI)."""

    # Largest and smallest fraction of the Table 4.1 rate limits the motion uses.
    rate_fraction: float = 0.8
    min_rate_fraction: float = 0.5
    # Joint position margin kept from the stops (as the planner's position_margin) [rad],
    # and the smallest planar elbow angle (the planner's workspace constraint) plus 0.05.
    position_margin: float = 0.05
    elbow_margin: float = 0.05
    # Sine-cubed terms of the joint trajectory and their amplitude relative to |dq|.
    n_terms: int = 2
    # Largest amplitude of those terms relative to the displacement spread, and the
    # largest time warp (see _profile).
    wiggle: float = 0.3
    max_warp: float = 0.9
    # Joint displacement spread per joint (1, 4, 6) [rad].
    displacement_spread: tuple = (0.8, 1.2, 1.5)
    # Initial grasps: within gamma_fraction of gamma_max, on the plate, any angle in
    # [angle_low, angle_high] deg.
    gamma_fraction: float = 0.85
    angle_range_deg: tuple = (90.0, 270.0)
    # Significant regrasp.
    min_translation: float = 2e-3
    min_rotation: float = math.radians(2.0)
    # Friction multiplier of the robustness check.
    robust_mu_factor: float = 1.15
    # The simulator holds the slip direction after an onset until this relative speed
    # [m/s]: a smooth random motion's onset is otherwise stiff (measured: ~48k hand
    # evaluations for one 0.1 s slide at 1e-4 m/s, 14k at 1e-3; see simulate_pinch).
    onset_hold_speed: float = 1e-3
    # Screen before simulating (see _one_short_onset) and the simulation budget (hand
    # evaluations; a draw whose simulation needs more is rejected as too stiff).
    min_overshoot: float = 0.05
    max_over_time: float = 0.3
    max_over_runs: int = 3
    max_hand_evaluations: int = 30000
    # Sliding intervals allowed in the nominal simulation (the planner plans one).
    max_slides: int = 3


@dataclasses.dataclass
class FeasibleProblem:
    """One problem and the arm motion that proves it feasible."""

    r_init: np.ndarray
    r_goal: np.ndarray
    # Regrasp at robust_mu_factor x mu with the same motion [m, m, rad].
    r_goal_robust: np.ndarray
    # Motion: duration [s], q0, dq and sine-cubed coefficients (joints 1, 4, 6).
    duration: float
    q0: np.ndarray
    dq: np.ndarray
    coeffs: np.ndarray
    warp: float
    # Largest fraction of the Table 4.1 velocity / acceleration limits the motion uses.
    utilisation: float
    # Sliding interval [s] of the nominal simulation.
    slide: tuple

    @property
    def size(self) -> tuple[float, float]:
        """(translation [m], |rotation| [rad]) of the regrasp."""
        d = self.r_goal - self.r_init
        return float(math.hypot(d[0], d[1])), abs(math.remainder(float(d[2]), 2 * math.pi))


def _profile(tau, dq, coeffs, warp=0.0):
    """Joint offset, d/dtau and d2/dtau2 at tau (N,) for dq (3,), coeffs (K, 3).

    The smoothstep runs on the warped time w = tau + warp tau (1 - tau) (|warp| < 1,
    monotone): warp > 0 makes the start faster than the end, so one of the two
    acceleration peaks dominates (one slide, as in the thesis' template of Sec. 4.1.3).
    """
    w = tau + warp * tau * (1 - tau)
    wd = 1 + warp * (1 - 2 * tau)
    wdd = -2 * warp
    s5 = w**3 * (10 - 15 * w + 6 * w**2)
    s5d = 30 * w**2 * (1 - w) ** 2
    s5dd = 60 * w * (1 - w) * (1 - 2 * w)
    q = s5[:, None] * dq[None]
    qd = (s5d * wd)[:, None] * dq[None]
    qdd = (s5dd * wd * wd + s5d * wdd)[:, None] * dq[None]
    for k, c in enumerate(coeffs, start=1):
        a = k * math.pi
        sn, cs = np.sin(a * tau), np.cos(a * tau)
        q += (sn**3)[:, None] * c[None]
        qd += (3 * a * sn**2 * cs)[:, None] * c[None]
        qdd += (3 * a * a * (2 * sn * cs**2 - sn**3))[:, None] * c[None]
    return q, qd, qdd


def arm_motion(arm: Arm3R, duration: float, q0, dq, coeffs, warp: float = 0.0) -> HandMotion:
    """The finger-frame motion of the joint trajectory (see module doc) as a HandMotion."""
    q0, dq, coeffs = (np.asarray(v, float) for v in (q0, dq, coeffs))

    def evaluate(t):
        tau = np.clip(np.asarray(t, float) / duration, 0.0, 1.0)
        dq_t, dqd, dqdd = _profile(tau, dq, coeffs, warp)
        q = q0[None] + dq_t
        qd = dqd / duration
        qdd = dqdd / duration**2
        jac = arm.jacobian(q)
        jd = arm.jacobian_dot(q, qd)
        pose = arm.forward_kinematics(q)
        pose_d = np.einsum("nij,nj->ni", jac, qd)
        pose_dd = np.einsum("nij,nj->ni", jac, qdd) + np.einsum("nij,nj->ni", jd, qd)
        return pose, pose_d, pose_dd

    return HandMotion(evaluate, 0.0, float(duration), ())


def arm_motion_spline(arm: Arm3R, duration: float, q0, dq, coeffs, warp: float = 0.0, *,
                      knot_dt: float = 2e-3) -> HandMotion:
    """:func:`arm_motion` as a cubic Hermite spline on a ``knot_dt`` grid (the fast path of
    HandMotion.from_trajectory; the simulator's right-hand side calls it once per stage)."""
    exact = arm_motion(arm, duration, q0, dq, coeffs, warp)
    t = np.linspace(0.0, duration, max(2, int(math.ceil(duration / knot_dt)) + 1))
    pose, pose_d, _ = exact.evaluate_inside(t)
    return HandMotion.from_trajectory(hermite(t, pose, pose_d))


def _significant(d, cfg: FeasibleProblemConfig) -> bool:
    return (math.hypot(d[0], d[1]) >= cfg.min_translation
            or abs(math.remainder(float(d[2]), 2 * math.pi)) >= cfg.min_rotation)


def _one_short_onset(hand: HandMotion, r_init, params, cfg) -> bool:
    """Cheap screen before simulating: with the grasp held at r_init, the wrench sticking
    would need (Eq. 4.13) leaves the grasp limit surface in one interval no longer than
    ``max_over_time`` and by at least ``min_overshoot``."""
    t = np.arange(0.0, hand.end, 2e-3)
    qf, qfd, qfdd = hand(t)
    qo, _, qodd = sticking_object_motion(qf, qfd, qfdd, np.asarray(r_init)[None])
    f = sticking_wrench(params, qodd)
    c, s = np.cos(qo[:, 2]), np.sin(qo[:, 2])
    f_body = np.stack([c * f[:, 0] + s * f[:, 1], -s * f[:, 0] + c * f[:, 1], f[:, 2]], 1)
    gauge = PinchGrasp(params).grasp_limit_surface(r_init[:2]).gauge(f_body)
    over = gauge > 1.0
    if gauge.max() < 1.0 + cfg.min_overshoot:
        return False
    runs = np.count_nonzero(np.diff(over.astype(int)) == 1) + int(over[0])
    return runs <= cfg.max_over_runs and np.count_nonzero(over) * 2e-3 <= cfg.max_over_time


def _simulate(hand, r_init, params, cfg, mu=None):
    try:
        return simulate_pinch(budgeted(hand, cfg.max_hand_evaluations), r_init, params,
                              mu=mu, settle_time=0.5, onset_hold_speed=cfg.onset_hold_speed,
                              rtol=1e-7, atol=1e-10)
    except SimulationBudgetExceeded:
        return None


def grasp_allowed(r, params: PinchGraspParams, g_max: float) -> bool:
    """True when the planner accepts ``r`` as a grasp (RegraspProblem's checks): the
    finger within ``g_max`` of the centre of mass and at most MAX_PAD_AREA_OFF_PLATE of
    the pad off the plate."""
    return (math.hypot(r[0], r[1]) <= g_max and pad_area_off_plate(
        float(r[0]), float(r[1]), params.patch_radius, params.object_size)
        <= MAX_PAD_AREA_OFF_PLATE)


def draw_initial_grasp(rng: np.random.Generator, params: PinchGraspParams,
                       cfg: FeasibleProblemConfig):
    """A random initial grasp [x, y, theta] the planner accepts (uniform over the
    allowed part of the plate, angle uniform in ``angle_range_deg``), or None."""
    g_max = cfg.gamma_fraction * gamma_max(params)
    lx, ly = 0.5 * params.object_size
    for _ in range(100):
        p = rng.uniform([-lx, -ly], [lx, ly])
        if grasp_allowed(p, params, g_max):
            return np.array([p[0], p[1], math.radians(rng.uniform(*cfg.angle_range_deg))])
    return None


def draw_feasible_problem(rng: np.random.Generator, *, params: PinchGraspParams,
                          arm: Arm3R, config: FeasibleProblemConfig):
    """One draw: a FeasibleProblem, or None when the draw is rejected (see module doc)."""
    cfg = config
    lim = arm.limits
    pm = cfg.position_margin
    low, high = lim.position_min + pm, lim.position_max - pm
    # The elbow (planar theta2 = q4 + offset) must stay >= min_elbow_angle + margin.
    low = low.copy()
    low[1] = max(low[1], arm.min_elbow_angle + cfg.elbow_margin - arm.joint_offsets[1])
    q0 = rng.uniform(low, high)
    dq = rng.normal(0.0, 1.0, 3) * np.asarray(cfg.displacement_spread)
    coeffs = rng.normal(0.0, 1.0, (cfg.n_terms, 3)) * np.asarray(cfg.displacement_spread)[None]
    coeffs *= rng.uniform(0.0, cfg.wiggle)
    warp = rng.uniform(-cfg.max_warp, cfg.max_warp)
    tau = np.linspace(0.0, 1.0, 801)
    dq_t, dqd, dqdd = _profile(tau, dq, coeffs, warp)
    q = q0[None] + dq_t
    if np.any(q < low[None]) or np.any(q > high[None]):
        return None
    # Duration T: velocity scales as 1/T, acceleration as 1/T^2.
    u_target = rng.uniform(cfg.min_rate_fraction, cfg.rate_fraction)
    vel_ratio = np.max(np.abs(dqd) / lim.velocity_max[None])  # at T = 1 (symmetric limits)
    acc_ratio = np.max(np.abs(dqdd) / lim.acceleration_max[None])
    duration = max(vel_ratio / u_target, math.sqrt(acc_ratio / u_target))
    if not 0.2 <= duration <= 4.0:
        return None
    utilisation = max(vel_ratio / duration, acc_ratio / duration**2)
    # Random initial grasp on the plate.
    g_max = cfg.gamma_fraction * gamma_max(params)
    r_init = draw_initial_grasp(rng, params, cfg)
    if r_init is None:
        return None
    hand = arm_motion_spline(arm, duration, q0, dq, coeffs, warp)
    if not _one_short_onset(hand, r_init, params, cfg):
        return None
    sim = _simulate(hand, r_init, params, cfg)
    if sim is None or not sim.success:
        return None
    slides = sim.slide_intervals()
    if not 1 <= len(slides) <= cfg.max_slides or not _significant(sim.final_r_f_B - r_init, cfg):
        return None
    if not grasp_allowed(sim.final_r_f_B, params, g_max):
        return None
    robust = _simulate(hand, r_init, params, cfg, mu=cfg.robust_mu_factor * params.mu)
    if robust is None or not robust.success or not _significant(robust.final_r_f_B - r_init, cfg):
        return None
    r_goal = sim.final_r_f_B.copy()
    return FeasibleProblem(
        r_init=r_init, r_goal=r_goal, r_goal_robust=robust.final_r_f_B.copy(),
        duration=float(duration), q0=q0, dq=dq, coeffs=coeffs, warp=float(warp),
        utilisation=float(utilisation), slide=tuple(float(v) for v in slides[0]),
    )


def feasible_problems(count: int, *, seed: int = 0, params: PinchGraspParams | None = None,
                      arm: Arm3R | None = None, config: FeasibleProblemConfig | None = None,
                      max_draws: int | None = None, progress=None) -> list:
    """``count`` seeded :class:`FeasibleProblem` s (deterministic for a seed).

    Draws until ``count`` are kept or ``max_draws`` (default 200 x count) is reached
    (then ``ValueError``).
    """
    if count < 1:
        raise ValueError(f"count = {count} breaks 'count >= 1'")
    params = PinchGraspParams() if params is None else params
    arm = Arm3R() if arm is None else arm
    config = FeasibleProblemConfig() if config is None else config
    max_draws = 200 * count if max_draws is None else max_draws
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(max_draws):
        problem = draw_feasible_problem(rng, params=params, arm=arm, config=config)
        if problem is not None:
            out.append(problem)
            if progress is not None:
                progress(len(out), problem)
            if len(out) == count:
                return out
    raise ValueError(
        f"max_draws = {max_draws} draws kept only {len(out)} problems, breaking 'count = "
        f"{count}': loosen FeasibleProblemConfig (rate_fraction, min_translation)"
    )


# Part of the cache key: bumped when the generator's rules change (2: grasps the planner
# refuses, pad more than 10 % off the plate, are no longer drawn or kept).
_GENERATOR_VERSION = 2


def _cache_dir() -> Path:
    return Path(os.environ.get("DRAKE_SLIDE_CACHE", Path.home() / ".cache" / "drake_slide"))


def cached_feasible_problems(count: int, *, seed: int = 0, progress=None) -> list:
    """:func:`feasible_problems` with the default parameters, cached on disk (outside the
    repository: ``$DRAKE_SLIDE_CACHE`` or ``~/.cache/drake_slide``) under a key of the
    count, seed and configuration; the problems are regenerated when the key changes."""
    config = FeasibleProblemConfig()
    key = hashlib.sha256(repr((_GENERATOR_VERSION, count, seed, config, PinchGraspParams(),
                               Arm3R())).encode())
    path = _cache_dir() / f"feasible_problems_{key.hexdigest()[:16]}.json"
    if path.exists():
        rows = json.loads(path.read_text())
        return [FeasibleProblem(**{k: (np.array(v) if isinstance(v, list) and k != "slide"
                                       else v) for k, v in row.items()}) for row in rows]
    problems = feasible_problems(count, seed=seed, config=config, progress=progress)
    rows = [{k: (v.tolist() if isinstance(v, np.ndarray) else v)
             for k, v in dataclasses.asdict(p).items()} for p in problems]
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(rows))
    tmp.replace(path)
    return problems
