"""drake_slide.dual: constant-operand arithmetic (numpy arrays on either side of a Dual)
against the closed-form derivatives, and Dual - Dual."""

import numpy as np

from drake_slide.dual import Dual, seed

X = np.array([0.5, -2.0, 3.0])
C = np.array([[1.5, 2.0, -4.0], [0.25, -1.0, 2.0]])  # broadcasts over the Dual's shape


def _check(result, value, jacobian_diagonal):
    assert isinstance(result, Dual)
    np.testing.assert_allclose(result.val, value, rtol=1e-15, atol=0)
    expected = np.zeros(value.shape + (X.size,))
    for i in range(X.size):
        expected[..., i, i] = np.broadcast_to(jacobian_diagonal, value.shape)[..., i]
    np.testing.assert_allclose(result.grad, expected, rtol=1e-15, atol=0)


def test_constant_on_the_left_of_a_dual():
    d = seed(X)
    _check(C + d, C + X, np.ones(3))
    _check(C - d, C - X, -np.ones(3))
    _check(C * d, C * X, C)
    _check(C / d, C / X, -C / X**2)
    _check(np.add(C, d), C + X, np.ones(3))
    _check(np.subtract(C, d), C - X, -np.ones(3))
    _check(np.multiply(C, d), C * X, C)
    _check(np.true_divide(C, d), C / X, -C / X**2)


def test_constant_on_the_right_of_a_dual():
    d = seed(X)
    _check(d + C, X + C, np.ones(3))
    _check(d - C, X - C, np.ones(3))
    _check(d * C, X * C, C)
    _check(d / C, X / C, 1.0 / C)
    _check(np.subtract(d, C), X - C, np.ones(3))
    _check(np.true_divide(d, C), X / C, 1.0 / C)


def test_dual_minus_dual_and_products():
    d = seed(X)
    _check(d - d * d, X - X * X, 1.0 - 2.0 * X)
    _check(2.0 - d / (1.0 + d * d), 2.0 - X / (1.0 + X * X), -(1.0 - X**2) / (1.0 + X**2) ** 2)
