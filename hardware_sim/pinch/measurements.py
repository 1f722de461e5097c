"""Print the station's measured numbers: ``python -m hardware_sim.pinch.measurements``.

The same experiments as the tests (which assert bounds), printed as numbers for the
docs: sticking creep, sliding vs the 1-DOF Coulomb estimate (Sec. 4.1), hand tracking
error (Fig. 4.14 analog), vision delay statistics (Sec. 3.2.1) and CAF vs raw error
(Sec. 3.3). Benchmarks (real-time factor, overhead) are ``drake-slide bench --only
'station.*'``.
"""

from __future__ import annotations

import math

import numpy as np

from hardware_sim.common.vision import ESTIMATE_LAYOUT, DelayModel, expected_delay_moments
from hardware_sim.pinch.executor import StationExecutor
from hardware_sim.pinch.hand_motion import (
    minimum_jerk_hand_motion,
    plan_from_hand_motion,
    velocity_pulse_hand_motion,
)
from hardware_sim.pinch.models import exact_arm3r
from hardware_sim.pinch.scenario import VisionConfig, load_scenario

__all__ = ["coulomb_slip", "main"]


def coulomb_slip(t, p_hand, p_object0, a_f):
    """Slip of the hand relative to the object by the 1-DOF Coulomb model (Sec. 4.1).

    The object's velocity follows the hand's at most at the friction-limited acceleration
    a_f = mu (f_N1 + f_N2) / m; integrated like the plant (velocity, then position).
    """
    dt = np.diff(t)
    v_hand = np.diff(p_hand, axis=0) / dt[:, None]
    v = np.zeros(p_hand.shape[1])
    p = np.array(p_object0, float)
    for k in range(len(dt)):
        dv = v_hand[k] - v
        norm = np.linalg.norm(dv)
        if norm > a_f * dt[k]:
            dv *= a_f * dt[k] / norm
        v = v + dv
        p = p + dt[k] * v
    return (p_hand[-1] - p) - (p_hand[0] - p_object0)


def _creep(delta):
    scenario = load_scenario()
    executor = StationExecutor(scenario=scenario)
    r0 = executor.true_relative_pose()
    executor._advance(executor.time + 0.5)
    hold = np.linalg.norm(executor.true_relative_pose()[:2] - r0[:2]) / 0.5
    motion = minimum_jerk_hand_motion(start=scenario.initial.hand.pose, delta=delta,
                                      duration=1.0)
    result = executor.execute(plan_from_hand_motion(
        motion, r_f_B=scenario.initial.grasp.r_f_B, arm=exact_arm3r()))
    r, t = result.trace.r_f_B, result.trace.t
    return hold, np.linalg.norm(r[-1, :2] - r[0, :2]) / (t[-1] - t[0]), result


def _slide(friction: float):
    scenario = load_scenario(scenario_name="Centered",
                             scenario_text=f"{{contact: {{friction: {friction}}}}}")
    executor = StationExecutor(scenario=scenario)
    angle = math.radians(120.0)
    motion = velocity_pulse_hand_motion(start=scenario.initial.hand.pose,
                                        direction=[math.cos(angle), math.sin(angle)],
                                        peak_speed=0.5, rise_time=0.045, fall_time=0.2,
                                        hold_before=0.05, hold_after=0.1)
    result = executor.execute(plan_from_hand_motion(
        motion, r_f_B=scenario.initial.grasp.r_f_B, arm=exact_arm3r()))
    t = result.trace.t
    hand = result.trace.q_hand[:, :2]
    obj = result.trace.q_object[:, :2]
    slip = (hand[-1] - obj[-1]) - (hand[0] - obj[0])
    a_f = friction * (2 * 0.05 * 7.0 / 0.17 + 0.049 * 9.81) / 0.049
    return slip, coulomb_slip(t, hand, obj[0], a_f), result


def _caf_vs_raw():
    scenario = load_scenario()
    executor = StationExecutor(scenario=scenario)
    motion = minimum_jerk_hand_motion(start=scenario.initial.hand.pose,
                                      delta=[-0.06, 0.08, 0.0], duration=0.4,
                                      hold_before=0.02)
    result = executor.execute(plan_from_hand_motion(
        motion, r_f_B=scenario.initial.grasp.r_f_B, arm=exact_arm3r()))
    station, context = executor.station, executor.simulator.get_context()
    data = station.loggers["object.estimate"].FindLog(context).data()
    log = station.loggers["plant_state"].FindLog(context)
    times, states = log.sample_times(), log.data()
    t0 = result.station_time_plan_start
    t_query = data[ESTIMATE_LAYOUT["t_query"]]
    plant, fk = station.plant, station.plant.CreateDefaultContext()
    caf, raw = [], []
    for j in np.nonzero((t_query > t0 + 0.05) & (t_query < t0 + 0.4))[0]:
        i = int(np.searchsorted(times, t_query[j] - 1e-9))
        plant.SetPositions(fk, states[: plant.num_positions(), i])
        truth = station.object_body.EvalPoseInWorld(fk).translation()[:2]
        caf.append(data[ESTIMATE_LAYOUT["pose"], j][:2] - truth)
        raw.append(data[ESTIMATE_LAYOUT["raw_pose"], j][:2] - truth)
    return (float(np.sqrt(np.mean(np.square(caf)))), float(np.sqrt(np.mean(np.square(raw)))),
            result)


def main() -> None:
    np.set_printoptions(precision=4, suppress=True)
    hold, translate, result = _creep([0.02, 0.01, 0.0])
    print(f"sticking creep: hold {hold * 1e6:.3f} um/s; gentle 2.2 cm translation in 1 s "
          f"{translate * 1e6:.3f} um/s")
    _, rotate, _ = _creep([0.0, 0.0, 0.1])
    print(f"  gentle 0.1 rad turn in 1 s: {rotate * 1e6:.2f} um/s (time-stepping drift, "
          "halves with the time step)")
    units = np.array([1e3, 1e3, 180 / math.pi])
    print(f"  hand tracking, gentle move: mean abs {result.hand_tracking_mean_abs * units}, "
          f"std {result.hand_tracking_std * units} [mm, mm, deg]")
    slip, predicted, res = _slide(0.1)
    error = np.linalg.norm(slip - predicted) / np.linalg.norm(predicted)
    print(f"sliding, mu = 0.1, 21 m/s^2 rise: slip {slip * 1e3} mm vs 1-DOF Coulomb "
          f"{predicted * 1e3} mm: |difference| = {100 * error:.2f} % of the slip")
    print(f"  hand tracking, sharp move: mean abs {res.hand_tracking_mean_abs * units}, std "
          f"{res.hand_tracking_std * units} [mm, mm, deg] (Fig. 4.14: [1.02, 2.56, 0.296], "
          "[1.04, 2.75, 0.27])")
    config = VisionConfig()
    model = DelayModel(config, seed=0, n_bodies=2)
    delays = np.array([model.delay(k) for k in range(100_000)])
    mean, std = expected_delay_moments(config)
    print(f"vision delay over 1e5 frames: mean {delays.mean() * 1e3:.4f} ms (model "
          f"{mean * 1e3:.4f}), std {delays.std() * 1e3:.4f} ms (model {std * 1e3:.4f}), "
          f"max {delays.max() * 1e3:.2f} ms")
    caf, raw, _ = _caf_vs_raw()
    print(f"object position error at 0.47 m/s peak: CAF RMS {caf * 1e3:.3f} mm, newest raw "
          f"sample RMS {raw * 1e3:.3f} mm")


if __name__ == "__main__":
    main()
