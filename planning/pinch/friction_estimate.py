"""Estimate the effective friction from one executed regrasp (thesis ch. 4, open topic 6).

The thesis plans with a deliberately underestimated friction (Table 4.2: 0.16 against a
measured 0.34) and lists "estimate friction properties from observed hand and object
motions" as future work. :func:`estimate_friction` does it for one executed regrasp:

1. **Data.** The hand (finger contact frame) motion as executed -- the encoders and the
   forward kinematics, pose and velocity at every plant step -- and r_f^B as measured
   (motion capture + CAF for the object, encoders for the hand), in a
   :class:`SlideObservation` (:func:`observation_from_execution` builds it from an
   :class:`~planning.pinch.executor.ExecutionResult`). No ground truth is used.
2. **Observed slide.** r_f^B is constant while the grasp sticks, so the start and the end
   of the slide are the medians of the measured samples in the first sticking phase and
   in the rest after the motion (``start_window``, ``end_window``); their scatter gives
   the per-sample noise and hence the standard error of each.
3. **Model.** The executed hand motion is replayed through the analytic pinch simulator
   (:func:`drake_slide.pinch_sim.simulate_pinch`: ellipsoidal limit surfaces Eq. 4.10 of
   both pads, App. B; sliding dynamics Eqs. 4.16-4.17; stick/slip switching) from the
   observed start with friction mu, as :mod:`hardware_sim.pinch.model_vs_physics` does
   with the true friction. A replayed slide counts as stopped at ``replay_stop_speed``
   (1e-6 m/s): at the simulator's default 1e-7 the run-down of Coulomb friction to the
   stop made most station replays stiff (millions of evaluations); 1e-6 gives the same
   final pose to 1e-3 mm at 1/20-1/50 of the cost.
4. **Fit.** Weighted least squares of the model's final r_f^B against the observed end
   over mu (1-D; the final pose moves monotonically with mu). Gauss-Newton with a secant
   Jacobian and a trust region (each step at most ``max_relative_step`` of mu: the pose
   is strongly non-linear in mu near the observed end): 2-8 replays. The weights are
   1 / (standard error^2 + model floor^2); the floor (``model_floor``) stands for the
   model's own error against the physics (the model-vs-physics table: 2-2.5 mm of a
   17 mm slide, ~5 deg of 18 deg), which is why the angle is left out of the mu fit by
   default (``fit_axes``): the ellipsoidal limit surface's torsional term, not the
   friction, dominates it.
5. **Uncertainty.** The fit's sigma_fit = sqrt((J^T W J)^-1), scaled up by the root of
   the reduced chi-square when the residual exceeds the noise (dof >= 1), i.e. the
   curvature of the least-squares cost at the optimum and the noise level. It is small
   (0.1-1 % of mu: the final pose is steep in mu) and says nothing of the model's own
   error, which moves the estimate by more (station, 50 first regrasps: -0.2 % mean at
   0.13, -4.9 % at 0.21); so the reported sigma_mu adds ``model_mu_floor`` x mu in
   quadrature, a 1-sigma model error measured on one station grid and checked on
   another (README, issue 14).
6. **Identifiability.** The estimate is *not used* (``identifiable = False``, the caller
   keeps the prior) when the observed slide is shorter than ``min_slide`` (position and
   angle), when the model sticks throughout at the prior (nothing to fit), when the
   sensitivity of the final pose to mu is too small for the noise
   (sigma_fit / mu > ``max_relative_sigma``), or when the fit ends at a bound of
   ``mu_bounds``. The reason says which.
7. **Torsion (optional).** With ``fit_torsion`` a second 1-D fit scales the moment
   constant c of the limit surface (``PinchGraspParams.moment_constant``, App. B.2.2,
   s3 = c a mu |f_N|) to the observed rotation, mu held at its estimate; reported with
   its own sigma and identifiability (needs a rotation of at least ``min_rotation``).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from drake_slide.checks import as_float_array, check_positive
from drake_slide.params import PinchGraspParams
from drake_slide.pinch_sim import (
    HandMotion,
    SimulationBudgetExceeded,
    budgeted,
    simulate_pinch,
)
from planning.pinch.executor import ExecutionResult
from planning.pinch.plan import DynamicRegraspPlan, hermite

__all__ = [
    "FrictionEstimate",
    "FrictionEstimatorConfig",
    "SlideObservation",
    "estimate_friction",
    "observation_from_execution",
    "params_with_estimate",
]

_SCALE = np.array([1e3, 1e3, 180.0 / math.pi])


@dataclasses.dataclass
class SlideObservation:
    """What the loop observed of one executed regrasp (plan clock, 0 = plan start)."""

    # Hand (finger contact frame) samples: times [s], poses [x, y, theta] [m, m, rad]
    # (N, 3) and their velocities (N, 3), from the encoders + forward kinematics.
    t_hand: np.ndarray
    q_hand: np.ndarray
    v_hand: np.ndarray
    # Measured r_f^B samples (vision + CAF, encoders) [s], (M, 3) [m, m, rad].
    t_measured: np.ndarray
    r_f_B_measured: np.ndarray
    # Planned phase durations [T1, T2, T3] [s].
    phase_times: np.ndarray

    def __post_init__(self):
        self.t_hand = as_float_array("t_hand", self.t_hand)
        n = self.t_hand.size
        self.q_hand = as_float_array("q_hand", self.q_hand, (n, 3))
        self.v_hand = as_float_array("v_hand", self.v_hand, (n, 3))
        self.t_measured = as_float_array("t_measured", self.t_measured)
        self.r_f_B_measured = as_float_array("r_f_B_measured", self.r_f_B_measured,
                                             (self.t_measured.size, 3))
        self.phase_times = as_float_array("phase_times", self.phase_times, (3,))
        if n < 2:
            raise ValueError(f"t_hand has {n} samples, which breaks 'at least 2'")
        if np.any(np.diff(self.t_hand) <= 0):
            raise ValueError("t_hand breaks 'strictly increasing'")


def observation_from_execution(result: ExecutionResult, plan: DynamicRegraspPlan
                               ) -> SlideObservation:
    """The :class:`SlideObservation` of an executed plan (station or analytic executor).

    Uses only what a real testbed has: the hand from the encoders (``result.trace.q_hand``
    and, on the station, ``trace.v_hand``; otherwise its finite difference) and the
    measured r_f^B (``result.r_f_B_measured``); never the true r_f^B.
    """
    if not result.success:
        raise ValueError(f"result.success = False ({result.reason}); nothing to estimate from")
    trace = result.trace
    if trace is None:
        raise ValueError("result.trace is None (the executed hand motion is needed)")
    q = np.array(trace.q_hand, float)
    t = np.asarray(trace.t, float)
    q[:, 2] = np.unwrap(q[:, 2])
    keep = np.concatenate([[True], np.diff(t) > 1e-12])
    t, q = t[keep], q[keep]
    if trace.v_hand is not None:
        v = np.asarray(trace.v_hand, float)[keep]
    else:
        v = np.gradient(q, t, axis=0)
    return SlideObservation(t_hand=t, q_hand=q, v_hand=v, t_measured=np.asarray(result.t),
                            r_f_B_measured=np.asarray(result.r_f_B_measured),
                            phase_times=np.asarray(plan.phase_times))


@dataclasses.dataclass
class FrictionEstimatorConfig:
    """Settings of :func:`estimate_friction` (SI units)."""

    # Axes of the final r_f^B the friction is fitted to (0 = x, 1 = y, 2 = theta); the
    # angle is left out by default (the torsional term dominates it, module notes).
    fit_axes: tuple = (0, 1)
    # Model error floor added in quadrature to each axis' standard error [m, m, rad].
    model_floor: tuple = (5e-4, 5e-4, math.radians(1.0))
    # Search interval of mu [-] and the first secant step (relative).
    mu_bounds: tuple = (0.05, 0.5)
    relative_step: float = 0.05
    # Largest Gauss-Newton step, relative to the current best mu (a trust region): the
    # final pose is strongly non-linear in mu near where the slide reaches the observed
    # end (0.1274 -> y +14.1 mm, 0.1309 -> -0.5 mm, 0.1325 -> -5.2 mm on one station
    # observation), so a secant step from the prior can leap to mu_bounds, where the
    # model loses the grasp and the replays are spent backtracking.
    max_relative_step: float = 0.2
    # Stop when the Gauss-Newton step is below this (relative), or after max_replays.
    tolerance: float = 2e-3
    max_replays: int = 8
    # When the model loses the grasp at the prior, mu is stepped up by this factor up to
    # this many times before giving up (these replays come on top of max_replays).
    bracket_factor: float = 1.15
    bracket_steps: int = 4
    # Shortest observed slide that can determine mu: position [m] or angle [rad].
    min_slide: tuple = (1.5e-3, math.radians(1.0))
    # An estimate with sigma_fit / mu above this is not identifiable [-].
    max_relative_sigma: float = 0.15
    # The model's own error in mu, relative (1 sigma), added in quadrature to the fit's
    # sigma (module notes 5): the RMS relative error of 50 station estimates (25 Dec,
    # loop-compare "both", 10 starts x 0.13-0.21) was 2.6 %; on 50 more (other starts,
    # --seed 1) 2.6 % again, and with this floor the truth was within 1 / 2 sigma_mu in
    # 78 % / 98 % of them (within 3 sigma_fit in 52 %).
    model_mu_floor: float = 0.03
    # Windows of the measured samples for the start: [0.1, 0.85] x T1; for the end: the
    # last ``end_window`` seconds of the record after the plan's end [s].
    start_window: tuple = (0.1, 0.85)
    end_window: float = 0.08
    # Knot spacing of the replayed hand motion [s] (model_vs_physics: 10 ms keeps the
    # tracking error, drops the 2 ms torque-loop jitter the rigid model over-reacts to).
    knot_dt: float = 0.01
    # Integration tolerances of the replays (looser than the planner's validation).
    rtol: float = 1e-7
    atol: float = 1e-10
    # Largest number of hand evaluations of one replay: a replay that needs more (a stiff
    # slide at a tiny relative speed; one ran > 15 min at true mu 0.19 with slide
    # feedback) is stopped and counts as a failed replay, and the reason says so.
    # Station replays measured: 32k-158k evaluations (0.17, thesis start, both loops).
    max_replay_evaluations: int = 500000
    # Relative speed at which a replayed slide counts as stopped [m/s]
    # (``simulate_pinch(stop_speed=...)``; its default 1e-7 is the planner validation's).
    # Coulomb friction is stiff as the relative speed runs down to the stop: on the saved
    # station observations of 25 Dec (loop-compare "both", 0.13-0.21) the replays at
    # 1e-7 needed 0.17-3+ million hand evaluations (25-65 s; most stopped at the budget)
    # and at 1e-6 41k-67k (1-1.5 s), with the same final r_f^B to 1e-3 mm and 1e-3 deg
    # wherever 1e-7 finished (README, issue 14: "The friction estimate's replays").
    replay_stop_speed: float = 1e-6
    # Also fit a scale of the limit surface's moment constant c to the rotation.
    fit_torsion: bool = False
    torsion_bounds: tuple = (0.3, 3.0)
    # Smallest observed rotation for the torsion fit [rad].
    min_rotation: float = math.radians(3.0)

    def __post_init__(self):
        if not self.fit_axes or any(a not in (0, 1, 2) for a in self.fit_axes):
            raise ValueError(f"fit_axes = {self.fit_axes!r} breaks 'non-empty subset of (0, 1, 2)'")
        lo, hi = self.mu_bounds
        if not 0 < lo < hi:
            raise ValueError(f"mu_bounds = {self.mu_bounds!r} breaks '0 < low < high'")
        check_positive("relative_step", self.relative_step)
        check_positive("max_relative_sigma", self.max_relative_sigma)
        check_positive("replay_stop_speed", self.replay_stop_speed)
        check_positive("max_relative_step", self.max_relative_step)
        if not 0.0 <= self.model_mu_floor < 1.0:
            raise ValueError(f"model_mu_floor = {self.model_mu_floor} breaks '0 <= floor < 1'")
        if isinstance(self.max_replay_evaluations, bool) or self.max_replay_evaluations < 1:
            raise ValueError(f"max_replay_evaluations = {self.max_replay_evaluations} breaks "
                             "'max_replay_evaluations >= 1'")
        if self.max_replays < 2:
            raise ValueError(f"max_replays = {self.max_replays} breaks 'max_replays >= 2'")
        if not self.bracket_factor > 1.0:
            raise ValueError(f"bracket_factor = {self.bracket_factor} breaks '> 1'")
        if isinstance(self.bracket_steps, bool) or not 0 <= self.bracket_steps <= 10:
            raise ValueError(f"bracket_steps = {self.bracket_steps} breaks '0 <= steps <= 10'")


@dataclasses.dataclass
class FrictionEstimate:
    """The estimate of one regrasp, or the reason it cannot be used."""

    # True when the data determine mu (then use ``mu``); False: keep the prior.
    identifiable: bool
    reason: str
    prior_mu: float
    # The least-squares mu and its standard deviation [-] (NaN when nothing was fitted).
    mu: float
    sigma_mu: float
    # Observed start and end of the slide (medians of the measured r_f^B) and their
    # standard errors [m, m, rad].
    r_start: np.ndarray
    r_end: np.ndarray
    r_end_std: np.ndarray
    # Model's final r_f^B at the estimate and the residual (model - observed) [m, m, rad].
    r_model: np.ndarray | None
    residual: np.ndarray | None
    # Every replay: (mu, moment-constant scale, final r_f^B (3)).
    replays: list
    wall_time: float
    # Torsional correction: scale of the moment constant c and its sigma; None when not
    # fitted; ``torsion_identifiable`` says whether to use it.
    torsion_scale: float | None = None
    sigma_torsion: float | None = None
    torsion_identifiable: bool = False
    torsion_reason: str = ""
    # The fit's own sigma (noise and curvature), without the model floor [-].
    sigma_fit: float = math.nan

    @property
    def mu_to_use(self) -> float:
        """mu when identifiable, otherwise the prior."""
        return self.mu if self.identifiable else self.prior_mu

    def summary(self) -> dict:
        """JSON-ready numbers (mm and degrees, labelled)."""
        def md(v):
            return None if v is None else [float(x) for x in np.asarray(v) * _SCALE]

        return {
            "identifiable": self.identifiable,
            "reason": self.reason,
            "prior_mu": self.prior_mu,
            "mu": self.mu,
            "sigma_mu": self.sigma_mu,
            "sigma_fit": self.sigma_fit,
            "mu_used": self.mu_to_use,
            "observed_slide_mm_mm_deg": md(self.r_end - self.r_start),
            "r_end_std_mm_mm_deg": md(self.r_end_std),
            "residual_model_minus_observed_mm_mm_deg": md(self.residual),
            "replays": len(self.replays),
            "torsion_scale": self.torsion_scale,
            "sigma_torsion": self.sigma_torsion,
            "torsion_identifiable": self.torsion_identifiable,
            "torsion_reason": self.torsion_reason,
            "wall_time_s": self.wall_time,
        }


def params_with_estimate(params: PinchGraspParams, estimate: FrictionEstimate | None
                         ) -> PinchGraspParams:
    """``params`` with mu (and the moment constant, when its correction is identifiable)
    replaced by the estimate; unchanged when the estimate is missing or not identifiable."""
    if estimate is None or not estimate.identifiable:
        return params
    changes = {"mu": float(estimate.mu)}
    if estimate.torsion_identifiable and estimate.torsion_scale is not None:
        changes["moment_constant"] = float(params.moment_constant * estimate.torsion_scale)
    return dataclasses.replace(params, **changes)


def _robust_mean(samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Median of (K, 3) samples and its standard error from the MAD-scaled scatter."""
    median = np.median(samples, axis=0)
    mad = 1.4826 * np.median(np.abs(samples - median), axis=0)
    return median, mad * math.sqrt(math.pi / 2) / math.sqrt(max(samples.shape[0], 1))


def _observed_slide(obs: SlideObservation, config: FrictionEstimatorConfig):
    t1 = obs.phase_times[0]
    t_plan_end = float(np.sum(obs.phase_times))
    r = obs.r_f_B_measured.copy()
    r[:, 2] = np.unwrap(r[:, 2])
    finite = np.all(np.isfinite(r), axis=1)
    t, r = obs.t_measured[finite], r[finite]
    lo, hi = config.start_window
    first = (t >= lo * t1) & (t <= hi * t1)
    t_last = float(t[-1]) if t.size else 0.0
    last = (t >= max(t_plan_end, t_last - config.end_window)) & (t <= t_last)
    if np.count_nonzero(first) < 3:
        raise ValueError(f"{np.count_nonzero(first)} measured samples in the first sticking "
                         f"phase [{lo * t1:.3f}, {hi * t1:.3f}] s; at least 3 are needed")
    if np.count_nonzero(last) < 3:
        raise ValueError(f"{np.count_nonzero(last)} measured samples after the plan's end "
                         f"({t_plan_end:.3f} s); at least 3 are needed")
    r_start, start_std = _robust_mean(r[first])
    r_end, end_std = _robust_mean(r[last])
    return r_start, start_std, r_end, end_std


def estimate_friction(observation: SlideObservation, *, params: PinchGraspParams | None = None,
                      config: FrictionEstimatorConfig | None = None) -> FrictionEstimate:
    """Least-squares effective mu of one executed regrasp (see the module notes).

    ``params.mu`` is the prior (the planner's friction), kept when the data cannot
    determine mu. Bad input raises ``ValueError``.
    """
    params = PinchGraspParams() if params is None else params
    config = FrictionEstimatorConfig() if config is None else config
    wall = time.perf_counter()
    obs = observation
    r_start, start_std, r_end, end_std = _observed_slide(obs, config)
    prior = float(params.mu)
    slide = r_end - r_start
    replays: list = []
    stiff: list = []  # mu of the replays stopped at max_replay_evaluations

    def result(identifiable, reason, mu=math.nan, sigma=math.nan, r_model=None):
        residual = None if r_model is None else r_model - r_end
        if stiff:
            reason += (f" ({len(stiff)} replay(s) stopped at max_replay_evaluations = "
                       f"{config.max_replay_evaluations}, stiff: mu = "
                       + ", ".join(f"{m:.3g}" for m in stiff) + ")")
        return FrictionEstimate(identifiable, reason, prior, float(mu), float(sigma), r_start,
                                r_end, end_std, r_model, residual, replays,
                                time.perf_counter() - wall)

    moved = math.hypot(slide[0], slide[1])
    if moved < config.min_slide[0] and abs(slide[2]) < config.min_slide[1]:
        return result(False, f"slide too short: observed {1e3 * moved:.2f} mm, "
                             f"{math.degrees(slide[2]):.2f} deg, below min_slide "
                             f"({1e3 * config.min_slide[0]:g} mm, "
                             f"{math.degrees(config.min_slide[1]):g} deg)")

    hand = _replay_hand(obs, config.knot_dt)
    axes = list(config.fit_axes)
    floor = np.asarray(config.model_floor, float)
    std = np.sqrt(end_std**2 + start_std**2 + floor**2)
    weights = 1.0 / std**2

    def replay(mu: float, torsion: float = 1.0) -> np.ndarray | None:
        p = params if torsion == 1.0 else dataclasses.replace(
            params, moment_constant=params.moment_constant * torsion)
        try:
            sim = simulate_pinch(budgeted(hand, config.max_replay_evaluations), r_start, p,
                                 mu=mu, settle_time=0.1, rtol=config.rtol, atol=config.atol,
                                 onset_hold_speed=1e-4, stop_speed=config.replay_stop_speed)
        except SimulationBudgetExceeded:
            stiff.append(float(mu))
            replays.append((float(mu), float(torsion), None, True))
            return None, True
        final = np.asarray(sim.final_r_f_B, float).copy() if sim.success else None
        if final is not None:
            final[2] = r_end[2] + math.remainder(final[2] - r_end[2], 2 * math.pi)
        slid = any(what.startswith("slip") for _, what in sim.events)
        replays.append((float(mu), float(torsion),
                        None if final is None else final.tolist(), slid))
        return final, slid

    lo, hi = config.mu_bounds
    mu0 = min(max(prior, lo), hi)
    f0, slid0 = replay(mu0)
    # The model losing the grasp on the executed hand motion means it slides much
    # farther than what was observed (the physics kept the grasp): mu is above the
    # prior. Step up until the model keeps it (with slide feedback the executed motion
    # is more aggressive than the plan, and a prior below the truth often loses it).
    bracket = 0
    while f0 is None and bracket < config.bracket_steps and mu0 < hi:
        bracket += 1
        mu0 = min(mu0 * config.bracket_factor, hi)
        f0, slid0 = replay(mu0)
    if f0 is None:
        tried = f"the prior mu = {prior:g}" + (f" up to {mu0:.3g}" if bracket else "")
        return result(False, f"the model lost the grasp from {tried}")
    budget = config.max_replays + bracket
    if not slid0 and moved < 3 * config.min_slide[0]:
        return result(False, "sticking throughout: the model at the prior does not slip "
                             "and the observed slide is small; nothing determines mu")

    def cost_terms(final):
        return (final - r_end)[axes] * np.sqrt(weights[axes])

    mu_a, f_a = mu0, f0
    mu_b = min(mu0 * (1 + config.relative_step), hi)
    f_b, _ = replay(mu_b)
    if f_b is None:
        mu_b = max(mu0 * (1 - config.relative_step), lo)
        f_b, _ = replay(mu_b)
        if f_b is None:
            return result(False, "the model lost the grasp near the prior mu")
    mu_best, f_best = (mu_a, f_a)
    jac = None
    at_bound = False
    while len(replays) < budget:
        jac = (cost_terms(f_b) - cost_terms(f_a)) / (mu_b - mu_a)
        info = float(jac @ jac)
        res_a, res_b = cost_terms(f_a), cost_terms(f_b)
        best_res, mu_best, f_best = min(((res_a @ res_a, mu_a, f_a), (res_b @ res_b, mu_b, f_b)),
                                        key=lambda x: x[0])
        if info <= 0 or not math.isfinite(info):
            break
        step = -float(jac @ cost_terms(f_best)) / info
        reach = config.max_relative_step * mu_best
        mu_new = min(max(mu_best + min(max(step, -reach), reach), lo), hi)
        at_bound = mu_new in (lo, hi)
        if abs(mu_new - mu_best) < config.tolerance * mu_best:
            break
        f_new, _ = replay(mu_new)
        while f_new is None and len(replays) < budget:
            # The model lost the grasp there (far overshoot): backtrack halfway.
            mu_new = 0.5 * (mu_new + mu_best)
            f_new, _ = replay(mu_new)
        if f_new is None:
            break
        # Keep the newest point and the better of the two previous ones (secant pair).
        mu_a, f_a = mu_best, f_best
        mu_b, f_b = mu_new, f_new
        new_res = cost_terms(f_new)
        if new_res @ new_res <= best_res:
            mu_best, f_best = mu_new, f_new
    if jac is None:
        return result(False, "no Jacobian: the replays failed")
    info = float(jac @ jac)
    res = cost_terms(f_best)
    dof = len(axes) - 1
    chi2 = float(res @ res)
    inflate = math.sqrt(max(1.0, chi2 / dof)) if dof >= 1 else 1.0
    sigma = inflate / math.sqrt(info) if info > 0 else math.inf
    estimate = result(True, f"fitted to the final r_f^B axes {axes} in {len(replays)} replays",
                      mu_best, math.hypot(sigma, config.model_mu_floor * mu_best), f_best)
    estimate.sigma_fit = float(sigma)
    if not slid0 and sigma > config.max_relative_sigma * mu_best:
        estimate.identifiable = False
        estimate.reason = "sticking throughout at the prior; the fit is not determined"
    elif sigma > config.max_relative_sigma * mu_best:
        estimate.identifiable = False
        estimate.reason = (f"not identifiable: sigma_fit = {sigma:.3g} is more than "
                           f"{config.max_relative_sigma:g} x mu = {mu_best:.3g} (the final "
                           "pose hardly depends on mu for this slide)")
    elif at_bound and mu_best in (lo, hi):
        estimate.identifiable = False
        estimate.reason = f"the fit ended at the bound mu = {mu_best:g} of mu_bounds"
    if config.fit_torsion and estimate.identifiable:
        _fit_torsion(estimate, replay, config, r_end, std, slide)
    estimate.wall_time = time.perf_counter() - wall
    return estimate


def _fit_torsion(estimate: FrictionEstimate, replay, config, r_end, std, slide) -> None:
    """Scale of the moment constant fitted to the observed rotation, mu held (notes 7)."""
    if abs(slide[2]) < config.min_rotation:
        estimate.torsion_scale, estimate.torsion_identifiable = 1.0, False
        estimate.torsion_reason = (f"rotation {math.degrees(slide[2]):.2f} deg below "
                                   f"min_rotation {math.degrees(config.min_rotation):g} deg")
        return
    mu = estimate.mu
    lo, hi = config.torsion_bounds
    s_a, th_a = 1.0, estimate.r_model[2]
    s_b = 0.8
    f_b, _ = replay(mu, s_b)
    if f_b is None:
        estimate.torsion_reason = "the model lost the grasp with the torsion scaled"
        return
    th_b = f_b[2]
    for _ in range(3):
        slope = (th_b - th_a) / (s_b - s_a)
        if slope == 0 or not math.isfinite(slope):
            break
        s_new = min(max(s_b + (r_end[2] - th_b) / slope, lo), hi)
        if abs(s_new - s_b) < 0.01:
            s_a, th_a = s_b, th_b
            break
        f_new, _ = replay(mu, s_new)
        if f_new is None:
            break
        s_a, th_a, s_b, th_b = s_b, th_b, s_new, f_new[2]
    slope = (th_b - th_a) / (s_b - s_a) if s_b != s_a else 0.0
    sigma = abs(std[2] / slope) if slope else math.inf
    estimate.torsion_scale = float(s_b)
    estimate.sigma_torsion = float(sigma)
    ok = math.isfinite(sigma) and sigma < 0.25 * s_b and lo < s_b < hi
    estimate.torsion_identifiable = bool(ok)
    estimate.torsion_reason = ("fitted to the rotation" if ok else
                               f"not identifiable: scale {s_b:.3g} +- {sigma:.3g}")


def _replay_hand(obs: SlideObservation, knot_dt: float) -> HandMotion:
    """The executed hand motion as a C1 Hermite spline through (pose, velocity) every
    ``knot_dt`` (as :mod:`hardware_sim.pinch.model_vs_physics` replays it)."""
    check_positive("knot_dt", knot_dt)
    t, q, v = obs.t_hand, obs.q_hand, obs.v_hand
    index = np.unique(np.append(np.searchsorted(t, np.arange(t[0], t[-1], knot_dt)),
                                t.size - 1))
    index = index[np.concatenate([[True], np.diff(t[index]) > 1e-9])]
    if index.size < 2:
        raise ValueError(f"knot_dt = {knot_dt:g} s leaves fewer than 2 knots")
    return HandMotion.from_trajectory(hermite(t[index], q[index], v[index]))
