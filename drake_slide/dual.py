"""Vectorised forward-mode automatic differentiation for the planners' inner loops.

A :class:`Dual` holds an array of values ``val`` (any shape S) and their derivatives
``grad`` (shape S + (n,)) with respect to n seed variables. numpy ufuncs dispatch to it
(``np.sin(d)``, ``d * 2``, ``np.arctan2(a, b)`` ...), so kinematics written once works on
floats, on Drake's AutoDiffXd object arrays and on Duals. The planners evaluate whole
trajectories as Duals (one numpy call per operation for every sample and every
derivative at once), which is ~100x faster than element-wise AutoDiffXd, then hand
value and Jacobian to ``MathematicalProgram`` at its boundary.
"""

from __future__ import annotations

import numpy as np

__all__ = ["Dual", "const_matmul", "jacobian_of", "seed", "stack", "value_of"]


def _val(x):
    return x.val if isinstance(x, Dual) else np.asarray(x, dtype=float)


class Dual:
    """Values with first derivatives: ``val`` shape S, ``grad`` shape S + (n,)."""

    __array_priority__ = 1000

    def __init__(self, val, grad):
        self.val = val if isinstance(val, np.ndarray) else np.asarray(val, dtype=float)
        self.grad = grad if isinstance(grad, np.ndarray) else np.asarray(grad, dtype=float)

    # -- construction -----------------------------------------------------------------
    @staticmethod
    def constant(val, n: int) -> Dual:
        val = np.asarray(val, dtype=float)
        return Dual(val, np.zeros(val.shape + (n,)))

    @property
    def n(self) -> int:
        return self.grad.shape[-1]

    @property
    def shape(self):
        return self.val.shape

    def __len__(self):
        return len(self.val)

    # -- indexing and shaping ---------------------------------------------------------
    def __getitem__(self, idx):
        if not isinstance(idx, tuple):
            idx = (idx,)
        return Dual(self.val[idx], self.grad[idx + (slice(None),)])

    def reshape(self, *shape):
        if len(shape) == 1 and isinstance(shape[0], tuple):
            shape = shape[0]
        return Dual(self.val.reshape(shape), self.grad.reshape(tuple(shape) + (self.n,)))

    @property
    def T(self):
        axes = tuple(range(self.val.ndim))[::-1]
        return Dual(self.val.transpose(axes), self.grad.transpose(axes + (self.val.ndim,)))

    # -- arithmetic -------------------------------------------------------------------
    # numpy broadcasting aligns trailing axes, and the derivative axis is always last, so
    # value shapes and derivative shapes broadcast consistently without help.
    def __add__(self, other):
        if not isinstance(other, Dual):
            val = self.val + np.asarray(other, dtype=float)
            grad = self.grad
            if grad.ndim - 1 < val.ndim:
                grad = np.broadcast_to(grad, val.shape + (grad.shape[-1],))
            return Dual(val, grad)
        return Dual(self.val + other.val, self.grad + other.grad)

    __radd__ = __add__

    def __neg__(self):
        return Dual(-self.val, -self.grad)

    def __sub__(self, other):
        if not isinstance(other, Dual):
            return self + (-np.asarray(other, dtype=float))
        return Dual(self.val - other.val, self.grad - other.grad)

    def __rsub__(self, other):
        # other - self for a constant other (a Dual other calls __sub__).
        return (-self) + other

    def __mul__(self, other):
        if not isinstance(other, Dual):
            c = np.asarray(other, dtype=float)
            return Dual(self.val * c, self.grad * c[..., None])
        val = self.val * other.val
        grad = self.grad * other.val[..., None] + other.grad * self.val[..., None]
        return Dual(val, grad)

    __rmul__ = __mul__

    def __truediv__(self, other):
        if not isinstance(other, Dual):
            return self * (1.0 / np.asarray(other, dtype=float))
        return self * other.reciprocal()

    def __rtruediv__(self, other):
        return self.reciprocal() * other

    def reciprocal(self) -> Dual:
        inv = 1.0 / self.val
        return Dual(inv, -self.grad * (inv * inv)[..., None])

    def __pow__(self, p):
        if isinstance(p, Dual):
            raise TypeError("Dual ** Dual is not supported")
        val = self.val**p
        return Dual(val, self.grad * (p * self.val ** (p - 1))[..., None])

    def sum(self, axis=None):
        if axis is None:
            return Dual(self.val.sum(), self.grad.reshape(-1, self.n).sum(axis=0))
        axis = axis % self.val.ndim
        return Dual(self.val.sum(axis=axis), self.grad.sum(axis=axis))

    def cumsum(self, axis=0):
        return Dual(np.cumsum(self.val, axis=axis), np.cumsum(self.grad, axis=axis))

    # -- comparisons act on values (for masks and branch choices) ----------------------
    def __lt__(self, other):
        return self.val < _val(other)

    def __gt__(self, other):
        return self.val > _val(other)

    def __repr__(self):
        return f"Dual(val={self.val!r}, n={self.n})"

    # -- numpy ufunc dispatch -----------------------------------------------------------
    def __array_ufunc__(self, ufunc, method, *inputs, **kwargs):
        if method != "__call__" or kwargs:
            return NotImplemented
        if len(inputs) == 2 and not all(isinstance(x, Dual) for x in inputs):
            # A constant and a Dual: the constant-operand paths, without lifting the
            # constant to a Dual with zero derivatives (the same values).
            a, b = inputs
            if ufunc is np.add:
                return b + a if isinstance(b, Dual) else a + b
            if ufunc is np.subtract:
                return b.__rsub__(a) if isinstance(b, Dual) else a - b
            if ufunc is np.multiply:
                return b * a if isinstance(b, Dual) else a * b
            if ufunc is np.true_divide:
                return b.__rtruediv__(a) if isinstance(b, Dual) else a / b
        n = next(x.n for x in inputs if isinstance(x, Dual))
        args = [x if isinstance(x, Dual) else Dual.constant(x, n) for x in inputs]
        if ufunc is np.add:
            return args[0] + args[1]
        if ufunc is np.subtract:
            return args[0] - args[1]
        if ufunc is np.multiply:
            return args[0] * args[1]
        if ufunc is np.true_divide:
            return args[0] / args[1]
        if ufunc is np.negative:
            return -args[0]
        x = args[0]
        if ufunc is np.sin:
            return Dual(np.sin(x.val), x.grad * np.cos(x.val)[..., None])
        if ufunc is np.cos:
            return Dual(np.cos(x.val), -x.grad * np.sin(x.val)[..., None])
        if ufunc is np.sqrt:
            r = np.sqrt(x.val)
            return Dual(r, x.grad * (0.5 / r)[..., None])
        if ufunc is np.square:
            return x * x
        if ufunc is np.arccos:
            return Dual(np.arccos(x.val), -x.grad * (1.0 / np.sqrt(1.0 - x.val**2))[..., None])
        if ufunc is np.arcsin:
            return Dual(np.arcsin(x.val), x.grad * (1.0 / np.sqrt(1.0 - x.val**2))[..., None])
        if ufunc is np.arctan2:
            y, xx = args
            r2 = y.val**2 + xx.val**2
            val = np.arctan2(y.val, xx.val)
            grad = (y.grad * xx.val[..., None] - xx.grad * y.val[..., None]) / r2[..., None]
            return Dual(val, grad)
        if ufunc is np.exp:
            e = np.exp(x.val)
            return Dual(e, x.grad * e[..., None])
        return NotImplemented


def seed(values) -> Dual:
    """Independent variables: a 1-D array whose Jacobian is the identity."""
    values = np.asarray(values, dtype=float).ravel()
    return Dual(values, np.eye(values.size))


def value_of(x) -> np.ndarray:
    return _val(x)


def jacobian_of(x) -> np.ndarray:
    """The derivative array of ``x`` flattened to (size, n)."""
    return x.grad.reshape(-1, x.n)


def stack(items, axis=-1) -> Dual:
    """``numpy.stack`` for Duals (constants are lifted)."""
    n = next(x.n for x in items if isinstance(x, Dual))
    lifted = [x if isinstance(x, Dual) else Dual.constant(x, n) for x in items]
    axis_val = axis if axis >= 0 else lifted[0].val.ndim + 1 + axis
    return Dual(
        np.stack([x.val for x in lifted], axis=axis_val),
        np.stack([x.grad for x in lifted], axis=axis_val),
    )


def const_matmul(matrix, x):
    """``matrix @ x`` for a constant (M, N) matrix and x of shape (N, ...) (float or Dual)."""
    matrix = np.asarray(matrix, dtype=float)
    if isinstance(x, Dual):
        return Dual(
            np.tensordot(matrix, x.val, axes=(1, 0)), np.tensordot(matrix, x.grad, axes=(1, 0))
        )
    return np.tensordot(matrix, np.asarray(x), axes=(1, 0))
