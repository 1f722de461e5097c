"""How good is the analytic model? The same hand motion on the model and on the physics.

For a motion the station executed, :func:`analytic_replay` feeds the hand motion the
station *actually* produced (finger contact frame from the encoders and the forward
kinematics, ``result.trace.q_hand``, with its exact velocity from the joint
velocities, ``result.trace.v_hand``) to the analytic pinch simulator
(:func:`drake_slide.pinch_sim.simulate_pinch`: ellipsoidal limit surfaces,
uniform-pressure pads, rigid stick/slip) from the station's true r_f^B at the plan's
start, with the station's friction. :func:`compare_execution` reports both final r_f^B
and their difference: what remains is the model error (ellipsoid limit surface vs
hydroelastic patch contact, compliant pads and regularised friction, out-of-plane
motion), not tracking or vision error.

The actual motion is passed as a C1 cubic Hermite spline through the exact (pose,
velocity) every ``knot_dt`` (default 10 ms): it keeps the tracking error up to ~50 Hz
and drops the acceleration jitter of the 500 Hz torque loop (torque steps every 2 ms:
~10 m/s^2 rms at the pad, peaks at the sticking limit mu (f_N1 + f_N2) / m = 16 m/s^2).
The rigid analytic model is very sensitive to that jitter: measured on the thesis
regrasp, knots of 20/10/5/2 ms put its final y at -18.4/-17.8/-17.8/-16.6 mm against the
physics' -13.0 mm, and 1 ms knots (every plant step) make it micro-slip from the first
millisecond and stop after 10^4 stick/slip switches (-15.6 mm) after 84 s of
integration, against 3-4 s at 10 ms. So part of the difference is the model's
rigid-contact response to high-frequency jitter the compliant physics filters.

:func:`seeded_station_motions` adds plans from seeded perturbed starts, each executed on
a fresh station whose arm starts at the plan's start (no approach).
"""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np

from drake_slide.checks import check_positive
from drake_slide.params import PinchGraspParams
from drake_slide.pinch_sim import HandMotion, PinchSimResult, simulate_pinch
from hardware_sim.pinch.executor import StationExecutor
from hardware_sim.pinch.scenario import GraspPlacement, HandPose, Scenario
from planning.pinch.executor import ExecutionResult
from planning.pinch.plan import hermite

__all__ = [
    "ModelPhysicsRow",
    "analytic_replay",
    "compare_execution",
    "format_comparison",
    "seeded_station_motions",
]

_SCALE = np.array([1e3, 1e3, 180.0 / math.pi])
# Friction held along the slip direction after a slip onset until the relative speed
# reaches 1e-4 m/s (as planning.pinch.iterate.AnalyticExecutor does): the executed motion's
# tracking error makes the grasp re-slip smoothly, where exact Coulomb friction needs
# ~1e-8 s steps.
_HOLD = {"onset_hold_speed": 1e-4}


@dataclasses.dataclass
class ModelPhysicsRow:
    """One motion: the station's (physics) and the analytic model's final r_f^B."""

    label: str
    # True r_f^B at the start of the motion [m, m, rad].
    r_start: np.ndarray
    physics_final: np.ndarray
    analytic_final: np.ndarray
    # analytic - physics [m, m, rad]; NaN when either failed.
    difference: np.ndarray
    analytic_success: bool
    analytic_reason: str
    # Duration of the hand motion compared [s].
    duration: float
    # The model's final r_f^B for the *planned* hand motion (None without a plan).
    planned_final: np.ndarray | None = None
    # Knot spacing of the actual hand motion fed to the model [s].
    knot_dt: float = 0.01

    @property
    def physics_change(self) -> np.ndarray:
        return self.physics_final - self.r_start

    def to_dict(self) -> dict:
        def mm_deg(v):
            return [float(x) for x in np.asarray(v, float) * _SCALE]

        change = self.physics_change
        moved = float(np.hypot(change[0], change[1]))
        diff = self.difference
        return {
            "motion": self.label,
            "r_start_mm_mm_deg": mm_deg(self.r_start),
            "physics_final_mm_mm_deg": mm_deg(self.physics_final),
            "analytic_final_mm_mm_deg": mm_deg(self.analytic_final),
            "difference_analytic_minus_physics_mm_mm_deg": mm_deg(diff),
            "physics_change_mm_mm_deg": mm_deg(change),
            "difference_over_physics_slide": (
                float(np.hypot(diff[0], diff[1]) / moved) if moved > 1e-4 else None),
            "analytic_planned_motion_final_mm_mm_deg": (
                None if self.planned_final is None else mm_deg(self.planned_final)),
            "analytic_success": self.analytic_success,
            "analytic_reason": self.analytic_reason,
            "duration_s": self.duration,
            "hand_motion_knot_dt_s": self.knot_dt,
        }


def _actual_hand_motion(result: ExecutionResult, knot_dt: float
                        ) -> tuple[HandMotion, np.ndarray]:
    """The executed finger motion as a :class:`HandMotion` (plan clock, knots every
    ``knot_dt``), and the true r_f^B at its first sample."""
    check_positive("knot_dt", knot_dt)
    trace = result.trace
    if trace is None or trace.v_hand is None:
        raise ValueError("result has no dense trace with hand velocities: not a "
                         "StationExecutor result")
    t = np.asarray(trace.t, float)
    q = np.array(trace.q_hand, float)
    v = np.asarray(trace.v_hand, float)
    r_true = np.asarray(trace.r_f_B, float)
    if t.size < 2:
        raise ValueError(f"result has {t.size} hand samples; at least 2 are needed")
    q[:, 2] = np.unwrap(q[:, 2])
    index = np.unique(np.append(np.searchsorted(t, np.arange(t[0], t[-1], knot_dt)),
                                t.size - 1))
    index = index[np.concatenate([[True], np.diff(t[index]) > 1e-9])]
    if index.size < 2:
        raise ValueError(f"knot_dt = {knot_dt:g} s leaves fewer than 2 knots over the "
                         f"{t[-1] - t[0]:.3f} s motion")
    trajectory = hermite(t[index], q[index], v[index])
    return HandMotion.from_trajectory(trajectory), r_true[0]


def analytic_replay(result: ExecutionResult, *, mu: float,
                    params: PinchGraspParams | None = None, knot_dt: float = 0.01,
                    settle_time: float = 0.2) -> PinchSimResult:
    """The analytic model driven by the hand motion the station executed (see the module
    notes), from the station's true r_f^B at the plan's start, with friction ``mu``."""
    check_positive("mu", mu)
    params = PinchGraspParams() if params is None else params
    hand, r0 = _actual_hand_motion(result, knot_dt)
    return simulate_pinch(hand, r0, params, mu=mu, settle_time=settle_time, **_HOLD)


def _near(angle: float, reference: float) -> float:
    return reference + math.remainder(angle - reference, 2 * math.pi)


def compare_execution(label: str, result: ExecutionResult, *, mu: float,
                      params: PinchGraspParams | None = None, plan=None,
                      knot_dt: float = 0.01) -> ModelPhysicsRow:
    """Final r_f^B of the physics (ground truth) and of the analytic model for one
    executed motion; ``mu`` is the station's (true) friction. With ``plan``, the model
    is also run on the *planned* hand motion (``planned_final``)."""
    if not result.success:
        raise ValueError(f"{label}: the station's experiment failed ({result.reason}); "
                         "nothing to compare")
    params = PinchGraspParams() if params is None else params
    sim = analytic_replay(result, mu=mu, params=params, knot_dt=knot_dt)
    r0 = np.asarray(result.trace.r_f_B, float)[0]
    physics = np.asarray(result.final_r_f_B_true, float)
    analytic = np.asarray(sim.final_r_f_B, float).copy()
    analytic[2] = _near(analytic[2], physics[2])
    difference = analytic - physics if sim.success else np.full(3, np.nan)
    planned = None
    if plan is not None:
        t1, t2, _ = plan.phase_times
        hand = HandMotion.from_trajectory(plan.q_hand, breaks=(t1, t1 + t2))
        planned_sim = simulate_pinch(hand, r0, params, mu=mu, settle_time=0.2, **_HOLD)
        planned = np.asarray(planned_sim.final_r_f_B, float).copy()
        planned[2] = _near(planned[2], physics[2])
    t = np.asarray(result.trace.t, float)
    return ModelPhysicsRow(label=label, r_start=r0, physics_final=physics,
                           analytic_final=analytic, difference=difference,
                           analytic_success=bool(sim.success), analytic_reason=sim.reason,
                           duration=float(t[-1] - t[0]), planned_final=planned,
                           knot_dt=float(knot_dt))


def seeded_station_motions(count: int, *, seed: int, scenario: Scenario, planner,
                           position_spread: float = 0.003, angle_spread_deg: float = 3.0,
                           progress=None):
    """Plan ``count`` regrasps to the thesis goal from seeded starts (the thesis start
    perturbed by up to ``position_spread`` and ``angle_spread_deg``, the trials'
    distribution, :func:`planning.pinch.problems.trial_initial_grasps`) with
    ``planner(r_init, r_goal)`` and execute each on a fresh station whose arm starts at
    the plan's start. Yields ``(label, plan, ExecutionResult or None, why)``: None with
    the reason when planning failed.

    Wider spreads reach starts near gamma_max where the planner's validation (the
    analytic simulator) can stall: measured, [-8.3 mm, -26.6 mm, 154.8 deg] (gamma
    27.9 mm) ran > 5 min in ``validate_plan``."""
    from planning.pinch.problems import THESIS_GOAL, trial_initial_grasps

    if isinstance(count, bool) or not isinstance(count, int) or count < 0:
        raise ValueError(f"count = {count!r} breaks 'an integer >= 0'")
    starts = trial_initial_grasps(count, seed=seed, position_spread=position_spread,
                                  angle_spread_deg=angle_spread_deg) if count else []
    for k, r_init in enumerate(starts):
        label = (f"seeded {k} from [{1e3 * r_init[0]:.1f}, {1e3 * r_init[1]:.1f}, "
                 f"{math.degrees(r_init[2]):.1f}]")
        if progress is not None:
            progress(f"model vs physics: planning and executing {label}")
        plan = planner(r_init, THESIS_GOAL)
        if not plan.success:
            yield label, plan, None, plan.reason
            continue
        local = copy.deepcopy(scenario)
        local.visualization.meshcat = False
        local.visualization.replay_html = ""
        local.initial.grasp = GraspPlacement(x=float(r_init[0]), y=float(r_init[1]),
                                             theta_deg=math.degrees(r_init[2]))
        start = plan.q_hand.value(plan.q_hand.start_time())[:, 0]
        local.initial.hand = HandPose(x=float(start[0]), y=float(start[1]),
                                      theta_deg=math.degrees(math.remainder(start[2],
                                                                            2 * math.pi)))
        local.random_seed = int(scenario.random_seed) + 1000 + k
        executor = StationExecutor(scenario=local)
        yield label, plan, executor.execute(plan), ""


def format_comparison(rows: list[dict]) -> str:
    """The model-vs-physics table (rows from :meth:`ModelPhysicsRow.to_dict`)."""
    head = (f"{'motion':<44}  {'analytic final':>23}  {'physics final':>23}  "
            f"{'difference':>23}")
    units = f"{'':<44}  " + "  ".join([f"{'x mm  y mm  th deg':>23}"] * 3)
    lines = [head, units, "-" * len(head)]

    def cells(v):
        return f"{v[0]:7.2f} {v[1]:7.2f} {v[2]:7.2f}"

    for row in rows:
        label = row["motion"] if len(row["motion"]) <= 44 else row["motion"][:41] + "..."
        lines.append(f"{label:<44}  {cells(row['analytic_final_mm_mm_deg'])}  "
                     f"{cells(row['physics_final_mm_mm_deg'])}  "
                     f"{cells(row['difference_analytic_minus_physics_mm_mm_deg'])}")
    return "\n".join(lines)
