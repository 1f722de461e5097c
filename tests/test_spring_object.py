"""Object mechanics and robustness, Sec. 5.4-5.5: Eqs. (5.27)-(5.36)."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_slide.extruded_object import ExtrudedObject
from drake_slide.object_mechanics import (
    contact_wrench,
    external_contact_velocities,
    external_velocity_constraint_matrix,
    force_balance_residual,
    friction_pyramid,
    gravity_wrench,
    in_wrench_cone_by_enumeration,
    theorem3_bound,
    worst_case_beta_bound,
    wrench_basis,
    wrench_cone_distance,
    wrench_cone_faces,
)

EXACT_ATOL = 1e-12


def _table_basis(mu_e=1.0):
    points, normals = ExtrudedObject().external_contacts()
    return wrench_basis(points=points, normals=normals, mu=mu_e, n_c=2)


@pytest.mark.parametrize("normal, n_c", [([0.0, 1.0], 2), ([0.6, 0.8], 2),
                                         ([0.0, 0.0, 1.0], 3), ([1.0, 2.0, 2.0], 4),
                                         ([0.0, 1.0, 0.0], 8)])
@pytest.mark.parametrize("mu", [0.25, 1.0])
def test_friction_pyramid_edges_lie_on_the_cone(normal, n_c, mu):
    """Eq. (5.29): n_c unit edges at angle atan(mu) from the normal (inscribed pyramid)."""
    edges = friction_pyramid(normal=normal, mu=mu, n_c=n_c)
    n = np.asarray(normal) / np.linalg.norm(normal)
    assert edges.shape == (n_c, n.size)
    np.testing.assert_allclose(np.linalg.norm(edges, axis=1), 1.0, atol=EXACT_ATOL,
                               err_msg="unit edges")
    np.testing.assert_allclose(np.arccos(edges @ n), np.arctan(mu), atol=1e-9,
                               err_msg="edges on the cone surface")


@pytest.mark.parametrize("normal, n_c", [([0.0, 1.0], 3), ([0.0, 0.0, 1.0], 2)])
def test_friction_pyramid_rejects_wrong_side_counts(normal, n_c):
    with pytest.raises(ValueError, match="n_c"):
        friction_pyramid(normal=normal, mu=0.5, n_c=n_c)


@pytest.mark.parametrize("mu_e", [0.0, -1.0])
def test_non_positive_table_friction_is_rejected(mu_e):
    with pytest.raises(ValueError, match="mu"):
        _table_basis(mu_e)


def test_planar_wrench_is_the_z_part_of_the_spatial_one():
    """Eq. (5.31): [tau_z, f_x, f_y] is [p x f; f] of the embedded 3-D force."""
    rng = np.random.default_rng(0)
    p, f = rng.normal(size=2), rng.normal(size=2)
    spatial = contact_wrench(point=np.append(p, 0.0), force=np.append(f, 0.0))
    planar = contact_wrench(point=p, force=f)
    np.testing.assert_allclose(planar, spatial[[2, 3, 4]], atol=EXACT_ATOL,
                               err_msg="planar wrench")


def test_wrench_basis_and_force_balance_of_an_object_at_rest():
    """Eqs. (5.30), (5.32): weight alone is balanced by the table with beta >= 0."""
    obj = ExtrudedObject()
    basis = _table_basis()
    assert basis.shape == (3, 4)
    w_g = gravity_wrench(weight=10.1, center_of_mass=obj.center_of_mass())
    ok, beta = in_wrench_cone_by_enumeration(basis, -w_g)
    assert ok
    np.testing.assert_allclose(force_balance_residual(finger_wrench=np.zeros(3),
                                                      external_wrench=basis @ beta,
                                                      gravity=w_g),
                               0.0, atol=1e-9, err_msg="w_c + w_e + w_g = 0")


def test_wrench_cone_faces_contain_all_generators():
    basis = _table_basis()
    faces = wrench_cone_faces(basis)
    assert faces.shape[1] == 3 and faces.shape[0] >= 3
    assert np.all(faces @ basis >= -1e-10), "every generator is on the inner side of every face"
    np.testing.assert_allclose(np.linalg.norm(faces, axis=1), 1.0, atol=EXACT_ATOL,
                               err_msg="unit face normals")
    with pytest.raises(ValueError, match="full row rank"):
        wrench_cone_faces(basis[:, :1] @ np.ones((1, 4)))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3))
def test_face_distance_sign_agrees_with_brute_force_membership(direction):
    """d >= 0 (Sec. 5.7.3.2) exactly when W-hat beta = w has a solution beta >= 0."""
    basis = _table_basis()
    faces = wrench_cone_faces(basis)
    w = np.array(direction) * np.array([0.5, 10.0, 10.0])
    if np.linalg.norm(w) < 1e-6:
        return
    d = float(wrench_cone_distance(wrench=w, face_normals=faces))
    if abs(d) < 1e-7:
        return  # on a face: either answer is right to round-off
    inside, beta = in_wrench_cone_by_enumeration(basis, w)
    assert inside == (d > 0), f"d = {d:.3g} but enumeration says inside = {inside}"
    if inside:
        np.testing.assert_allclose(basis @ beta, w, atol=1e-9, err_msg="basic solution")
        assert np.all(beta >= 0)


def test_worst_case_bound_is_robust_to_every_box_corner():
    """Eq. (5.35): beta >= eps sum_j |W^+_kj| keeps beta - W^+ dw_c >= 0 on the whole box."""
    basis = _table_basis()
    eps = 0.3
    w_pinv = basis.T @ np.linalg.inv(basis @ basis.T)
    beta = worst_case_beta_bound(basis, eps=eps)
    for corner in itertools.product((-eps, eps), repeat=3):
        assert np.all(beta - w_pinv @ np.array(corner) >= -1e-12), corner


def test_theorem_3_scalar_bound_is_not_sufficient_in_general():
    """A beta meeting Theorem 3's eps |W^+ 1| can go negative at a box corner when a row of
    W^+ has entries of both signs (here W-hat = [e1, e2, e3, -(e1 + e2 + e3)])."""
    basis = np.hstack([np.eye(3), -np.ones((3, 1))])
    eps = 0.3
    w_pinv = basis.T @ np.linalg.inv(basis @ basis.T)
    scalar = theorem3_bound(basis, eps=eps)
    np.testing.assert_allclose(scalar, eps * np.sqrt(12) / 4, rtol=1e-12, err_msg="|W^+ 1|")
    beta = np.full(basis.shape[1], scalar)
    worst = min(np.min(beta - w_pinv @ np.array(c))
                for c in itertools.product((-eps, eps), repeat=3))
    assert worst < 0, "the thesis' bound is met but some bounded dw_c is not resisted"


def test_theorem_3_scalar_bound_on_the_table_contacts():
    """For the object's table contacts the scalar bound happens to exceed the exact one."""
    basis = _table_basis()
    assert theorem3_bound(basis, eps=0.3) > np.max(worst_case_beta_bound(basis, eps=0.3))


def test_external_velocity_constraints():
    """Eqs. (5.27)-(5.28): a still object or one sliding along the table keeps the
    contacts; lifting or rolling about the table's normal axis breaks them."""
    points, normals = ExtrudedObject().external_contacts()
    rot = np.eye(2)
    a = external_velocity_constraint_matrix(object_rotation=rot, points_B=points,
                                            normals=normals)
    for velocity, omega, keeps in (([0.0, 0.0], 0.0, True), ([0.05, 0.0], 0.0, True),
                                   ([0.0, 0.01], 0.0, False), ([0.0, 0.0], 0.2, False)):
        direct = external_contact_velocities(object_velocity=velocity,
                                             object_angular_velocity=omega,
                                             object_rotation=rot, points_B=points)
        normal_rates = np.sum(direct * normals, axis=1)
        np.testing.assert_allclose(a @ np.array([*velocity, omega]), normal_rates,
                                   atol=EXACT_ATOL, err_msg="constraint matrix")
        assert np.allclose(normal_rates, 0.0) == keeps, (velocity, omega)
