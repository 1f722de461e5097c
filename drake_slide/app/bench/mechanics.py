"""Benchmarks of the chapter-4 mechanics core; imported by the registry (``drake-slide bench``).

* ``limit_surface.gamma_1e5``: Gamma(v) (Eq. 4.10) over 10^5 velocities in one call,
  against a per-row Python loop of ``numpy.linalg.solve`` + sqrt (timed on 2000 rows
  and scaled to 10^5). Target 20 ms.
* ``pinch.numeric_ls_24x12``: the numeric limit surface (B.13-B.17) over the 24 x 12
  COR grid of the ``limit-surface`` report, against ``scipy.integrate.dblquad`` on 6 of
  those CORs (3 components each, asked for the polar rule's measured accuracy on them,
  ~2e-4 of the pad's semi-axes) scaled to 288 CORs. Target 0.5 s.
* ``pinch_sim.regrasp_2p3s``: the analytic stick/slip simulator over the 2.3 s regrasp
  of :func:`regrasp_motion` (gentle move, sharp move that slides with rotation, gentle
  stop), against the same model integrated by a fixed-step RK4 at 0.1 ms with a
  per-step stick check. Target 0.2 s.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from pydrake.trajectories import PiecewisePolynomial
from scipy.integrate import dblquad

from drake_slide.app.bench import harness as bench
from drake_slide.limit_surface import limit_surface_wrench
from drake_slide.limit_surface_study import cor_grid
from drake_slide.params import PinchGraspParams
from drake_slide.pinch import PinchGrasp, gamma_max, numeric_limit_surface, pressure_model
from drake_slide.pinch_sim import HandMotion, simulate_pinch
from drake_slide.planar_dynamics import (
    relative_pose_body,
    sticking_object_motion,
    sticking_wrench,
)

__all__ = ["regrasp_motion", "rk4_pinch_simulation"]


# ---------------------------------------------------------------------------------------
# limit_surface.gamma_1e5
# ---------------------------------------------------------------------------------------

_GAMMA_DESCRIPTION = "Gamma(v) (Eq. 4.10) for 1e5 velocities, one SPD A, one call"


@bench.register("limit_surface.gamma_1e5", _GAMMA_DESCRIPTION)
def bench_gamma_1e5(quick: bool) -> bench.BenchResult:
    rng = np.random.default_rng(1)
    params = PinchGraspParams()
    a = PinchGrasp(params).limit_surfaces(np.array([0.012, 0.02]))[1]  # a real A2
    v = rng.normal(size=(100_000, 3)) * [0.1, 0.1, 4.0]
    subset = 2000
    scale_up = v.shape[0] / subset

    def ours():
        return limit_surface_wrench(a, v)

    def baseline():
        out = np.empty((subset, 3))
        for i in range(subset):
            w = np.linalg.solve(a, v[i])
            out[i] = w / math.sqrt(v[i] @ w)
        return out

    difference = float(np.max(np.abs(ours()[:subset] - baseline())))
    repeats = 3 if quick else 9
    result = bench.compare(
        name="limit_surface.gamma_1e5",
        description=_GAMMA_DESCRIPTION,
        run=ours,
        baseline=lambda: (baseline(), None)[1],
        baseline_name=f"per-row numpy.linalg.solve loop on {subset} rows, scaled x{scale_up:g}",
        unit="ms",
        scale=1e3,
        repeats=repeats,
        limit=20.0,
        extra={"max |ours - baseline| [N]": f"{difference:.2e}"},
    )
    # The baseline was timed on `subset` rows: scale its numbers to 1e5 rows.
    result.baseline_median *= scale_up
    result.baseline_p25 *= scale_up
    result.baseline_p75 *= scale_up
    return result


# ---------------------------------------------------------------------------------------
# pinch.numeric_ls_24x12
# ---------------------------------------------------------------------------------------

_NUMERIC_DESCRIPTION = "numeric pad limit surface (B.13-B.17), 24 x 12 CORs, 24 x 96 nodes"


def _dblquad_wrench(params, model, lc, psi, epsabs):
    """[f_x, f_y, m_z] for one COR by scipy.integrate.dblquad over the disc (B.16, B.17)."""
    a, mu = params.patch_radius, params.mu
    out = []
    for component in range(3):
        def integrand(x, y, component=component):
            nx, ny = lc * math.cos(psi) - y, lc * math.sin(psi) + x
            lam = math.hypot(nx, ny)
            if lam == 0.0:
                return 0.0
            p = model.c2 + model.k * y
            if component == 0:
                return -mu * p * nx / lam
            if component == 1:
                return -mu * p * ny / lam
            return -mu * p * (x * ny - y * nx) / lam

        value, _ = dblquad(integrand, -a, a, lambda y: -math.sqrt(max(a * a - y * y, 0.0)),
                           lambda y: math.sqrt(max(a * a - y * y, 0.0)),
                           epsabs=epsabs[component], epsrel=0.0)
        out.append(value)
    return np.array(out)


@bench.register("pinch.numeric_ls_24x12", _NUMERIC_DESCRIPTION)
def bench_numeric_ls(quick: bool) -> bench.BenchResult:
    params = PinchGraspParams()
    gamma = 0.5 * gamma_max(params)
    cors = cor_grid(params.patch_radius)
    model = pressure_model(params, gamma)
    scales = params.mu * model.f_n2 * np.array([1.0, 1.0, params.moment_constant
                                                * params.patch_radius])
    subset = cors[::48]  # 6 CORs from l_c = 0.02 a (inside the patch) to 50 a

    def ours():
        return numeric_limit_surface(params, gamma, cors)

    # dblquad is asked for the accuracy the polar rule reaches on the same CORs.
    reference = numeric_limit_surface(params, gamma, subset, n_radial=128, n_angular=512)
    error_ours = float(np.max(np.abs((ours()[::48] - reference) / scales)))
    epsabs = max(error_ours, 1e-6) * scales

    def baseline():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # dblquad warns on the singular inside CORs
            return np.array([_dblquad_wrench(params, model, lc, psi, epsabs)
                             for lc, psi in subset])

    error_base = float(np.max(np.abs((baseline() - reference) / scales)))
    scale_up = len(cors) / len(subset)
    result = bench.compare(
        name="pinch.numeric_ls_24x12",
        description=_NUMERIC_DESCRIPTION,
        run=ours,
        baseline=baseline,
        baseline_name=f"scipy dblquad at the same accuracy on {len(subset)} CORs, "
                      f"scaled x{scale_up:g}",
        unit="s",
        repeats=3 if quick else 7,
        limit=0.5,
        extra={"error vs 128 x 512 reference / S (ours, dblquad)":
               f"{error_ours:.1e}, {error_base:.1e}"},
    )
    result.baseline_median *= scale_up
    result.baseline_p25 *= scale_up
    result.baseline_p75 *= scale_up
    return result


# ---------------------------------------------------------------------------------------
# pinch_sim.regrasp_2p3s
# ---------------------------------------------------------------------------------------


def regrasp_motion() -> tuple[HandMotion, np.ndarray, PiecewisePolynomial]:
    """A representative 2.3 s regrasp of the Table 4.2 pinch: (hand, r_B0, trajectory).

    Three cubic-Hermite phases of the finger frame [x, y, theta] (constant acceleration
    within each, jumps at the breaks): 0-1.0 s a gentle move to 0.4 m/s (0.4 m/s^2,
    sticks); 1.0-1.1 s a sharp reversal to -1.6 m/s with a turn to 4 rad/s (-20 m/s^2,
    40 rad/s^2: above a_o = mu (|f_N1| + f_N2) / m = 15 m/s^2, slides with rotation);
    1.1-2.3 s a gentle stop. The finger starts off-centre at r_B0 = [20, 10] mm.
    """
    times = np.array([0.0, 1.0, 1.1, 2.3])
    velocities = np.array([[0.0, 0.0, 0.0], [0.4, 0.2, 0.0], [-1.6, -0.5, 4.0], [0.0, 0.0, 0.0]])
    positions = [np.zeros(3)]
    for k in range(3):  # positions that make the velocity linear (constant acceleration)
        positions.append(positions[-1] + (times[k + 1] - times[k]) * 0.5
                         * (velocities[k] + velocities[k + 1]))
    trajectory = PiecewisePolynomial.CubicHermite(times, np.array(positions).T, velocities.T)
    hand = HandMotion.from_trajectory(trajectory, breaks=tuple(times[1:-1]))
    return hand, np.array([0.02, 0.01, 0.0]), trajectory


def rk4_pinch_simulation(hand: HandMotion, r_B0, params: PinchGraspParams, *,
                         dt: float = 1e-4, settle_time: float = 1.0,
                         stop_speed: float | None = None) -> dict:
    """The same stick/slip model as :func:`simulate_pinch`, by fixed-step RK4 (a baseline).

    While sticking, every step checks the gauge of the required wrench (Eq. 4.13) w.r.t.
    the pinch GLS; at slip the motion is integrated by RK4 steps of Eqs. (4.10, 4.16)
    (slip starts along the GLS normal of the required wrench). After each sliding step,
    when the relative speed (angular part scaled by the patch radius) is below
    ``stop_speed`` or has reversed, the object sticks if the required wrench is inside
    the GLS, else it slides on. Mode switches are resolved to one step (no event
    location). The default ``stop_speed`` is 2 a_o dt, twice the velocity change
    friction makes in one step: near v = 0 the RK4 stages straddle the friction
    discontinuity, so the step never lands on v = 0 and can settle on a spurious creep
    below that level.
    """
    pinch = PinchGrasp(params)
    if stop_speed is None:
        stop_speed = 2.0 * pinch.max_friction_force / params.object_mass * dt
    mass = np.array([params.object_mass, params.object_mass, params.object_inertia])
    weights = np.array([1.0, 1.0, params.patch_radius])
    gravity = params.gravity_wrench
    n_steps = int(round((hand.end + settle_time - hand.start) / dt))
    t_grid = hand.start + dt * np.arange(n_steps + 1)
    # Hand samples at all step ends and midpoints, evaluated once.
    q_all, qd_all, qdd_all = hand(np.concatenate([t_grid, t_grid[:-1] + 0.5 * dt]))
    mid = n_steps + 1

    def relative(y, qf, qfd):
        r_f = qf - y[:3]
        return r_f, qfd - np.array([y[3] - r_f[1] * y[5], y[4] + r_f[0] * y[5], y[5]])

    def rhs(y, qf, qfd, direction):
        r_f, v = relative(y, qf, qfd)
        if np.linalg.norm(v * weights) < 1e-12:
            v = direction
        f = pinch.friction_wrench(r_f[:2], v)
        wrench = np.array([f[0], f[1], f[2] - r_f[1] * f[0] + r_f[0] * f[1]])
        return np.concatenate([y[3:], (wrench + gravity) / mass])

    def stick_check(k, r_b, gls):
        """(gauge result, object pose, object velocity) if rigidly attached at step k."""
        qo, qod, qodd = sticking_object_motion(q_all[k][None], qd_all[k][None],
                                               qdd_all[k][None], r_b[None])
        f = sticking_wrench(params, qodd)[0]
        c, s = math.cos(qo[0, 2]), math.sin(qo[0, 2])
        f_body = np.array([c * f[0] + s * f[1], -s * f[0] + c * f[1], f[2]])
        return gls.solve_gauge(f_body[None]), qo[0], qod[0]

    r_b = np.asarray(r_B0, dtype=float).copy()
    gls = pinch.grasp_limit_surface(r_b[:2])
    sliding, state, direction, previous = False, None, None, None
    events = []
    for k in range(n_steps):
        if not sliding:
            result, qo, qod = stick_check(k, r_b, gls)
            if result.gauge[0] < 1.0:
                continue
            sliding, previous = True, None
            state = np.concatenate([qo, qod])
            c, s = math.cos(qo[2]), math.sin(qo[2])
            u = result.normal[0]  # body-axes twist of the hand relative to the object
            u = np.array([c * u[0] - s * u[1], s * u[0] + c * u[1], u[2]])
            p = np.array([c * r_b[0] - s * r_b[1], s * r_b[0] + c * r_b[1]])
            direction = np.array([u[0] - p[1] * u[2], u[1] + p[0] * u[2], u[2]])  # G^T u
            events.append((float(t_grid[k]), "slip starts"))
        k1 = rhs(state, q_all[k], qd_all[k], direction)
        k2 = rhs(state + 0.5 * dt * k1, q_all[mid + k], qd_all[mid + k], direction)
        k3 = rhs(state + 0.5 * dt * k2, q_all[mid + k], qd_all[mid + k], direction)
        k4 = rhs(state + dt * k3, q_all[k + 1], qd_all[k + 1], direction)
        state = state + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        _, v = relative(state, q_all[k + 1], qd_all[k + 1])
        weighted = v * weights
        reversed_ = previous is not None and weighted @ previous < 0.0
        previous = weighted
        if np.linalg.norm(weighted) < stop_speed or reversed_:
            r_b_new = relative_pose_body(state[:3], q_all[k + 1])
            gls_new = pinch.grasp_limit_surface(r_b_new[:2])
            if stick_check(k + 1, r_b_new, gls_new)[0].gauge[0] < 1.0:
                r_b, gls, sliding = r_b_new, gls_new, False
                events.append((float(t_grid[k + 1]), "stick"))
            elif np.linalg.norm(weighted) > 0.0:
                direction = v
    if sliding:
        r_b = relative_pose_body(state[:3], q_all[n_steps])
    return {"final_r_f_B": r_b, "events": events}


def _intervals(events) -> str:
    starts = [t for t, what in events if what.startswith("slip")]
    stops = [t for t, what in events if what == "stick"]
    return ", ".join(f"[{a:.4f}, {b:.4f}]" for a, b in zip(starts, stops))


_SIM_DESCRIPTION = "analytic stick/slip pinch simulator, 2.3 s regrasp (+1 s settle)"


@bench.register("pinch_sim.regrasp_2p3s", _SIM_DESCRIPTION)
def bench_regrasp(quick: bool) -> bench.BenchResult:
    params = PinchGraspParams()
    hand, r_b0, _ = regrasp_motion()

    def ours():
        return simulate_pinch(hand, r_b0, params)

    def baseline():
        return rk4_pinch_simulation(hand, r_b0, params)

    ours_result, base_result = ours(), baseline()
    difference = np.abs(ours_result.final_r_f_B - base_result["final_r_f_B"])
    slides = ours_result.slide_intervals()
    result = bench.compare(
        name="pinch_sim.regrasp_2p3s",
        description=_SIM_DESCRIPTION,
        run=ours,
        baseline=baseline,
        baseline_name="fixed-step RK4 at 0.1 ms with a per-step stick check (same model)",
        unit="s",
        repeats=1 if quick else 3,
        limit=0.2,
        warmup=False,
        extra={
            "slide intervals [s] (ours)": ", ".join(f"[{a:.4f}, {b:.4f}]" for a, b in slides),
            "final r_f^B [mm, mm, deg] (ours)": np.array2string(
                ours_result.final_r_f_B * [1e3, 1e3, 180 / math.pi], precision=4),
            "|ours - RK4| final r_f^B [m, m, rad]": ", ".join(f"{d:.1e}" for d in difference),
            "RK4 slide intervals [s]": _intervals(base_result["events"]),
        },
    )
    return result
