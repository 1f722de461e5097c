"""The Constant Acceleration Filter (CAF) of thesis Sec. 3.3.

Motion-capture poses arrive at ~360 Hz with a random transport delay and are stamped
with their *receive* time; a 500 Hz control loop asks for the pose "now". The CAF keeps
the m most recent (receive time, pose) samples and, at a query time t*, fits a quadratic
in time to the n newest samples of each of the 6 pose coordinates by least squares and
evaluates it at t* (Sec. 3.3.1, Fig. 3.5a; m = n = 10 in Sec. 3.3.2).

Implementation notes (all measured in ``drake-slide bench --only 'caf.*'``):

* The buffer stores each sample as a column [1, tau, tau^2, x, y, z, roll, pitch, yaw]
  of one (9, m) array, sorted by receive time. A fit writes tau = t - t_c (times centred
  on the middle of the window, which removes the large absolute clock value) into rows
  1-2 and forms the 3x3 normal matrix and the 3x6 right-hand sides with one matrix
  product. The normal equations are solved in closed form (cofactors). Centring is the
  whole conditioning fix: scaling tau by the window length would multiply every entry
  of the cofactor formulas by the same power of the scale, which changes no rounding.
* The fit depends only on the buffer, so it is cached until the next :meth:`add`; a
  prediction then costs one quadratic evaluation.
* Angles (roll, pitch, yaw) are unwrapped when a sample is inserted: its angles are
  moved by a multiple of 2 pi to lie within pi of the newest stored sample. The stored
  angles are therefore a continuous track and the fit needs no unwrapping of its own.
  Whenever the window spans less than pi in an angle (at 360 Hz and n = 10: slower
  than ~115 rad/s) this is exactly "unwrap relative to the newest sample"; for faster
  spins it still follows each step below pi. Predictions are wrapped to (-pi, pi].
* Exact duplicate receive times: the later :meth:`add` replaces the stored sample
  (newest arrival wins), so the stored times are strictly increasing and any >= 3
  samples define a unique quadratic. Near-duplicates are fine; a window whose times are
  numerically fewer than three distinct values raises ValueError instead of returning
  a meaningless fit.
* Out-of-order samples are inserted at their place in time; a sample older than
  everything in a full buffer is dropped (:meth:`add` returns False).
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from drake_slide.checks import check_finite, check_positive, check_shape
from drake_slide.units import wrap_angle

__all__ = ["CafPrediction", "ConstantAccelerationFilter", "QuadraticFit", "wrap_angle"]

POSE_SIZE = 6
ANGLES = slice(3, 6)  # roll, pitch, yaw within a pose [x, y, z, roll, pitch, yaw]
_PI = math.pi
_TWO_PI = 2.0 * math.pi
# A window is degenerate when det(M) / (M00 M11 M22) of its centred normal matrix falls
# below this (the ratio is invariant to the time scale; it is ~0.1-0.5 for a regular
# window and 0 for fewer than three distinct times).
_DEGENERATE_RATIO = 1e-12


class CafPrediction(NamedTuple):
    """A CAF prediction: the pose at the query time and how old the newest data was."""

    # Predicted pose [x, y, z, roll, pitch, yaw] [m, m, m, rad, rad, rad], angles in (-pi, pi].
    pose: np.ndarray
    # True when age > max_age: the pose is extrapolated far beyond the data.
    stale: bool
    # t_query - receive time of the newest sample [s] (negative for a query in the past).
    age: float


@dataclasses.dataclass(frozen=True)
class QuadraticFit:
    """The least-squares quadratic of the CAF: p(t) = c0 + c1 (t - t_c) + c2 (t - t_c)^2."""

    # Centre time t_c of the window [s].
    t_center: float
    # Receive time of the newest sample in the window [s].
    t_newest: float
    # Coefficients (3, 6): rows c0, c1, c2 per pose coordinate; angles unwrapped.
    coefficients: np.ndarray
    # Number of samples fitted.
    samples: int

    def pose(self, t: float) -> np.ndarray:
        """Fitted pose at time ``t`` (angles wrapped to (-pi, pi]), Sec. 3.3.1."""
        tau = float(t) - self.t_center
        c0, c1, c2 = self.coefficients
        pose = c0 + tau * (c1 + tau * c2)
        pose[ANGLES] = wrap_angle(pose[ANGLES])
        return pose

    def velocity(self, t: float) -> np.ndarray:
        """Time derivative of the fitted pose at ``t`` [m/s, rad/s]."""
        tau = float(t) - self.t_center
        return self.coefficients[1] + 2.0 * tau * self.coefficients[2]

    def acceleration(self) -> np.ndarray:
        """The constant acceleration of the fit [m/s^2, rad/s^2]."""
        return 2.0 * self.coefficients[2]


class ConstantAccelerationFilter:
    """Quadratic-in-time least-squares predictor of a 6-DOF pose stream, Sec. 3.3.1.

    ``n`` (>= 3) newest samples are fitted, out of a buffer of ``m`` (>= n, default n)
    samples sorted by receive time. A prediction more than ``max_age`` seconds after the
    newest sample is still returned but flagged ``stale``.
    """

    def __init__(self, *, n: int = 10, m: int | None = None, max_age: float = 0.05):
        if isinstance(n, bool) or int(n) != n or n < 3:
            raise ValueError(f"n = {n!r} breaks 'integer n >= 3' (a quadratic needs three)")
        m = n if m is None else m
        if isinstance(m, bool) or int(m) != m or m < n:
            raise ValueError(f"m = {m!r} breaks 'integer m >= n = {int(n)}'")
        check_positive("max_age", max_age)
        self._n = int(n)
        self._m = int(m)
        self.max_age = float(max_age)
        self._times = np.zeros(self._m)
        # Columns [1, tau, tau^2, pose(6)] per sample; rows 1-2 are scratch for the fit.
        self._columns = np.zeros((3 + POSE_SIZE, self._m))
        self._columns[0] = 1.0
        self._count = 0
        self._fit = None  # cached closed-form solution, see _compute_fit

    # ------------------------------------------------------------------ properties
    @property
    def n(self) -> int:
        """Number of newest samples fitted."""
        return self._n

    @property
    def m(self) -> int:
        """Buffer capacity."""
        return self._m

    def __len__(self) -> int:
        return self._count

    @property
    def newest_time(self) -> float:
        """Receive time of the newest sample [s] (ValueError when empty)."""
        if not self._count:
            raise ValueError("the filter holds 0 samples, breaks 'samples >= 1'")
        return self._times.item(self._count - 1)

    def samples(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the stored receive times (k,) and poses (k, 6), oldest first.

        The angles are the stored continuous track (unwrapped, see the module notes).
        """
        k = self._count
        return self._times[:k].copy(), self._columns[3:, :k].T.copy()

    def clear(self) -> None:
        """Drop every sample."""
        self._count = 0
        self._fit = None

    # ------------------------------------------------------------------ insertion
    def add(self, t_receive: float, pose) -> bool:
        """Store a pose [x, y, z, roll, pitch, yaw] received at ``t_receive`` [s].

        Returns False when the sample was dropped (older than everything in a full
        buffer), True otherwise. An exact duplicate receive time replaces the stored
        sample. Raises ValueError for a non-finite time, or a pose that is not 6 finite
        numbers.
        """
        try:
            t = float(t_receive)
            pose = np.asarray(pose, dtype=float)
        except (TypeError, ValueError) as err:
            raise ValueError(
                f"t_receive = {t_receive!r}, pose = {pose!r} are not a number and a numeric "
                "array"
            ) from err
        if not math.isfinite(t):
            raise ValueError(f"t_receive = {t_receive!r} breaks 'finite'")
        if pose.shape != (POSE_SIZE,):
            check_shape("pose", pose, (POSE_SIZE,))
        x, y, z, roll, pitch, yaw = values = pose.tolist()
        # One scalar test for the common case; a finite sum can only overflow to inf for
        # entries near 1e308, which the exact array test below then lets through.
        if not math.isfinite(x + y + z + roll + pitch + yaw):
            check_finite("pose", pose)
        return self._store(t, values)

    def add_values(self, t_receive: float, values: list) -> bool:
        """:meth:`add` for a float time and a list of 6 floats, without array conversions.

        The station's estimator feeds every sample through here. Anything else (another
        type, a non-finite number) goes through :meth:`add`, which raises the same
        errors; the stored result is identical to ``add(t_receive, values)``.
        """
        if type(t_receive) is float and type(values) is list and len(values) == POSE_SIZE:
            try:
                finite = math.isfinite(t_receive + sum(values))
            except TypeError:
                finite = False
            if finite:
                return self._store(t_receive, values)
        return self.add(t_receive, values)

    def copy(self) -> ConstantAccelerationFilter:
        """An independent copy (the buffers copied; the cached fit, immutable, shared)."""
        clone = object.__new__(type(self))
        clone.__dict__.update(self.__dict__)
        clone._times = self._times.copy()
        clone._columns = self._columns.copy()
        return clone

    def _store(self, t: float, values: list) -> bool:
        """Insert a validated sample: t finite, values 6 finite floats."""
        x, y, z, roll, pitch, yaw = values
        count, times, cols = self._count, self._times, self._columns
        if count and t <= times.item(count - 1):
            return self._insert_not_newest(t, values)
        if count == self._m:  # drop the oldest
            times[:-1] = times[1:]
            cols[3:, :-1] = cols[3:, 1:]
            count -= 1
        if count:  # unwrap within pi of the newest stored sample
            r0, p0, y0 = cols[6:9, count - 1].tolist()
            roll = r0 + (_PI - (_PI - roll + r0) % _TWO_PI)
            pitch = p0 + (_PI - (_PI - pitch + p0) % _TWO_PI)
            yaw = y0 + (_PI - (_PI - yaw + y0) % _TWO_PI)
        times[count] = t
        cols[3:, count] = (x, y, z, roll, pitch, yaw)
        self._count = count + 1
        self._fit = None
        if not (-_PI < roll <= _PI and -_PI < pitch <= _PI and -_PI < yaw <= _PI):
            self._recenter_angles()
        return True

    def _insert_not_newest(self, t: float, values: list) -> bool:
        count, times, cols = self._count, self._times, self._columns
        newest = cols[6:9, count - 1]
        angles = newest + wrap_angle(np.array(values[3:]) - newest)
        pos = int(np.searchsorted(times[:count], t))
        if times[pos] == t:  # exact duplicate receive time: newest arrival wins
            index = pos
        elif count == self._m:
            if pos == 0:
                return False  # older than everything in a full buffer
            times[: pos - 1] = times[1:pos]
            cols[3:, : pos - 1] = cols[3:, 1:pos]
            index = pos - 1
        else:
            times[pos + 1 : count + 1] = times[pos:count]
            cols[3:, pos + 1 : count + 1] = cols[3:, pos:count]
            index = pos
            self._count = count + 1
        times[index] = t
        cols[3:6, index] = values[:3]
        cols[6:9, index] = angles
        self._fit = None
        return True

    def _recenter_angles(self) -> None:
        """Shift the stored angle track by multiples of 2 pi so the newest is in (-pi, pi]."""
        k = self._count
        newest = self._columns[6:9, k - 1]
        shift = newest - wrap_angle(newest)
        self._columns[6:9, :k] -= shift[:, None]

    # ------------------------------------------------------------------ prediction
    def _compute_fit(self):
        """Least-squares quadratic of the n newest samples via the 3x3 normal equations."""
        count = self._count
        if count < 3:
            raise ValueError(
                f"the filter holds {count} samples, breaks 'samples >= 3' "
                "(a quadratic in time needs three)"
            )
        start = count - self._n if count > self._n else 0
        t_center = 0.5 * (self._times.item(start) + self._times.item(count - 1))
        if start == 0 and count == self._m:  # the usual full buffer: no slicing
            window, times = self._columns, self._times
        else:
            window, times = self._columns[:, start:count], self._times[start:count]
        tau = window[1]
        np.subtract(times, t_center, out=tau)
        np.multiply(tau, tau, out=window[2])
        # Rows 0-2: normal matrix M (3x3) beside the right-hand sides V^T Y (3x6).
        (m00, m01, m02, *b0), (_, m11, m12, *b1), (_, _, m22, *b2) = np.dot(
            window[:3], window.T
        ).tolist()
        c00 = m11 * m22 - m12 * m12
        c01 = m02 * m12 - m01 * m22
        c02 = m01 * m12 - m02 * m11
        c11 = m00 * m22 - m02 * m02
        c12 = m01 * m02 - m00 * m12
        c22 = m00 * m11 - m01 * m01
        det = m00 * c00 + m01 * c01 + m02 * c02
        if not det > _DEGENERATE_RATIO * m00 * m11 * m22:
            raise ValueError(
                f"receive times of the {count - start} newest samples span "
                f"{self._times.item(count - 1) - self._times.item(start):.3g} s and break "
                "'at least 3 distinct times' numerically (normal matrix singular)"
            )
        inv = 1.0 / det
        self._fit = fit = (
            t_center, c00 * inv, c01 * inv, c02 * inv, c11 * inv, c12 * inv, c22 * inv,
            b0, b1, b2, self._times.item(count - 1), count - start,
        )
        return fit

    def predict(self, t_query: float) -> CafPrediction:
        """Pose of the fitted quadratic at ``t_query`` [s], Sec. 3.3.1 (angles in (-pi, pi]).

        The fit uses the n newest samples, or all stored ones while fewer than n (>= 3)
        have arrived. Raises ValueError with fewer than 3 samples or a non-finite
        ``t_query``.
        """
        try:
            tq = float(t_query)
        except (TypeError, ValueError) as err:
            raise ValueError(f"t_query = {t_query!r} is not a number") from err
        if not math.isfinite(tq):
            raise ValueError(f"t_query = {t_query!r} breaks 'finite'")
        values, age = self.predict_values(tq)
        return CafPrediction(np.array(values), age > self.max_age, age)

    def predict_values(self, t_query: float) -> tuple[list, float]:
        """:meth:`predict`'s pose as a list of 6 floats, and the age, for a finite float
        ``t_query`` (not checked; the station's estimator calls it every tick)."""
        fit = self._fit or self._compute_fit()
        t_center, i00, i01, i02, i11, i12, i22, b0, b1, b2, t_newest, _ = fit
        tq = t_query
        tau = tq - t_center
        tau2 = tau * tau
        # Weights g = M^-1 [1, tau, tau^2]; the prediction is g . (V^T Y).
        g0 = i00 + i01 * tau + i02 * tau2
        g1 = i01 + i11 * tau + i12 * tau2
        g2 = i02 + i12 * tau + i22 * tau2
        x, y, z, roll, pitch, yaw = [g0 * p + g1 * q + g2 * r for p, q, r in zip(b0, b1, b2)]
        return [
            x, y, z,
            _PI - (_PI - roll) % _TWO_PI,
            _PI - (_PI - pitch) % _TWO_PI,
            _PI - (_PI - yaw) % _TWO_PI,
        ], tq - t_newest

    def fit(self) -> QuadraticFit:
        """The current least-squares quadratic, with coefficients for velocity/acceleration."""
        t_center, i00, i01, i02, i11, i12, i22, b0, b1, b2, t_newest, k = (
            self._fit or self._compute_fit()
        )
        inverse = np.array([[i00, i01, i02], [i01, i11, i12], [i02, i12, i22]])
        coefficients = inverse @ np.array([b0, b1, b2])
        return QuadraticFit(t_center=t_center, t_newest=t_newest, coefficients=coefficients,
                            samples=k)
