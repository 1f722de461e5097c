"""Quasistatic forward simulation of the spring fingers on the extruded object."""

import numpy as np
import pytest

from drake_slide.extruded_object import ExtrudedObject
from drake_slide.params import SpringGraspParams
from drake_slide.spring_contact import cone_residual
from drake_slide.spring_simulation import simulate_planar_contacts
from planning.spring.fcmap import SpringRegraspConfig, initial_hand_position

# RK4 at 10 ms on contacts moving ~2 cm/s: the force leaves the cone by ~1e-10 of |f|.
CONE_RTOL = 1e-7
# Contact height against the position-level root of the cone condition [m].
HEIGHT_ATOL = 1e-7


def _experiment(*, travel=0.1, duration=5.0, samples=501, reverse_at=None):
    params = SpringGraspParams()
    obj = ExtrudedObject()
    config = SpringRegraspConfig(fingers=params, extruded_object=obj)
    heights0 = np.array([0.19, 0.19])
    hand0 = initial_hand_position(heights0, config=config)
    t = np.linspace(0.0, duration, samples)
    s = t / duration
    profile = 3 * s**2 - 2 * s**3
    rate = (6 * s - 6 * s**2) / duration
    if reverse_at is not None:  # down to reverse_at, then back up
        profile = np.where(s < 0.5, 4 * s**2 * (3 - 4 * s), 4 * (1 - s) ** 2 * (4 * s - 1))
        profile = profile * reverse_at
        rate = np.gradient(profile, t)
    hand = hand0 + np.outer(profile, [0.0, -travel])
    hand_velocity = np.outer(rate, [0.0, -travel])
    return dict(obj=obj, mu=params.mu, stiffnesses=np.stack(params.stiffnesses),
                rest_points=np.stack(params.rest_points), times=t, hand_positions=hand,
                hand_velocities=hand_velocity, initial_heights=heights0), params


def _boundary_height(obj, params, finger, anchor, low, high):
    """Height where the spring force is on the cone (bisection; independent of the ODE)."""
    k = params.stiffnesses[finger - 1]

    def residual(y):
        p = obj.contact_point(finger, y)
        return cone_residual(force=k @ (anchor - p), normal=obj.normal(finger, y), mu=params.mu)

    for _ in range(80):
        mid = 0.5 * (low + high)
        if residual(mid) > 0:
            high = mid
        else:
            low = mid
    return 0.5 * (low + high)


def test_sliding_keeps_the_force_on_the_cone_boundary():
    """Eq. (5.13) along a simulated slide, and the contact where the cone condition puts it."""
    kwargs, params = _experiment()
    sim = simulate_planar_contacts(**kwargs)
    assert sim.healthy[0]
    sliding = sim.sliding[0]
    assert sliding[-50:-1].all() and not sliding[0].any(), "sticks first, then slides"
    force_scale = np.linalg.norm(sim.forces[0], axis=-1)
    residual = np.abs(sim.cone_residual[0]) / force_scale
    assert np.max(residual[sliding]) < CONE_RTOL, f"max |f_t| - mu f_N: {residual.max():.3g}"
    signed = sim.cone_residual[0] / force_scale
    assert np.all(signed[~sliding] < CONE_RTOL), "sticking forces are inside (or on) the cone"
    obj = kwargs["obj"]
    for idx in (200, 350, 500):
        for finger in (1, 2):
            anchor = kwargs["hand_positions"][idx] + params.rest_points[finger - 1]
            y_sim = sim.heights[0, idx, finger - 1]
            y_ref = _boundary_height(obj, params, finger, anchor, y_sim - 0.02, y_sim + 0.02)
            np.testing.assert_allclose(y_sim, y_ref, atol=HEIGHT_ATOL,
                                       err_msg=f"finger {finger} at sample {idx}")


def test_sticking_contacts_do_not_move_and_slide_onset_is_on_the_cone():
    kwargs, _ = _experiment()
    sim = simulate_planar_contacts(**kwargs)
    for finger in range(2):
        onset = int(np.argmax(sim.sliding[0, :, finger]))
        np.testing.assert_array_equal(sim.heights[0, :onset, finger],
                                      kwargs["initial_heights"][finger],
                                      err_msg="Eq. (5.9): the sticking contact stays put")
        force = np.linalg.norm(sim.forces[0, onset, finger])
        assert abs(sim.cone_residual[0, onset, finger]) < 1e-6 * force


def test_contact_sticks_when_the_hand_reverses_then_slides_up():
    """After the hand turns back, lambda <= 0 for the downward edge: the contacts stick
    while their forces cross the cone, then slide up on the other edge (Eq. 5.14)."""
    kwargs, _ = _experiment(reverse_at=1.0, samples=1001)
    sim = simulate_planar_contacts(**kwargs)
    lowest = int(np.argmin(kwargs["hand_positions"][:, 1]))
    window = slice(lowest + 1, lowest + 100)  # the hand rises ~1 cm
    assert not sim.sliding[0, window].any(), "no sliding right after the reversal"
    stay = np.broadcast_to(sim.heights[0, lowest + 1], sim.heights[0, window].shape)
    np.testing.assert_allclose(sim.heights[0, window], stay, atol=1e-12,
                               err_msg="the contacts stay while the forces cross the cone")
    assert sim.sliding[0, -2].all(), "sliding again, up this time"
    assert np.all(sim.heights[0, -1] > sim.heights[0, lowest] + 0.05), "moved up"
    assert np.all(np.abs(sim.cone_residual[0, -2]) < 1e-6 * np.linalg.norm(
        sim.forces[0, -2], axis=-1)), "on the upper cone edge"


def test_step_size_convergence_and_batching():
    """Four RK4 substeps per sample change the result by far less than the noise scale."""
    kwargs, params = _experiment(samples=201)
    coarse = simulate_planar_contacts(**kwargs)
    fine = simulate_planar_contacts(**kwargs, substeps=4)
    np.testing.assert_allclose(coarse.heights, fine.heights, atol=1e-7,
                               err_msg="RK4 at 25 ms vs 6 ms")
    batch = dict(kwargs)
    batch["mu"] = np.array([params.mu, 0.3])
    both = simulate_planar_contacts(**batch)
    np.testing.assert_allclose(both.heights[0], coarse.heights[0], rtol=0, atol=1e-15,
                               err_msg="batch entry 0 equals the single run")
    assert not np.allclose(both.heights[1], coarse.heights[0]), "mu changes the slide"


def test_non_increasing_times_are_rejected():
    kwargs, _ = _experiment(samples=11)
    kwargs["times"] = kwargs["times"].copy()
    kwargs["times"][4] = kwargs["times"][3]
    with pytest.raises(ValueError, match=r"times\[4\]"):
        simulate_planar_contacts(**kwargs)


def test_hand_that_breaks_contact_is_rejected():
    """The anchors beyond the rest points (hand pulled outwards) give f_N <= 0."""
    kwargs, _ = _experiment(samples=11)
    kwargs["hand_positions"] = kwargs["hand_positions"] + np.array([0.0, 0.0])
    kwargs["rest_points"] = np.array([[-0.08, 0.04], [0.08, 0.04]])  # outside the object
    with pytest.raises(ValueError, match="break contact"):
        simulate_planar_contacts(**kwargs)


@pytest.mark.parametrize("field, value, match", [
    ("mu", 0.0, "mu"),
    ("mu", -0.25, "mu"),
    ("stiffnesses", np.array([[[150.0, 0.0], [0.0, -100.0]]] * 2), "stiffnesses"),
    ("initial_heights", np.array([0.19, 0.3]), "y_f2"),
])
def test_bad_inputs_are_rejected(field, value, match):
    kwargs, _ = _experiment(samples=11)
    kwargs[field] = value
    with pytest.raises(ValueError, match=match):
        simulate_planar_contacts(**kwargs)
