"""Contact mechanics of one finger, Sec. 5.3: sticking (5.9-5.12), forward (5.13-5.23) and
inverse (5.24) sliding mechanics, ill conditions (Proposition 1, Theorem 2)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from drake_slide.extruded_object import ExtrudedObject
from drake_slide.spring_contact import (
    anchor_velocity_for_sliding,
    cone_residual,
    contact_mode,
    contact_velocity,
    planar_sliding_rate,
    sliding_mechanics,
    sticking_velocity,
)

# Central differences in time with step 1e-6 s on O(1) quantities: truncation ~1e-12,
# round-off ~1e-10; relative to the scale of the rates below.
FD_STEP = 1e-6
FD_RTOL = 1e-5
# Two implementations of the same closed form: round-off only.
EXACT_RTOL = 1e-9

SPHERE_RADIUS = 0.05


def _random_spd(rng, d, low=50.0, high=200.0):
    q, _ = np.linalg.qr(rng.normal(size=(d, d)))
    return q @ np.diag(rng.uniform(low, high, d)) @ q.T


def _sym(rng, d, scale):
    a = rng.normal(size=(d, d)) * scale
    return 0.5 * (a + a.T)


class _SlidingState:
    """A random spatial finger on a sphere object, on the cone boundary (3-D, general)."""

    def __init__(self, seed: int):
        rng = np.random.default_rng(seed)
        self.mu = rng.uniform(0.2, 1.0)
        self.rot = Rotation.random(random_state=seed).as_matrix()
        self.p_o = rng.normal(size=3) * 0.1
        self.v_o = rng.normal(size=3) * 0.02
        self.omega = rng.normal(size=3) * 0.3
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        self.p_b = SPHERE_RADIUS * u  # on the sphere in B
        self.k0 = _random_spd(rng, 3)
        self.dk = np.stack([_sym(rng, 3, 200.0) for _ in range(3)], axis=2)  # dK/dp_k
        self.k_sigma_matrix = _sym(rng, 3, 20.0)  # dK/dsigma
        self.sigma_rate = rng.normal()
        self.p_ref = self.p_o + self.rot @ self.p_b
        self.d0 = rng.normal(size=3) * 0.01
        n = self.rot @ self.normal_b(self.p_b)
        t = np.cross(n, rng.normal(size=3))
        t /= np.linalg.norm(t)
        force = rng.uniform(2.0, 10.0) * (n + self.mu * t)
        self.p_f = self.p_ref
        self.p_a = self.p_f - self.d0 + np.linalg.solve(self.k0, force)
        self.v_a = rng.normal(size=3) * 0.05

    @staticmethod
    def normal_b(p_b):
        """Inward unit normal field of the sphere centred at B's origin."""
        return -p_b / np.linalg.norm(p_b)

    def normal_jacobian_b(self):
        u = self.p_b / np.linalg.norm(self.p_b)
        return -(np.eye(3) - np.outer(u, u)) / np.linalg.norm(self.p_b)

    def stiffness(self, p_f, sigma_offset):
        return (self.k0 + np.tensordot(self.dk, p_f - self.p_ref, axes=([2], [0]))
                + sigma_offset * self.k_sigma_matrix)

    def mechanics(self, anchor_velocity=None):
        return sliding_mechanics(
            mu=self.mu, stiffness=self.k0, fingertip=self.p_f, anchor=self.p_a,
            anchor_velocity=self.v_a if anchor_velocity is None else anchor_velocity,
            normal=self.rot @ self.normal_b(self.p_b), normal_jacobian_B=self.normal_jacobian_b(),
            object_rotation=self.rot, object_velocity=self.v_o, object_angular_velocity=self.omega,
            fingertip_B=self.p_b, rest_offset=self.d0, stiffness_position_derivative=self.dk,
            stiffness_sigma_rate=self.k_sigma_matrix * self.sigma_rate,
        )

    def motion(self, t, p_b_dot, anchor_velocity):
        """Fingertip, force and normal at time t when the contact moves at p_b_dot in B."""
        rot = Rotation.from_rotvec(self.omega * t).as_matrix() @ self.rot
        p_b = self.p_b + t * p_b_dot
        p_f = self.p_o + t * self.v_o + rot @ p_b
        n = rot @ self.normal_b(p_b)
        k = self.stiffness(p_f, t * self.sigma_rate)
        p_a = self.p_a + t * anchor_velocity
        force = -k @ (p_f - p_a - self.d0)
        return p_f, force, n

    def cone_parts(self, t, p_b_dot, anchor_velocity):
        """(|f_t|^2, mu^2 f_N^2) along the motion."""
        _, f, n = self.motion(t, p_b_dot, anchor_velocity)
        f_n = f @ n
        f_t = f - f_n * n
        return f_t @ f_t, self.mu**2 * f_n**2

    def cone_function(self, t, p_b_dot, anchor_velocity):
        """|f_t|^2 - mu^2 f_N^2 (Eq. 5.17) along the motion."""
        tangential, normal = self.cone_parts(t, p_b_dot, anchor_velocity)
        return tangential - normal


def _time_derivative(func):
    """Central difference with one Richardson step: the O(h^2) truncation error cancels
    (a plain central difference at FD_STEP is off by ~1e-4 of the scale for fast slides
    on the curved object, e.g. seed 682), leaving O(h^4) and round-off."""
    def central(h):
        return (func(h) - func(-h)) / (2 * h)

    return (4 * central(FD_STEP / 2) - central(FD_STEP)) / 3


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 100_000))
def test_forward_mechanics_keeps_the_force_on_the_cone(seed):
    """Eqs. (5.13)-(5.23), general form: with the computed sliding velocity the cone
    function (5.17) is stationary, for a curved object that moves and rotates and a
    stiffness that depends on the fingertip position and on varsigma."""
    state = _SlidingState(seed)
    mech = state.mechanics()
    assert mech.condition in ("ok",) or mech.condition.startswith("unstable")
    sliding = _time_derivative(
        lambda t: state.cone_function(t, mech.fingertip_velocity_B, state.v_a))
    sticking = _time_derivative(lambda t: state.cone_function(t, np.zeros(3), state.v_a))
    # The two parts of the cone function change while sliding; their rates must cancel.
    parts = [_time_derivative(
        lambda t, i=i: state.cone_parts(t, mech.fingertip_velocity_B, state.v_a)[i])
        for i in range(2)]
    scale = max(abs(sticking), abs(mech.sliding_rate * mech.lambda_den), *map(abs, parts))
    assert abs(sliding) <= FD_RTOL * scale, (
        f"d/dt(|f_t|^2 - mu^2 f_N^2) = {sliding:.3g} while sliding (scale {scale:.3g})")
    # The force rate (5.19) and the world fingertip velocity (5.16) match the motion too.
    f_dot = _time_derivative(lambda t: state.motion(t, mech.fingertip_velocity_B, state.v_a)[1])
    np.testing.assert_allclose(mech.force_rate, f_dot, rtol=FD_RTOL,
                               atol=FD_RTOL * np.linalg.norm(f_dot), err_msg="f_c dot (5.19)")
    p_dot = _time_derivative(lambda t: state.motion(t, mech.fingertip_velocity_B, state.v_a)[0])
    np.testing.assert_allclose(mech.fingertip_velocity, p_dot, rtol=FD_RTOL,
                               atol=FD_RTOL * np.linalg.norm(p_dot), err_msg="p_f dot (5.16)")


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 100_000), st.floats(0.01, 5.0))
def test_forward_then_inverse_returns_the_anchor_velocity_component_that_matters(seed, rate):
    """Eq. (5.24): inverse(forward(p_a_dot)) keeps g_lambda . p_a_dot; with p_a_dot^* =
    p_a_dot it returns p_a_dot itself; any p_a_dot^* gives the same sliding rate."""
    state = _SlidingState(seed)
    mech = state.mechanics()
    g = mech.g_lambda
    if mech.sliding_rate <= 0:  # make the anchor push the force outwards (lambda > 0)
        v_a = state.v_a + (rate - mech.sliding_rate) * g / (g @ g)
        mech = state.mechanics(anchor_velocity=v_a)
    else:
        v_a = state.v_a
    minimal = anchor_velocity_for_sliding(mech, sliding_rate=mech.sliding_rate)
    np.testing.assert_allclose(g @ minimal, g @ v_a, rtol=EXACT_RTOL,
                               err_msg="the component along g_lambda is recovered")
    np.testing.assert_allclose(np.linalg.norm(np.cross(minimal, g)), 0.0,
                               atol=EXACT_RTOL * np.linalg.norm(minimal) * np.linalg.norm(g),
                               err_msg="the minimum-norm anchor velocity is along g_lambda")
    same = anchor_velocity_for_sliding(mech, sliding_rate=mech.sliding_rate,
                                       nullspace_velocity=v_a)
    np.testing.assert_allclose(same, v_a, rtol=EXACT_RTOL, atol=1e-15,
                               err_msg="p_a_dot^* = p_a_dot returns p_a_dot")
    from_velocity = anchor_velocity_for_sliding(mech, fingertip_velocity=mech.fingertip_velocity)
    np.testing.assert_allclose(from_velocity, minimal, rtol=1e-7, atol=1e-12,
                               err_msg="inverse from the desired fingertip velocity")
    star = np.random.default_rng(seed).normal(size=3)
    other = anchor_velocity_for_sliding(mech, sliding_rate=rate, nullspace_velocity=star)
    np.testing.assert_allclose(state.mechanics(anchor_velocity=other).sliding_rate, rate,
                               rtol=1e-8, err_msg="forward(inverse(lambda)) = lambda")


@pytest.mark.parametrize("anchor_rate, expected_x", [
    ((0.01, 0.0), 0.01),    # anchor moves along: the contact follows
    ((0.0, 0.01), 0.005),   # anchor lifts: less normal force, the spring drags it
    ((0.0, -0.01), 0.0),    # anchor presses: the force moves into the cone, it sticks
])
def test_fig_5_7_single_finger_on_a_flat_fixed_object(anchor_rate, expected_x):
    """Fig. 5.7: K = I, flat object; on the cone edge the contact follows x_r + mu y_r."""
    mu = 0.5
    normal = np.array([0.0, -1.0])  # the finger presses down on the object's top face
    rest = np.array([0.05, -0.1])   # f_c = rest - p_f lies on the right cone edge
    mode, velocity, lam = contact_velocity(mu=mu, stiffness=np.eye(2), fingertip=np.zeros(2),
                                           anchor=rest, anchor_velocity=np.array(anchor_rate),
                                           normal=normal)
    np.testing.assert_allclose(velocity, [expected_x, 0.0], atol=1e-12,
                               err_msg="sliding velocity of Fig. 5.7")
    assert mode == ("sticking" if expected_x == 0.0 else "sliding")


def test_sticking_inside_the_cone():
    mode, velocity, lam = contact_velocity(mu=0.5, stiffness=np.eye(2), fingertip=np.zeros(2),
                                           anchor=np.array([0.01, -0.1]),
                                           anchor_velocity=np.array([1.0, 0.0]),
                                           normal=np.array([0.0, -1.0]))
    assert mode == "sticking" and lam == 0.0
    np.testing.assert_allclose(velocity, 0.0, err_msg="Eq. (5.9): a sticking contact is still")


def test_sticking_velocity_follows_the_object():
    """Eq. (5.12): a sticking contact moves with the object's material point."""
    rng = np.random.default_rng(1)
    rot = Rotation.random(random_state=1).as_matrix()
    v_o, omega, p_b = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)

    def point(t):
        return t * v_o + Rotation.from_rotvec(omega * t).as_matrix() @ rot @ p_b

    np.testing.assert_allclose(
        sticking_velocity(object_velocity=v_o, object_angular_velocity=omega,
                          object_rotation=rot, fingertip_B=p_b),
        _time_derivative(point), rtol=FD_RTOL, err_msg="Eq. (5.12)")


@pytest.mark.parametrize("finger, height", [(1, 0.05), (1, 0.15), (2, 0.04), (2, 0.18)])
def test_planar_kernel_matches_general_mechanics(finger, height):
    """The batched planar kernel and the general form agree on the extruded object."""
    obj = ExtrudedObject()
    mu = 0.25
    k = np.array([[152.0, 8.0], [8.0, 101.0]])
    p = obj.contact_point(finger, height)
    n = obj.normal(finger, height)
    e = n + mu * obj.tangent_down(finger, height)
    anchor = p + np.linalg.solve(k, 5.0 * e)
    v_a = np.array([0.003, -0.01])
    general = sliding_mechanics(mu=mu, stiffness=k, fingertip=p, anchor=anchor,
                                anchor_velocity=v_a, normal=n,
                                normal_jacobian_B=obj.normal_jacobian_B(finger, height))
    lam, force, ns, f_t, lam_den, residual = planar_sliding_rate(
        mu=mu, stiffness=k, fingertip=p, anchor=anchor, anchor_velocity=v_a, normal=n,
        normal_y_derivative=obj.normal_y_derivative(finger, height))
    np.testing.assert_allclose(lam, general.sliding_rate, rtol=EXACT_RTOL, err_msg="lambda")
    np.testing.assert_allclose(lam_den, general.lambda_den, rtol=EXACT_RTOL, err_msg="den")
    np.testing.assert_allclose(force, general.force, rtol=EXACT_RTOL, err_msg="force")
    np.testing.assert_allclose(residual, 0.0, atol=1e-12, err_msg="on the cone boundary")
    assert general.condition == "ok"


def _planar_boundary_state(stiffness, mu=0.5):
    """n = +y, f_t along +x: the contact axes are the coordinate axes."""
    normal = np.array([0.0, 1.0])
    force = np.array([mu, 1.0])
    anchor = np.linalg.solve(stiffness, force)  # fingertip at the origin
    return dict(mu=mu, stiffness=stiffness, fingertip=np.zeros(2), anchor=anchor,
                anchor_velocity=np.array([0.1, -0.2]), normal=normal)


def test_theorem_2_counterexample_is_detected():
    """An SPD stiffness with mu K_tn = K_tt gives lambda_den = 0 (Theorem 2 claims not)."""
    k = np.array([[1.0, 2.0], [2.0, 5.0]])
    assert np.all(np.linalg.eigvalsh(k) > 0)
    mech = sliding_mechanics(**_planar_boundary_state(k))
    assert mech.ill_conditioned and mech.condition.startswith("Theorem 2"), mech.condition
    np.testing.assert_allclose(mech.lambda_den, 0.0, atol=1e-12, err_msg="lambda_den")
    with pytest.raises(ValueError, match="no inverse"):
        anchor_velocity_for_sliding(mech, sliding_rate=1.0)


def test_unstable_sliding_is_reported():
    """SPD K with mu K_tn > K_tt: lambda_den > 0, the unstable sliding of Fig. 5.6."""
    k = np.array([[1.0, 3.0], [3.0, 10.0]])
    mech = sliding_mechanics(**_planar_boundary_state(k))
    assert mech.lambda_den > 0 and mech.condition.startswith("unstable"), mech.condition
    np.testing.assert_allclose(mech.lambda_den, 0.5 * 1.0 * 0.5 * (0.5 * 3.0 - 1.0),
                               rtol=EXACT_RTOL, err_msg="mu |f_N| |f_t| (mu K_tn - K_tt)")


@pytest.mark.parametrize("seed", range(5))
def test_proposition_1_holds_for_spd_stiffness(seed):
    """Proposition 1: a^T K != 0 for SPD K and f_N > 0; the condition stays 'ok'."""
    mech = _SlidingState(seed).mechanics()
    assert np.linalg.norm(mech.a @ _SlidingState(seed).k0) > 0
    assert not mech.condition.startswith("Proposition 1")


@pytest.mark.parametrize("mu", [0.0, -0.3])
def test_non_positive_mu_is_rejected(mu):
    state = _planar_boundary_state(np.eye(2))
    state["mu"] = mu
    with pytest.raises(ValueError, match="mu"):
        sliding_mechanics(**state)
    with pytest.raises(ValueError, match="mu"):
        contact_mode(force=[0.0, 1.0], normal=[0.0, 1.0], mu=mu)


def test_non_spd_stiffness_is_rejected():
    state = _planar_boundary_state(np.eye(2))
    state["stiffness"] = np.array([[1.0, 0.0], [0.0, -1.0]])
    with pytest.raises(ValueError, match="stiffness"):
        sliding_mechanics(**state)


def test_anchor_that_breaks_contact_is_rejected():
    """Assumption 4: an anchor beyond the rest point gives f_N <= 0 (Fig. 5.7's warning)."""
    state = _planar_boundary_state(np.eye(2))
    state["anchor"] = np.array([0.0, -0.5])  # pulls the fingertip away from the object
    with pytest.raises(ValueError, match="break contact"):
        sliding_mechanics(**state)
    with pytest.raises(ValueError, match="break contact"):
        contact_velocity(**state)


def test_force_off_the_boundary_is_rejected():
    state = _planar_boundary_state(np.eye(2))
    state["anchor"] = state["anchor"] * np.array([0.5, 1.0])  # strictly inside the cone
    with pytest.raises(ValueError, match="boundary"):
        sliding_mechanics(**state)
    residual = cone_residual(force=-(state["fingertip"] - state["anchor"]),
                             normal=state["normal"], mu=state["mu"])
    assert residual < 0
