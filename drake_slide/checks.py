"""Input checks that raise clear errors: the argument, its value and the limit it broke.

Every public function of the project validates its inputs with these helpers so that a
bad input fails loudly at the boundary instead of producing a silently wrong number.
Errors are ``ValueError`` with messages of the form
``"<name> = <value> breaks <limit>"``.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "as_float_array",
    "check_finite",
    "check_in_range",
    "check_positive",
    "check_shape",
    "check_spd",
    "is_autodiff_array",
]


def _short(value) -> str:
    """Render a value for an error message without flooding the terminal."""
    arr = np.asarray(value, dtype=object) if not isinstance(value, np.ndarray) else value
    if arr.size > 12:
        return f"<array shape {arr.shape}>"
    if isinstance(value, np.ndarray):
        return np.array2string(value, precision=6, separator=", ")
    return _fmt(value)


def _fmt(value) -> str:
    """A scalar for an error message: numpy scalars print as plain numbers."""
    if isinstance(value, np.generic):
        value = value.item()
    return repr(value)


def is_autodiff_array(x) -> bool:
    """Return True when ``x`` is an object array (AutoDiffXd or Expression entries)."""
    return isinstance(x, np.ndarray) and x.dtype == object


def _float_view(x) -> np.ndarray:
    """Float values of ``x`` (the value part of AutoDiffXd entries)."""
    if is_autodiff_array(x):
        out = np.empty(x.shape)
        for idx, entry in np.ndenumerate(x):
            out[idx] = entry.value() if hasattr(entry, "value") else float(entry)
        return out
    return np.asarray(x, dtype=float)


def check_finite(name: str, x) -> None:
    """Raise if any entry of ``x`` is NaN or infinite."""
    values = _float_view(np.asarray(x) if not is_autodiff_array(x) else x)
    if not np.all(np.isfinite(values)):
        bad = np.argwhere(~np.isfinite(np.atleast_1d(values)))
        first = tuple(int(i) for i in bad[0])
        raise ValueError(
            f"{name} = {_short(values)} breaks 'all entries finite' "
            f"(first non-finite entry at index {first})"
        )


def check_shape(name: str, x, shape: tuple) -> None:
    """Raise unless ``x`` has ``shape``; ``None`` in ``shape`` matches any length."""
    actual = np.shape(x)
    ok = len(actual) == len(shape) and all(
        want is None or want == got for want, got in zip(shape, actual)
    )
    if not ok:
        pretty = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name} has shape {actual}, expected {pretty}")


def as_float_array(name: str, x, shape: tuple | None = None) -> np.ndarray:
    """Convert ``x`` to a finite float array, checking its shape when given."""
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{name} = {x!r} is not a numeric array") from err
    if shape is not None:
        check_shape(name, arr, shape)
    check_finite(name, arr)
    return arr


def check_positive(name: str, value, *, allow_zero: bool = False) -> None:
    """Raise unless the scalar ``value`` is finite and > 0 (or >= 0)."""
    v = float(value)
    if not np.isfinite(v):
        raise ValueError(f"{name} = {_fmt(value)} breaks 'finite'")
    if allow_zero and v < 0:
        raise ValueError(f"{name} = {_fmt(value)} breaks '{name} >= 0'")
    if not allow_zero and v <= 0:
        raise ValueError(f"{name} = {_fmt(value)} breaks '{name} > 0'")


def check_in_range(
    name: str, value, low=None, high=None, *, low_open=False, high_open=False
) -> None:
    """Raise unless ``low <= value <= high`` (open ends when requested)."""
    v = float(value)
    if not np.isfinite(v):
        raise ValueError(f"{name} = {_fmt(value)} breaks 'finite'")
    if low is not None and (v < low or (low_open and v == low)):
        op = ">" if low_open else ">="
        raise ValueError(f"{name} = {_fmt(value)} breaks '{name} {op} {low:g}'")
    if high is not None and (v > high or (high_open and v == high)):
        op = "<" if high_open else "<="
        raise ValueError(f"{name} = {_fmt(value)} breaks '{name} {op} {high:g}'")


def check_spd(name: str, matrix, *, size: int | None = None, rtol: float = 1e-9) -> None:
    """Raise unless ``matrix`` is finite, square, symmetric and positive definite."""
    values = _float_view(matrix) if is_autodiff_array(matrix) else np.asarray(matrix, float)
    if values.ndim != 2 or values.shape[0] != values.shape[1]:
        raise ValueError(f"{name} has shape {values.shape}, expected a square matrix")
    if size is not None and values.shape != (size, size):
        raise ValueError(f"{name} has shape {values.shape}, expected ({size}, {size})")
    check_finite(name, values)
    # Relative thresholds: the scale is the matrix's own largest entry, so a valid SPD
    # matrix of any unit (1e-9 or 1e9) passes and a singular one fails.
    scale = float(np.max(np.abs(values)))
    if scale == 0.0:
        raise ValueError(f"{name} = {_short(values)} breaks 'positive definite' (all zero)")
    asym = float(np.max(np.abs(values - values.T)))
    if asym > rtol * scale * 1e3:
        raise ValueError(
            f"{name} = {_short(values)} breaks 'symmetric' (max |A - A^T| = {asym:.3g})"
        )
    eig_min = float(np.min(np.linalg.eigvalsh(0.5 * (values + values.T))))
    if eig_min <= rtol * scale:
        raise ValueError(
            f"{name} = {_short(values)} breaks 'positive definite' "
            f"(smallest eigenvalue {eig_min:.3g} <= {rtol:g} x the largest entry {scale:.3g})"
        )
