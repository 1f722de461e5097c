"""The soft-catch mathematics of thesis Sec. 3.4, as pure functions on numpy arrays.

* :class:`BallFlight` is the free-flight model of the ball, p_ball(t) quadratic in time
  ("assuming the total external forces are constant"); :class:`FreeFlightFit` fits it
  by least squares to a history of position estimates (the CAF output), and
  :class:`FreeFlightDetector` decides that the ball is in free flight when the z
  acceleration of a short sliding-window fit falls below ``-threshold``.
* :func:`solve_catch_trajectory` solves Eqs. (3.1)-(3.4): x_arm(t), y_arm(t) cubic and
  z_arm(t) quadratic in time, plus the contact interval Delta t -- 12 equations in 12
  unknowns. The solution is closed form. In z, the relative height
  r(tau) = z_ball - z_arm is a quadratic with r(Delta t) = r'(Delta t) = 0 (Eqs. 3.3-3.4
  in z), i.e. a double root at Delta t: r(tau) = k (tau - Delta t)^2, so
  r(0) = k Delta t^2 and r'(0) = -2 k Delta t give Delta t = -2 r(0) / r'(0) -- the gap
  over the mean closing speed. With Delta t known, Eqs. (3.1)-(3.4) are a Hermite
  interpolation in x and y (cubic) and the z quadratic's curvature follows from the
  z velocity match. The system has a solution with Delta t > 0 exactly when the ball is
  above the end-point and closing on it (r(0) > 0, r'(0) < 0); otherwise
  :class:`CatchInfeasible` (a ``ValueError``) says which condition failed.
* :class:`StopTrajectory` is the deceleration of Eq. (3.5) from the contact state.
* :func:`palm_tilt` is the palming PD law: a palm tilt from the ball's position error.

Time arguments are on the station clock [s]; positions [m] in the world frame (z up).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_slide.caf import ConstantAccelerationFilter
from drake_slide.checks import as_float_array, check_in_range, check_positive

__all__ = [
    "BallFlight",
    "CatchInfeasible",
    "CatchTrajectory",
    "FreeFlightDetector",
    "FreeFlightFit",
    "STOP_MODES",
    "SlidingQuadratic",
    "StopTrajectory",
    "descent_crossing_time",
    "palm_tilt",
    "solve_catch_trajectory",
]

STOP_MODES = ("along_velocity", "per_axis")


class CatchInfeasible(ValueError):
    """Eqs. (3.1)-(3.4) have no solution with a positive contact interval."""


@dataclasses.dataclass(frozen=True)
class BallFlight:
    """Free flight p_ball(t) = c0 + c1 (t - t_ref) + c2 (t - t_ref)^2 (Sec. 3.4)."""

    # Reference time of the polynomial [s].
    t_ref: float
    # Coefficients (3, 3): rows c0 [m], c1 [m/s], c2 [m/s^2]; columns x, y, z.
    coefficients: np.ndarray

    def __post_init__(self):
        as_float_array("t_ref", self.t_ref)
        object.__setattr__(self, "coefficients",
                           as_float_array("coefficients", self.coefficients, (3, 3)))

    @classmethod
    def from_state(cls, *, t: float, position, velocity, acceleration) -> BallFlight:
        """The flight through ``position``, ``velocity`` at ``t`` with ``acceleration``."""
        p = as_float_array("position", position, (3,))
        v = as_float_array("velocity", velocity, (3,))
        a = as_float_array("acceleration", acceleration, (3,))
        return cls(t_ref=float(t), coefficients=np.array([p, v, 0.5 * a]))

    def shifted(self, offset) -> BallFlight:
        """The same flight displaced by ``offset`` [m] (a constant 3-vector)."""
        coefficients = self.coefficients.copy()
        coefficients[0] += as_float_array("offset", offset, (3,))
        return BallFlight(t_ref=self.t_ref, coefficients=coefficients)

    def position(self, t: float) -> np.ndarray:
        """p_ball(t) [m]."""
        tau = t - self.t_ref
        c0, c1, c2 = self.coefficients
        return c0 + tau * (c1 + tau * c2)

    def velocity(self, t: float) -> np.ndarray:
        """d/dt p_ball(t) [m/s]."""
        return self.coefficients[1] + 2.0 * (t - self.t_ref) * self.coefficients[2]

    def acceleration(self) -> np.ndarray:
        """The constant acceleration [m/s^2]."""
        return 2.0 * self.coefficients[2]


@dataclasses.dataclass(frozen=True)
class CatchTrajectory:
    """The end-point trajectory of Eqs. (3.1)-(3.4) from t* to the contact t* + Delta t.

    p_arm(t* + tau) = a0 + a1 tau + a2 tau^2 + a3 tau^3 per axis, with a3_z = 0.
    """

    # t*, the time the equations were solved [s].
    t_start: float
    # Delta t, the interval to the contact [s].
    duration: float
    # Coefficients (4, 3): rows a0 [m], a1 [m/s], a2 [m/s^2], a3 [m/s^3]; columns x, y, z.
    coefficients: np.ndarray

    @property
    def contact_time(self) -> float:
        """t_c = t* + Delta t [s]."""
        return self.t_start + self.duration

    def position(self, t: float) -> np.ndarray:
        """p_arm(t) [m] (the polynomial continues past the contact)."""
        tau = t - self.t_start
        a0, a1, a2, a3 = self.coefficients
        return a0 + tau * (a1 + tau * (a2 + tau * a3))

    def velocity(self, t: float) -> np.ndarray:
        """d/dt p_arm(t) [m/s]."""
        tau = t - self.t_start
        _, a1, a2, a3 = self.coefficients
        return a1 + tau * (2.0 * a2 + 3.0 * tau * a3)

    def acceleration(self, t: float) -> np.ndarray:
        """d^2/dt^2 p_arm(t) [m/s^2]."""
        tau = t - self.t_start
        return 2.0 * self.coefficients[2] + 6.0 * tau * self.coefficients[3]

    def residuals(self, *, p_arm, v_arm, ball: BallFlight) -> np.ndarray:
        """The 12 residuals of Eqs. (3.1)-(3.4) (zero for an exact solution) [m, m/s]."""
        t0, t1 = self.t_start, self.contact_time
        return np.concatenate([
            self.position(t0) - np.asarray(p_arm, float),
            self.velocity(t0) - np.asarray(v_arm, float),
            self.position(t1) - ball.position(t1),
            self.velocity(t1) - ball.velocity(t1),
        ])


def solve_catch_trajectory(*, t_now: float, p_arm, v_arm, ball: BallFlight,
                           min_duration: float = 1e-4) -> CatchTrajectory:
    """Solve Eqs. (3.1)-(3.4) for the cubic x, y and quadratic z end-point path and Delta t.

    ``p_arm``, ``v_arm``: the end-point's position [m] and velocity [m/s] at ``t_now``
    (= t*). Raises :class:`CatchInfeasible` when no solution with Delta t >=
    ``min_duration`` exists: the ball is not above the end-point, is not closing on it in
    z, or is so close that Delta t < ``min_duration``.
    """
    t_now = float(as_float_array("t_now", t_now))
    p0 = as_float_array("p_arm", p_arm, (3,))
    v0 = as_float_array("v_arm", v_arm, (3,))
    check_positive("min_duration", min_duration)
    pb, vb = ball.position(t_now), ball.velocity(t_now)
    gap = pb[2] - p0[2]  # r(0): ball height above the end-point
    closing = vb[2] - v0[2]  # r'(0)
    if not gap > 0.0:
        raise CatchInfeasible(
            f"ball height above the end-point z_ball - z_arm = {gap:.6g} m at t = "
            f"{t_now:.4f} s breaks 'z_ball - z_arm > 0' (Eq. 3.3 needs the ball above the palm)")
    if not closing < 0.0:
        raise CatchInfeasible(
            f"relative z velocity dz_ball/dt - dz_arm/dt = {closing:.6g} m/s at t = "
            f"{t_now:.4f} s breaks '< 0' (the ball is not closing on the palm, Eq. 3.4)")
    duration = -2.0 * gap / closing
    if not duration >= min_duration:
        raise CatchInfeasible(
            f"contact interval Delta t = {duration:.6g} s at t = {t_now:.4f} s breaks "
            f"'Delta t >= {min_duration:g} s'")
    t_c = t_now + duration
    p_c, v_c = ball.position(t_c), ball.velocity(t_c)
    h = duration
    dp = p_c - p0
    # Hermite cubic in x, y (Eqs. 3.1-3.4): p0 + v0 tau + a2 tau^2 + a3 tau^3.
    a2 = (3.0 * dp - (2.0 * v0 + v_c) * h) / h**2
    a3 = (-2.0 * dp + (v0 + v_c) * h) / h**3
    # Quadratic in z: the velocity match fixes the curvature (the position match then holds
    # by the choice of Delta t).
    a2[2] = (v_c[2] - v0[2]) / (2.0 * h)
    a3[2] = 0.0
    return CatchTrajectory(t_start=t_now, duration=duration,
                           coefficients=np.array([p0, v0, a2, a3]))


@dataclasses.dataclass(frozen=True)
class StopTrajectory:
    """Deceleration to rest from the contact state, Eq. (3.5).

    Each axis decelerates at a constant rate a_i = v_i(t_c)^2 / (2 d_i) against its
    velocity and then holds. With ``mode = "per_axis"`` d_i = d_stop for every axis, as
    Eq. (3.5) is printed (each axis then travels d_stop, the point sqrt(3) d_stop at most);
    with ``"along_velocity"`` (default) d_i = d_stop |v_i| / |v|, so every axis stops at
    the same instant 2 d_stop / |v| and the end-point travels d_stop in a straight line,
    which is the prose's "stop the ball in a predefined distance d_stop".
    """

    # Contact time t_c [s], end-point position [m] and velocity [m/s] at t_c.
    t_contact: float
    position_contact: np.ndarray
    velocity_contact: np.ndarray
    # d_stop [m] and the mode (see the class docstring).
    d_stop: float
    mode: str = "along_velocity"

    def __post_init__(self):
        as_float_array("t_contact", self.t_contact)
        object.__setattr__(self, "position_contact",
                           as_float_array("position_contact", self.position_contact, (3,)))
        object.__setattr__(self, "velocity_contact",
                           as_float_array("velocity_contact", self.velocity_contact, (3,)))
        check_positive("d_stop", self.d_stop)
        if self.mode not in STOP_MODES:
            raise ValueError(f"mode = {self.mode!r} breaks 'one of {STOP_MODES}'")

    @property
    def decelerations(self) -> np.ndarray:
        """Per-axis acceleration during the stop (opposes the velocity) [m/s^2], Eq. (3.5)."""
        v = self.velocity_contact
        if self.mode == "per_axis":
            return -np.sign(v) * v**2 / (2.0 * self.d_stop)
        return -v * np.linalg.norm(v) / (2.0 * self.d_stop)

    @property
    def stop_durations(self) -> np.ndarray:
        """Per-axis time to rest [s] (0 for an axis at rest)."""
        v = np.abs(self.velocity_contact)
        a = np.abs(self.decelerations)
        return np.divide(v, a, out=np.zeros(3), where=a > 0)

    @property
    def rest_time(self) -> float:
        """When the last axis comes to rest [s]."""
        return self.t_contact + float(np.max(self.stop_durations))

    @property
    def rest_position(self) -> np.ndarray:
        """Where the end-point comes to rest [m]."""
        return self.position(self.rest_time)

    def _tau(self, t: float) -> np.ndarray:
        return np.clip(t - self.t_contact, 0.0, self.stop_durations)

    def position(self, t: float) -> np.ndarray:
        """End-point position [m] (the contact position before t_c)."""
        tau = self._tau(t)
        return self.position_contact + tau * (self.velocity_contact
                                              + 0.5 * tau * self.decelerations)

    def velocity(self, t: float) -> np.ndarray:
        """End-point velocity [m/s]."""
        return self.velocity_contact + self._tau(t) * self.decelerations

    def acceleration(self, t: float) -> np.ndarray:
        """End-point acceleration [m/s^2] (Eq. 3.5 while an axis is stopping, else 0)."""
        tau = t - self.t_contact
        moving = (tau >= 0.0) & (tau < self.stop_durations)
        return np.where(moving, self.decelerations, 0.0)


def palm_tilt(error_xy, error_rate_xy, *, kp: float, kd: float, max_tilt: float) -> np.ndarray:
    """Palming PD law (Sec. 3.4): world rotation vector [rad] of the palm tilt.

    ``error_xy``: ball centre minus palm centre in the world x-y plane [m]; its rate
    [m/s]. The tilt raises the side the ball is on: theta_x = u_y, theta_y = -u_x with
    u = kp e + kd de/dt, clipped to ``max_tilt`` [rad] in magnitude.
    """
    e = as_float_array("error_xy", error_xy, (2,))
    de = as_float_array("error_rate_xy", error_rate_xy, (2,))
    check_in_range("max_tilt", max_tilt, 0.0, math.pi / 2)
    u = kp * e + kd * de
    tilt = np.array([u[1], -u[0], 0.0])
    norm = float(np.linalg.norm(tilt))
    if norm > max_tilt:
        tilt *= max_tilt / norm
    return tilt


class FreeFlightFit:
    """Least-squares quadratic of the ball's position history in free flight (Sec. 3.4).

    Samples (t, p) are the CAF estimates at the control ticks. Uses the CAF's centred
    closed-form fit (:class:`drake_slide.caf.ConstantAccelerationFilter`) over the
    ``capacity`` newest samples.
    """

    def __init__(self, *, capacity: int = 600):
        self._filter = ConstantAccelerationFilter(n=capacity, m=capacity, max_age=1e9)

    def __len__(self) -> int:
        return len(self._filter)

    def add(self, t: float, position) -> None:
        """Add the position estimate [m] at time ``t`` [s]."""
        p = as_float_array("position", position, (3,))
        self._filter.add(t, np.concatenate([p, np.zeros(3)]))

    def span(self) -> float:
        """Time spanned by the samples [s]."""
        times, _ = self._filter.samples()
        return float(times[-1] - times[0]) if len(times) else 0.0

    def flight(self) -> BallFlight:
        """The fitted :class:`BallFlight` (ValueError with fewer than 3 samples)."""
        fit = self._filter.fit()
        return BallFlight(t_ref=fit.t_center, coefficients=fit.coefficients[:, :3])


class SlidingQuadratic:
    """Least-squares quadratic in time of the ``window`` newest 3-vectors (value, rate).

    The CAF's closed-form fit (:class:`drake_slide.caf.ConstantAccelerationFilter`) on a
    short window: smooths a noisy signal and differentiates it.
    """

    def __init__(self, *, window: int):
        if isinstance(window, bool) or int(window) != window or window < 3:
            raise ValueError(f"window = {window!r} breaks 'integer >= 3'")
        self.window = int(window)
        self._filter = ConstantAccelerationFilter(n=self.window, m=self.window, max_age=1e9)

    def __len__(self) -> int:
        return len(self._filter)

    def add(self, t: float, value) -> None:
        """Add the sample ``value`` (3) at time ``t`` [s]."""
        x = as_float_array("value", value, (3,))
        self._filter.add(t, np.concatenate([x, np.zeros(3)]))

    def value(self, t: float) -> np.ndarray:
        """The fitted value at ``t`` (ValueError with fewer than 3 samples)."""
        return self._filter.fit().pose(t)[:3]

    def rate(self, t: float) -> np.ndarray:
        """The fitted rate of change at ``t``."""
        return self._filter.fit().velocity(t)[:3]

    def acceleration(self) -> np.ndarray:
        """The fitted (constant) second derivative."""
        return self._filter.fit().acceleration()[:3]


class FreeFlightDetector:
    """Free-flight detection by a z-acceleration threshold (Sec. 3.4).

    Fits a quadratic to the ``window`` newest position estimates; the ball is in free
    flight once the fitted z acceleration is below ``-threshold`` on ``ticks``
    consecutive samples.
    """

    def __init__(self, *, threshold: float, window: int, ticks: int):
        check_positive("threshold", threshold)
        if isinstance(ticks, bool) or int(ticks) != ticks or ticks < 1:
            raise ValueError(f"ticks = {ticks!r} breaks 'integer >= 1'")
        self.threshold = float(threshold)
        self._ticks = int(ticks)
        self._fit = SlidingQuadratic(window=window)
        self._count = 0
        self.z_acceleration = math.nan

    def add(self, t: float, position) -> bool:
        """Add an estimate [m] at ``t`` [s]; True once free flight is detected."""
        self._fit.add(t, position)
        if len(self._fit) < self._fit.window:
            return False
        self.z_acceleration = float(self._fit.acceleration()[2])
        self._count = self._count + 1 if self.z_acceleration < -self.threshold else 0
        return self._count >= self._ticks


def descent_crossing_time(flight: BallFlight, *, height: float, after: float) -> float | None:
    """When the ball, descending, passes ``height`` [m] (the later root, >= ``after``)."""
    c0, c1, c2 = flight.coefficients[:, 2]
    # c2 tau^2 + c1 tau + (c0 - height) = 0 with tau = t - t_ref; c2 < 0 under gravity.
    if not c2 < 0.0:
        return None
    disc = c1 * c1 - 4.0 * c2 * (c0 - height)
    if disc < 0.0:
        return None
    tau = (-c1 - math.sqrt(disc)) / (2.0 * c2)
    t = flight.t_ref + tau
    return t if t >= after else None
