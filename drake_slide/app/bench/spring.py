"""Benchmarks of the ch. 5 programs; imported by the registry (``drake-slide bench``).

* ``spring.fcmap_100x100``: the FCmap of Sec. 5.7.3.1 on the 100 x 100 grid, i.e.
  Eq. (5.40) and the force-balance LP (5.41) at every grid point where both fingers
  push, with one CLP ``MathematicalProgram`` re-solved per point, against the same map
  with ``scipy.optimize.linprog`` (HiGHS) per point. Target 1 s.
* ``spring.identify_5000``: the Sec. 5.7.2 identification on the synthetic 5000-sample
  experiment (seed 0): ``scipy.optimize.least_squares(loss="soft_l1")`` with the
  Jacobian from one batched simulation (ours), against the same call with scipy's own
  one-simulation-per-column finite differences, same 7 identifiable parameters.
  Target 30 s. (The one-program SNOPT variant, ``method="snopt"``, is not benchmarked
  here: it took 452 s for the same minimiser on this machine.)
"""

import numpy as np

from drake_slide.app.bench import harness as bench
from drake_slide.params import SpringGraspParams
from planning.spring import identify
from planning.spring.fcmap import SpringRegraspConfig, compute_fcmap

__all__ = ["least_squares_baseline"]


@bench.register("spring.fcmap_100x100",
                "FCmap 100x100: Eq. (5.40) + LP (5.41) per pushing point, CLP via "
                "MathematicalProgram")
def bench_fcmap(quick: bool) -> bench.BenchResult:
    config = SpringRegraspConfig(grid_size=100)
    reference = compute_fcmap(config)
    baseline_map = compute_fcmap(config, solver="linprog")
    agree = bool(np.array_equal(reference.feasible, baseline_map.feasible))
    return bench.compare(
        name="spring.fcmap_100x100",
        description="FCmap 100x100 (Eq. 5.40 + LP 5.41, CLP via MathematicalProgram)",
        run=lambda: compute_fcmap(config),
        baseline=lambda: compute_fcmap(config, solver="linprog"),
        baseline_name="same map, scipy.optimize.linprog (HiGHS) per point",
        repeats=2 if quick else 5,
        warmup=False,
        limit=1.0,
        extra={
            "LPs per map": reference.lp_solves,
            "feasible fraction": reference.feasible_fraction,
            "CLP ms per LP": 1e3 * reference.lp_time / reference.lp_solves,
            "linprog ms per LP": 1e3 * baseline_map.lp_time / baseline_map.lp_solves,
            "feasibility identical": agree,
        },
    )


def least_squares_baseline(trajectory, *, stride: int = 10, huber_delta: float = 1e-4):
    """scipy least_squares (soft_l1 = pseudo-Huber) on the 7 identifiable parameters,
    scipy's own finite differences (one simulation per Jacobian column)."""
    from scipy.optimize import least_squares

    guess = SpringGraspParams.initial_guess()
    theta0 = identify._params_to_theta(guess)
    model = identify._Model(trajectory, identify.ExtrudedObject(), stride, 0.1)
    sums = np.array([theta0[1] + theta0[2], theta0[3] + theta0[4]])
    phi0 = np.array([theta0[0], theta0[1], theta0[3], *theta0[5:9]])
    scale = np.array([0.01, 10.0, 10.0, 1e-3, 1e-3, 1e-3, 1e-3])

    def residuals(x):
        theta = identify._reduced_to_full(theta0, phi0 + scale * x, sums)
        return model.residuals(theta[None])[0]

    result = least_squares(residuals, np.zeros(7), loss="soft_l1", f_scale=huber_delta,
                           diff_step=1e-4, x_scale=1.0)
    return identify._reduced_to_full(theta0, phi0 + scale * result.x, sums)


@bench.register("spring.identify_5000",
                "identification (Sec. 5.7.2) on the synthetic 5000-sample experiment")
def bench_identify(quick: bool) -> bench.BenchResult:
    samples = 1000 if quick else 5000
    trajectory = identify.make_synthetic_trajectory(seed=0, samples=samples)
    truth = SpringGraspParams()
    result = identify.identify_spring_parameters(trajectory)
    summary = result.summary(truth)
    extra = {
        "samples": samples,
        "solver": result.solver,
        "error in sigma": {k: round(v, 2) for k, v in summary["error_in_sigma"].items()},
        "mu": f"{result.parameters.mu:.4f} +- {result.std['mu']:.4f} (truth {truth.mu})",
        "mean |r| [mm]": round(1e3 * result.mean_abs_error, 4),
    }
    theta_ls = least_squares_baseline(trajectory)
    extra["least_squares mu"] = round(float(theta_ls[0]), 4)
    return bench.compare(
        name="spring.identify_5000",
        description=f"identify mu, K1, K2, p01, p02 from {samples} samples",
        run=lambda: identify.identify_spring_parameters(trajectory),
        baseline=lambda: least_squares_baseline(trajectory),
        baseline_name="least_squares with scipy's own 2-point Jacobian, same simulation",
        repeats=1 if quick else 3,
        warmup=False,
        limit=30.0,
        extra=extra,
    )
