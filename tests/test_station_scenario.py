"""Tests of the station's scenario data (hardware_sim/scenario.py, scenarios/*.yaml)."""

import dataclasses

import numpy as np
import pytest

from hardware_sim.pinch.scenario import (
    Scenario,
    default_scenario_file,
    dump_scenario,
    load_scenario,
    scenario_names,
)


def test_built_in_scenarios_include_defaults_and_one_of_everything():
    names = scenario_names()
    assert "Default" in names and "OneOfEverything" in names, names


def test_default_scenario_is_the_dataclass_default():
    assert dump_scenario(load_scenario()) == dump_scenario(Scenario())


def _leaves(value, prefix=""):
    if dataclasses.is_dataclass(value):
        for field in dataclasses.fields(value):
            yield from _leaves(getattr(value, field.name), f"{prefix}{field.name}.")
    elif hasattr(type(value), "__fields__") and not isinstance(value, (list, dict)):
        for field in type(value).__fields__:
            yield from _leaves(getattr(value, field.name), f"{prefix}{field.name}.")
    else:
        yield prefix[:-1], value


def test_one_of_everything_sets_every_field_to_a_non_default():
    default = dict(_leaves(Scenario()))
    everything = dict(_leaves(load_scenario(scenario_name="OneOfEverything")))
    # Kept at their defaults: switches whose other value disables a part of the station
    # (feed-forward, Meshcat, replay), the elbow branch (-1 cannot reach the default
    # workspace), and contact settings with a single usable value ("lagged", polygons).
    allowed_same = {"plant_config.discrete_contact_approximation",
                    "plant_config.sap_near_rigid_threshold",
                    "plant_config.contact_surface_representation",
                    "plant_config.adjacent_bodies_collision_filters",
                    "plant_config.use_sampled_output_ports",
                    "initial.elbow", "controller.feedforward", "visualization.meshcat",
                    "visualization.replay_html"}
    same = [key for key, value in default.items()
            if key not in allowed_same and np.array_equal(np.asarray(value, dtype=object),
                                                          np.asarray(everything[key],
                                                                     dtype=object))]
    assert not same, f"OneOfEverything leaves these fields at their defaults: {same}"


def test_scenario_text_overrides_a_named_scenario():
    scenario = load_scenario(scenario_name="Centered",
                             scenario_text="{contact: {friction: 0.16}, random_seed: 3}")
    assert scenario.contact.friction == 0.16
    assert scenario.random_seed == 3
    assert scenario.initial.grasp.theta_deg == 180.0, "the named scenario's value was lost"
    np.testing.assert_allclose(scenario.initial.grasp.r_f_B, [0.0, 0.0, np.pi])


def test_dump_round_trips():
    scenario = load_scenario(scenario_name="OneOfEverything")
    again = load_scenario(scenario_text=dump_scenario(scenario))
    assert dump_scenario(again) == dump_scenario(scenario)


@pytest.mark.parametrize("text, key", [
    ("{frictoin: 0.2}", "frictoin"),
    ("{contact: {mu: 0.2}}", "contact.mu"),
    ("{plant_config: {timestep: 0.001}}", "plant_config.timestep"),
    ("{vision: {occlusions: [{start: 0.1, stop: 0.2}]}}", "vision.occlusions[0].stop"),
])
def test_unknown_keys_name_the_key_and_list_the_valid_fields(text, key):
    with pytest.raises(ValueError, match="valid fields are") as info:
        load_scenario(scenario_text=text)
    assert f"'{key}'" in str(info.value)


def test_unknown_scenario_name_lists_the_names():
    with pytest.raises(ValueError, match="valid names are"):
        load_scenario(scenario_name="Nope")


@pytest.mark.parametrize("text, name", [
    ("{contact: {friction: -0.1}}", "contact.friction"),
    ("{plant_config: {time_step: 0.0}}", "plant_config.time_step"),
    ("{plant_config: {discrete_contact_approximation: tamsi}}",
     "plant_config.discrete_contact_approximation"),
    ("{plant_config: {contact_model: point}}", "plant_config.contact_model"),
    ("{controller: {kp: [1, 2, 3]}}", "controller.kp"),
    ("{filter: {n: 12, m: 10}}", "filter"),
    ("{vision: {spike_delay_max: 0.001}}", "vision.spike_delay_max"),
    ("{initial: {elbow: 0}}", "initial.elbow"),
    ("{filter: {period: 0.0025}}", "filter.period"),
    ("{executor: {measure_window: -0.1}}", "executor.measure_window"),
    ("{planning: {torsion_scale: 0.0}}", "planning.torsion_scale"),
    ("{planning: {position_margin: 1.5}}", "planning.position_margin"),
    ("{feedback: {stop_profile: linear}}", "feedback.stop_profile"),
    ("{feedback: {stop_ramp_after_end: -0.01}}", "feedback.stop_ramp_after_end"),
])
def test_out_of_range_values_name_the_field(text, name):
    with pytest.raises(ValueError, match=name.replace(".", r"\.")):
        load_scenario(scenario_text=text)


def test_scenario_file_is_shipped_with_the_package():
    assert default_scenario_file().is_file()


def test_planning_section_chooses_the_planner_evaluator():
    scenario = load_scenario(scenario_text="{planning: {evaluator: jax}}")
    assert scenario.planning.planner_config().evaluator == "jax"
    assert load_scenario().planning.planner_config() is None  # the planner's default
    with pytest.raises(ValueError, match=r"planning.evaluator = 'numba' breaks 'one of dual, jax'"):
        load_scenario(scenario_text="{planning: {evaluator: numba}}")


def test_planning_section_sets_the_plans_share_of_the_rate_limits():
    config = load_scenario(scenario_text="{planning: {limit_scale: 0.7}}").planning.planner_config()
    assert config.limit_scale == 0.7 and config.evaluator == "dual"
    config = load_scenario(scenario_text="{planning: {position_margin: 0.3}}"
                           ).planning.planner_config()
    assert config.position_margin == 0.3 and config.limit_scale == 0.9  # the others kept
    # With the slide feedback the plans keep FEEDBACK_POSITION_MARGIN from the stops unless
    # a margin is set; without it the planner's own default stands.
    from hardware_sim.pinch.scenario import FEEDBACK_POSITION_MARGIN

    assert load_scenario().planning.planner_config(feedback=True).position_margin == \
        FEEDBACK_POSITION_MARGIN == 0.25
    assert load_scenario(scenario_text="{planning: {position_margin: 0.1}}").planning \
        .planner_config(feedback=True).position_margin == 0.1
    scenario = load_scenario(scenario_text="{planning: {mu: 0.2, stick_margin: 0.35}}")
    assert scenario.planning.planner_config().stick_margin == 0.35
    assert scenario.planning.planner_params().mu == 0.2
    assert load_scenario().planning.planner_params() is None  # the prior, 0.16
    for text, name in (("{planning: {mu: 0.0}}", "planning.mu"),
                       ("{planning: {stick_margin: 0.95}}", "planning.stick_margin")):
        with pytest.raises(ValueError, match=name.replace(".", r"\.")):
            load_scenario(scenario_text=text)
    with pytest.raises(ValueError, match=r"planning.limit_scale = 1.2"):
        load_scenario(scenario_text="{planning: {limit_scale: 1.2}}")
    with pytest.raises(ValueError, match=r"feedback.saturation = 'clip' breaks"):
        load_scenario(scenario_text="{feedback: {saturation: clip}}")


def test_the_scenario_evaluator_reaches_the_station_planner(monkeypatch):
    # run_regrasp hands the scenario's planner configuration to the iterative loop
    # (the loop itself stubbed: this checks the wiring, not a regrasp).
    import hardware_sim.pinch.regrasp as regrasp

    seen = {}

    def loop(executor, r_goal, *, planner_kwargs=None, **kwargs):
        seen.update(planner_kwargs or {})
        raise RuntimeError("stop here")

    monkeypatch.setattr(regrasp, "iterate_regrasp", loop)
    scenario = load_scenario(scenario_text="{planning: {evaluator: jax}}")
    with pytest.raises(RuntimeError, match="stop here"):
        regrasp.run_regrasp(scenario=scenario, iterations=1)
    assert seen["config"].evaluator == "jax"
    assert "params" not in seen  # the default prior
    seen.clear()
    scenario = load_scenario(scenario_text="{planning: {mu: 0.2, stick_margin: 0.35, "
                                           "limit_scale: 0.7}}")
    with pytest.raises(RuntimeError, match="stop here"):
        regrasp.run_regrasp(scenario=scenario, iterations=1)
    assert seen["params"].mu == 0.2
    assert (seen["config"].stick_margin, seen["config"].limit_scale) == (0.35, 0.7)
    assert seen["config"].position_margin == 0.05  # open loop: the planner's margin
    seen.clear()
    with pytest.raises(RuntimeError, match="stop here"):  # the feedback loops: room kept
        regrasp.run_regrasp(scenario=load_scenario(), iterations=1, loop="both")
    assert seen["config"].position_margin == 0.25


def test_planning_section_scales_the_planners_frictional_moment():
    from drake_slide.params import PinchGraspParams

    default = PinchGraspParams()
    params = load_scenario(scenario_text="{planning: {torsion_scale: 0.75}}"
                           ).planning.planner_params()
    assert params.moment_constant == pytest.approx(0.75 * default.moment_constant)
    assert params.mu == default.mu
    assert load_scenario().planning.planner_params() is None
