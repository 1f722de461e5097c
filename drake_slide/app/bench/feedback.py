"""Benchmark of the slide feedback's control tick (issue 14); imported by the registry.

``slide_feedback.tick`` times one 500 Hz update of
:class:`hardware_sim.pinch.slide_feedback.SlideFeedback` through Drake
(``EvalUniquePeriodicDiscreteUpdate`` on its own context: input evaluation, the law --
error, friction-scale fit, PD, Jacobian solve, Table 4.1 scaling -- and the state
write), in the closed-loop sliding case with a fresh measurement every tick (the most
expensive path). The target is 0.5 ms, the thesis' control-loop budget (Sec. 3.3). The
same-run baseline is the CAF's per-tick work for one body (a sample added, the
quadratic refitted, a pose predicted: ``ConstantAccelerationFilter``), which the 500 Hz
loop already affords. The pure law (``SlideFeedback.step`` on arrays) is an extra.
``slide_feedback.tick_tvlqr`` is the same tick with ``law: tvlqr`` (the Kalman update of
the 9-state estimate, object deviation and acceleration bias, and the gains of
:mod:`hardware_sim.pinch.slide_lqr`) in the middle of the thesis plan's slide.
"""

from __future__ import annotations

import math

import numpy as np

from drake_slide.app.bench import harness as bench


def _feedback_system(law: str = "pd", saturation: str = "scale"):
    from hardware_sim.common.controller import PLANAR_JOINT_INDICES, hold_trajectory
    from hardware_sim.common.models import planar_wam_positions
    from hardware_sim.common.vision import ESTIMATE_LAYOUT, ESTIMATE_SIZE
    from hardware_sim.pinch.models import exact_arm3r
    from hardware_sim.pinch.scenario import SlideFeedbackConfig
    from hardware_sim.pinch.slide_feedback import SlideFeedback
    from planning.pinch.plan import hermite

    arm = exact_arm3r()
    q146 = np.array([0.3, 1.6, -0.4])
    q0 = planar_wam_positions(q146)
    system = SlideFeedback(arm=arm, config=SlideFeedbackConfig(enabled=True, law=law,
                                                                saturation=saturation),
                           period=0.002, q0=q0)
    if law == "tvlqr":
        # The gains need a real slide: the thesis plan's (its measurement is synthetic).
        from planning.pinch.problems import THESIS_GOAL, THESIS_INIT
        from planning.pinch.regrasp_program import plan_dynamic_regrasp

        plan = plan_dynamic_regrasp(THESIS_INIT, THESIS_GOAL, validate=False, refine=False)
        plan.require_success()
        t1, t2 = plan.sliding_interval
        system.set_plan(hold_trajectory(q0), r_f_B=plan.r_f_B, q_object=plan.q_object,
                        q_hand=plan.q_hand, params=plan.params, t_plan0=0.0, slide=(t1, t2))
        clock = (t1 + 0.25 * (t2 - t1), t1 + 0.75 * (t2 - t1))  # the LQR's ticks
    else:
        t = np.linspace(0.0, 1.0, 101)
        r_plan = np.column_stack([-0.01 + 0.01 * t, -0.02 + 0.02 * t,
                                  math.pi - 0.3 + 0.3 * t])
        q_object = np.column_stack([0.5 + 0.1 * t ** 2, 0.2 * t, 0.1 * t])
        system.set_plan(hold_trajectory(q0), r_f_B=hermite(t, r_plan, np.gradient(
            r_plan, t, axis=0)), q_object=hermite(t, q_object, np.gradient(q_object, t, axis=0)),
            t_plan0=0.0, slide=(0.1, 0.9))
        clock = (0.3, 0.85)
    wam = np.zeros(14)
    wam[list(PLANAR_JOINT_INDICES)] = q146
    hand = np.asarray(arm.forward_kinematics(q146), float)
    estimate = np.zeros(ESTIMATE_SIZE)
    estimate[ESTIMATE_LAYOUT["pose"]] = [hand[0] + 0.01, hand[1] + 0.02, 0, 0, 0, hand[2] - 3.0]
    estimate[ESTIMATE_LAYOUT["raw_pose"]] = estimate[ESTIMATE_LAYOUT["pose"]]
    estimate[ESTIMATE_LAYOUT["samples"]] = 10
    context = system.CreateDefaultContext()
    system.wam_state_input.FixValue(context, wam)
    port = system.estimate_input.FixValue(context, estimate)
    return system, context, port, estimate, wam, clock


@bench.register("slide_feedback.tick",
                "one 500 Hz tick of the slide feedback, closed loop while sliding (issue 14)")
def bench_slide_feedback_tick(quick: bool) -> bench.BenchResult:
    return _tick_bench("slide_feedback.tick", "pd", quick)


@bench.register("slide_feedback.tick_tvlqr",
                "one 500 Hz tick of the slide feedback with law tvlqr (Kalman update + gains)")
def bench_slide_feedback_tick_tvlqr(quick: bool) -> bench.BenchResult:
    return _tick_bench("slide_feedback.tick_tvlqr", "tvlqr", quick)


@bench.register("slide_feedback.tick_tvlqr_task",
                "the tvlqr tick with feedback.saturation task (a bounded least squares when "
                "a limit binds)")
def bench_slide_feedback_tick_tvlqr_task(quick: bool) -> bench.BenchResult:
    return _tick_bench("slide_feedback.tick_tvlqr_task", "tvlqr", quick, saturation="task")


def _tick_bench(name: str, law: str, quick: bool, saturation: str = "scale"
                ) -> bench.BenchResult:
    from drake_slide.caf import ConstantAccelerationFilter
    from hardware_sim.common.vision import ESTIMATE_LAYOUT
    from hardware_sim.pinch.slide_feedback import FEEDBACK_STATE

    system, context, port, estimate, wam, (t_low, t_high) = _feedback_system(law, saturation)
    clock = [t_low]

    def ours():
        clock[0] += 0.002
        if clock[0] > t_high:  # stay in the closed-loop sliding ticks
            clock[0] = t_low
        t = clock[0]
        estimate[ESTIMATE_LAYOUT["t_query"]] = t
        estimate[ESTIMATE_LAYOUT["raw_t_arrival"]] = t - 1e-3 + clock[0] * 1e-6
        port.GetMutableData().set_value(estimate)  # a fresh sample every tick
        context.SetTime(t)
        values = system.EvalUniquePeriodicDiscreteUpdate(context)
        context.SetDiscreteState(values.get_vector(0).CopyToVector())
        return values

    filt = ConstantAccelerationFilter(n=10)
    rng = np.random.default_rng(3)
    stream = [1234.5]
    for _ in range(10):
        stream[0] += 1.0 / 360.0
        filt.add_values(stream[0], rng.normal(0.0, 1e-3, 6).tolist())
    sample = rng.normal(0.0, 1e-3, 6).tolist()

    def baseline():
        stream[0] += 1.0 / 360.0
        filt.add_values(stream[0], sample)
        return filt.predict_values(stream[0] + 1e-3)

    ours()  # the first tick initialises the closed loop
    repeats, calls = (3, 200) if quick else (7, 1000)
    result = bench.compare(
        name=name,
        description=f"one 500 Hz tick of the slide feedback (law {law}, saturation "
                    f"{saturation}), closed loop while sliding (issue 14)",
        run=ours,
        baseline=baseline,
        baseline_name="CAF per-tick work for one body (add a sample, refit, predict)",
        unit="us",
        scale=1e6,
        calls_per_repeat=calls,
        repeats=repeats,
        limit=500.0,
    )
    # The law alone: one tick's step repeated from the state before it, so that every call
    # sees a new sample (the estimator's and the fit's updates run, as in the tick).
    x = context.get_discrete_state(0).CopyToVector()
    active = x[FEEDBACK_STATE["ticks_active"]]
    result.extra["ticks whose correction a rate limit saturated"] = (
        f"{int(x[FEEDBACK_STATE['ticks_saturated']])} of {int(active)}")
    ours()
    law = [bench.time_calls(lambda: system.step(clock[0], x, wam, estimate), calls) * 1e6
           for _ in range(repeats)]
    result.extra["the law alone, SlideFeedback.step on arrays, new sample (us, median)"] = \
        f"{np.median(law):.1f}"
    return result
