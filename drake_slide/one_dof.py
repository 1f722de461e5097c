"""The 1-DOF sliding template of thesis Sec. 4.1 and the proof of Theorem 1 (App. A).

An object of unit mass rests on a single finger; Coulomb friction lets the finger push
the object with an acceleration of at most ``a_o = mu f_N``. With ``d = q_o - q_f`` the
object position relative to the finger, this module gives

* the forward and inverse dynamics of Sec. 4.1.1-4.1.2 (:func:`forward_dynamics`,
  :func:`inverse_dynamics`);
* the three-phase stick-slide-stick plan of Sec. 4.1.3, Eqs. (4.1)-(4.5)
  (:func:`one_dof_plan`, :class:`OneDofPlan`);
* the conditions of Theorem 1 (Sec. 4.1.4) and the worst-case sliding errors of
  App. A, Eqs. (A.1)-(A.2) (:func:`theorem1_conditions`, :func:`check_theorem1`,
  :func:`worst_case_sliding_errors`);
* an exact, event-driven stick/slip simulator for a piecewise-constant finger
  acceleration (:func:`simulate_one_dof`), and
* the iterative error-reduction experiment of Fig. 4.4 (:func:`iterate_error_reduction`,
  :func:`worst_case_error_reduction`).

Sign convention (a correction of the thesis text). Friction opposes relative sliding, so
while the object slides with ``d_dot != 0`` its acceleration is ``-sgn(d_dot) a_o`` and
``d_ddot = -sgn(d_dot) a_o - q_f_ddot``. Sec. 4.1.1 prints ``+sgn(d_dot) a_o``, which
would make friction speed the sliding up; that contradicts the thesis' own Eqs. (4.2) and
(4.3) (the object decelerates at ``a_o`` while it slides ahead of the braking finger) and
its stick-case formula. Likewise the slip-initiating inverse of Sec. 4.1.2 is
``q_f_ddot = -sgn(d_ddot) a_o - d_ddot`` (the printed ``+sgn`` gives |q_f_ddot| < a_o
for small d_ddot, which sticks). Tests check both against the plan and the simulator.

Everything is in SI units with unit object mass, so forces are accelerations [m/s^2].
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_slide.checks import as_float_array, check_finite, check_in_range, check_positive

__all__ = [
    "AccelerationSchedule",
    "ErrorReductionResult",
    "FingerAccelerationRange",
    "MotionSegment",
    "OneDofPlan",
    "OneDofSamples",
    "OneDofSimulation",
    "SimulationEvent",
    "Theorem1Conditions",
    "check_theorem1",
    "forward_dynamics",
    "inverse_dynamics",
    "iterate_error_reduction",
    "one_dof_plan",
    "simulate_one_dof",
    "theorem1_a_bounds",
    "theorem1_a_f_bound",
    "theorem1_a_f_bound_appendix",
    "theorem1_conditions",
    "theorem1_rho_min",
    "worst_case_error_reduction",
    "worst_case_sliding_errors",
]

STICK = "stick"
SLIP_POSITIVE = "slip+"  # sliding with d_dot > 0 (object moving ahead of the finger)
SLIP_NEGATIVE = "slip-"  # sliding with d_dot < 0


def _finite(name: str, value) -> float:
    """``value`` as a float, or ValueError naming ``name`` if it is not a finite number."""
    try:
        v = float(value)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{name} = {value!r} is not a number") from err
    check_finite(name, v)
    return v


def _check_greater(name: str, value: float, other_name: str, other_value: float) -> None:
    """Raise unless ``value > other_value``, naming both quantities."""
    if not value > other_value:
        raise ValueError(
            f"{name} = {value!r} breaks '{name} > {other_name} = {other_value:g}'"
        )


def _sign(x: float) -> float:
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


# --------------------------------------------------------------------------------------
# Forward and inverse dynamics, Sec. 4.1.1-4.1.2
# --------------------------------------------------------------------------------------


def forward_dynamics(d_dot: float, finger_acceleration: float, a_o: float) -> float:
    """Relative sliding acceleration d_ddot for a finger acceleration, Sec. 4.1.1.

    ``d_dot != 0``: ``d_ddot = -sgn(d_dot) a_o - q_f_ddot`` (friction opposes sliding; see
    the module docstring for the sign). ``d_dot == 0`` and ``|q_f_ddot| <= a_o``: the
    object sticks, ``d_ddot = 0``. ``d_dot == 0`` and ``|q_f_ddot| > a_o``: slip starts
    with ``d_ddot = sgn(q_f_ddot) a_o - q_f_ddot``.
    """
    d_dot = _finite("d_dot", d_dot)
    u = _finite("finger_acceleration", finger_acceleration)
    check_positive("a_o", a_o)
    a_o = float(a_o)
    if d_dot != 0.0:
        return -_sign(d_dot) * a_o - u
    if abs(u) <= a_o:
        return 0.0
    return _sign(u) * a_o - u


@dataclasses.dataclass(frozen=True)
class FingerAccelerationRange:
    """Finger accelerations [low, high] that give a desired d_ddot, Sec. 4.1.2.

    ``low == high`` when the answer is unique (sliding, or initiating slip); for the
    sticking case ``d_dot == d_ddot == 0`` it is the closed interval ``[-a_o, a_o]``.
    """

    low: float
    high: float

    @property
    def is_unique(self) -> bool:
        return self.low == self.high

    @property
    def value(self) -> float:
        """The unique finger acceleration (ValueError when the answer is an interval)."""
        if not self.is_unique:
            raise ValueError(
                f"finger acceleration range = [{self.low:g}, {self.high:g}] breaks "
                "'unique value' (any value in the interval sticks)"
            )
        return self.low

    def contains(self, finger_acceleration: float) -> bool:
        return self.low <= finger_acceleration <= self.high


def inverse_dynamics(d_dot: float, d_ddot: float, a_o: float) -> FingerAccelerationRange:
    """Finger accelerations that produce a desired relative acceleration, Sec. 4.1.2.

    ``d_dot != 0``: ``q_f_ddot = -sgn(d_dot) a_o - d_ddot``. ``d_dot == d_ddot == 0``:
    any ``|q_f_ddot| <= a_o`` keeps sticking, returned as the interval [-a_o, a_o].
    ``d_dot == 0, d_ddot != 0`` (initiate slip): ``q_f_ddot = -sgn(d_ddot) a_o - d_ddot``,
    whose magnitude exceeds ``a_o`` as slip requires.
    """
    d_dot = _finite("d_dot", d_dot)
    d_ddot = _finite("d_ddot", d_ddot)
    check_positive("a_o", a_o)
    a_o = float(a_o)
    if d_dot != 0.0:
        u = -_sign(d_dot) * a_o - d_ddot
    elif d_ddot == 0.0:
        return FingerAccelerationRange(-a_o, a_o)
    else:
        u = -_sign(d_ddot) * a_o - d_ddot
    return FingerAccelerationRange(u, u)


# --------------------------------------------------------------------------------------
# Piecewise-constant finger acceleration schedules and the three-phase plan, Sec. 4.1.3
# --------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class AccelerationSchedule:
    """A piecewise-constant finger acceleration: ``accelerations[i]`` for ``durations[i]``.

    Durations are >= 0 [s] and accelerations finite [m/s^2]; after the last segment the
    finger acceleration is zero.
    """

    durations: tuple[float, ...]
    accelerations: tuple[float, ...]

    def __post_init__(self):
        durations = as_float_array("durations", self.durations, (None,))
        accelerations = as_float_array("accelerations", self.accelerations, (None,))
        if durations.shape != accelerations.shape:
            raise ValueError(
                f"accelerations has {accelerations.size} entries, expected "
                f"{durations.size} (one per duration)"
            )
        if np.any(durations < 0):
            i = int(np.argmax(durations < 0))
            raise ValueError(
                f"durations[{i}] = {float(durations[i])!r} breaks 'durations[{i}] >= 0'"
            )
        object.__setattr__(self, "durations", tuple(float(x) for x in durations))
        object.__setattr__(self, "accelerations", tuple(float(x) for x in accelerations))

    @property
    def breaks(self) -> np.ndarray:
        """Segment boundary times [0, t_1, ..., t_end] [s]."""
        return np.concatenate([[0.0], np.cumsum(self.durations)])

    @property
    def duration(self) -> float:
        return float(sum(self.durations))

    def acceleration(self, t) -> np.ndarray:
        """Finger acceleration at times ``t`` (right-continuous; zero outside [0, end))."""
        t = np.asarray(t, dtype=float)
        breaks = self.breaks
        index = np.searchsorted(breaks, t, side="right") - 1
        values = np.concatenate([self.accelerations, [0.0]])
        inside = (index >= 0) & (index < len(self.durations))
        return np.where(inside, values[np.clip(index, 0, len(self.durations))], 0.0)

    def finger_motion(self, t, *, velocity0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Exact finger position and velocity at ``t`` starting at q_f = 0, v_f = velocity0."""
        t = np.asarray(t, dtype=float)
        breaks = self.breaks
        acc = np.array(self.accelerations + (0.0,))
        dur = np.diff(breaks)
        v_knots = velocity0 + np.concatenate([[0.0], np.cumsum(acc[:-1] * dur)])
        q_knots = np.concatenate(
            [[0.0], np.cumsum(v_knots[:-1] * dur + 0.5 * acc[:-1] * dur**2)]
        )
        index = np.clip(np.searchsorted(breaks, t, side="right") - 1, 0, len(dur))
        tau = np.maximum(t - breaks[index], 0.0)
        v = v_knots[index] + acc[index] * tau
        q = q_knots[index] + v_knots[index] * tau + 0.5 * acc[index] * tau**2
        return q, v


def _check_plan_accelerations(a_f: float, a_o: float, a: float) -> tuple[float, float, float]:
    """Validate a_f > a_o > a > 0 (Sec. 4.1) and return them as floats."""
    a_f = _finite("a_f", a_f)
    a_o = _finite("a_o", a_o)
    a = _finite("a", a)
    check_positive("a", a)
    _check_greater("a_o", a_o, "a", a)
    _check_greater("a_f", a_f, "a_o", a_o)
    return a_f, a_o, a


@dataclasses.dataclass(frozen=True)
class OneDofPlan:
    """Three-phase (stick, slide, stick) finger motion of Sec. 4.1.3, Eqs. (4.1)-(4.5).

    The finger accelerates at ``s a`` for T1, at ``-s a_f`` for T2 and at ``s a`` for
    T3 + T4, with ``s = sgn(d_goal)`` (a negative goal mirrors the plan). The object
    sticks for T1, slides for T2 + T3 and sticks for T4.
    """

    # Maximum finger acceleration a_f [m/s^2].
    a_f: float
    # Planned maximum object acceleration a_o = mu_0 f_N (unit mass) [m/s^2].
    a_o: float
    # Finger acceleration a of the sticking phases [m/s^2].
    a: float
    # Desired relative displacement d(T) = q_o(T) - q_f(T) [m].
    d_goal: float
    # Phase durations [s].
    T1: float
    T2: float
    T3: float
    T4: float

    @property
    def direction(self) -> float:
        """Sign s of the plan: +1 for d_goal >= 0, -1 for d_goal < 0."""
        return -1.0 if self.d_goal < 0 else 1.0

    @property
    def T34(self) -> float:
        """Duration T3 + T4 of the last finger acceleration segment (= T1) [s]."""
        return self.T3 + self.T4

    @property
    def duration(self) -> float:
        """Total duration T1 + T2 + T3 + T4 [s]."""
        return self.T1 + self.T2 + self.T3 + self.T4

    @property
    def phase_times(self) -> np.ndarray:
        """[T1, T2, T3, T4] [s]."""
        return np.array([self.T1, self.T2, self.T3, self.T4])

    @property
    def sliding_interval(self) -> tuple[float, float]:
        """Planned start and end of sliding, (T1, T1 + T2 + T3) [s]."""
        return self.T1, self.T1 + self.T2 + self.T3

    def schedule(self) -> AccelerationSchedule:
        """Finger accelerations (s a, -s a_f, s a) for (T1, T2, T3 + T4), Sec. 4.1.3."""
        s = self.direction
        return AccelerationSchedule(
            durations=(self.T1, self.T2, self.T34),
            accelerations=(s * self.a, -s * self.a_f, s * self.a),
        )

    def finger_acceleration(self, t) -> np.ndarray:
        """Planned finger acceleration q_f_ddot(t) [m/s^2] (zero outside the plan)."""
        return self.schedule().acceleration(t)

    def finger_motion(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Planned finger position and velocity (q_f(t), q_f_dot(t)) from rest at 0."""
        return self.schedule().finger_motion(t)


def one_dof_plan(a_f: float, a_o: float, a: float, d_goal: float) -> OneDofPlan:
    """Phase durations of the three-phase plan, Eqs. (4.1)-(4.5) with T4 = T1 - T3.

    Needs ``a_f > a_o > a > 0`` and finite ``d_goal`` [m]. ``d_goal < 0`` mirrors the
    plan (durations from |d_goal|, accelerations negated). ``d_goal == 0`` returns the
    zero-duration plan (all T = 0): nothing to slide is a valid request, which keeps the
    iterative loop of Sec. 4.1.4 total when the remaining error is exactly zero.
    T4 = T1 - T3 > 0 always holds under ``a_f > a_o > a > 0``.
    """
    a_f, a_o, a = _check_plan_accelerations(a_f, a_o, a)
    d_goal = _finite("d_goal", d_goal)
    d = abs(d_goal)
    t1 = (a_f / a) * math.sqrt(d * (a + a_o) / (2.0 * (a + a_f) * (a_f - a_o)))
    t2 = math.sqrt(2.0 * d * (a + a_o) / ((a + a_f) * (a_f - a_o)))
    t3 = math.sqrt(2.0 * d * (a_f - a_o) / ((a + a_f) * (a + a_o)))
    return OneDofPlan(a_f=a_f, a_o=a_o, a=a, d_goal=d_goal, T1=t1, T2=t2, T3=t3, T4=t1 - t3)


# --------------------------------------------------------------------------------------
# Theorem 1 and App. A
# --------------------------------------------------------------------------------------


def theorem1_a_bounds(a_o: float, epsilon: float) -> tuple[float, float]:
    """Open interval of admissible a: mu0 f_N (2 eps - 1) < a < mu0 f_N (1 - eps), Thm. 1.

    The lower end is raised to 0 because the plan also needs a > 0 (Sec. 4.1).
    """
    check_positive("a_o", a_o)
    epsilon = _finite("epsilon", epsilon)
    return max(0.0, a_o * (2.0 * epsilon - 1.0)), a_o * (1.0 - epsilon)


def theorem1_rho_min(a_o: float, epsilon: float, a: float) -> float:
    """Lower bound of the rate rho: mu0 f_N eps / (a + mu0 f_N (1 - eps)), Thm. 1."""
    check_positive("a_o", a_o)
    return a_o * _finite("epsilon", epsilon) / (_finite("a", a) + a_o * (1.0 - epsilon))


def theorem1_a_f_bound(a_o: float, epsilon: float, a: float, rho: float) -> float:
    """Lower bound on a_f as written in the statement of Theorem 1 (Sec. 4.1.4).

    a_f >= mu0 f_N [mu0 f_N (1 - eps) + a (eps/rho + 1)] / (a - mu0 f_N [eps (1 + 1/rho) - 1]).

    Finding: App. A writes this bound as
    mu0 f_N [mu0 f_N (eps - 1) rho - a (eps + rho)] / (mu0 f_N (eps rho - rho + eps) - a rho),
    which looks different but is the same expression with numerator and denominator
    multiplied by -rho (:func:`theorem1_a_f_bound_appendix`). Both give 1.7 a_o for the
    thesis example (eps = 0.2, a = 0.4 a_o, rho = 0.5). Both are exactly the condition
    d_3 <= rho d_goal of Eq. (A.2), the low-friction overshoot, which binds because
    d_2 < d_3; (A.4) then follows from d_2 / d_3 = (a + a_o - a_eps) / (a + a_o + a_eps).
    App. A's last paragraph attributes the bound to (A.4), i.e. d_2; a bound from
    d_2 <= rho d_goal alone would be only 1.467 a_o here and lets the overshoot shrink
    by only 2/3 per iteration instead of 0.5. The tests check all of this.
    """
    check_positive("a_o", a_o)
    epsilon, a, rho = _finite("epsilon", epsilon), _finite("a", a), _finite("rho", rho)
    check_positive("rho", rho)
    numerator = a_o * (a_o * (1.0 - epsilon) + a * (epsilon / rho + 1.0))
    denominator = a - a_o * (epsilon * (1.0 + 1.0 / rho) - 1.0)
    if denominator <= 0:
        raise ValueError(
            f"rho = {rho!r} breaks 'rho > rho_min = {theorem1_rho_min(a_o, epsilon, a):g}' "
            "(the a_f bound of Theorem 1 has no positive value there)"
        )
    return numerator / denominator


def theorem1_a_f_bound_appendix(a_o: float, epsilon: float, a: float, rho: float) -> float:
    """Lower bound on a_f in the form printed in App. A (equal to :func:`theorem1_a_f_bound`)."""
    check_positive("a_o", a_o)
    epsilon, a, rho = _finite("epsilon", epsilon), _finite("a", a), _finite("rho", rho)
    numerator = a_o * (a_o * (epsilon - 1.0) * rho - a * (epsilon + rho))
    denominator = a_o * (epsilon * rho - rho + epsilon) - a * rho
    if denominator >= 0:
        raise ValueError(
            f"rho = {rho!r} breaks 'rho > rho_min = {theorem1_rho_min(a_o, epsilon, a):g}' "
            "(the a_f bound of App. A has no positive value there)"
        )
    return numerator / denominator


@dataclasses.dataclass(frozen=True)
class Theorem1Conditions:
    """The admissible ranges of Theorem 1 for given mu0 f_N, eps, a and rho (Sec. 4.1.4)."""

    # Planned maximum object acceleration a_o = mu0 f_N [m/s^2].
    a_o: float
    # Relative friction uncertainty eps: mu in [mu0 (1 - eps), mu0 (1 + eps)] [-].
    epsilon: float
    # Chosen sticking-phase finger acceleration a [m/s^2].
    a: float
    # Chosen convergence rate rho [-].
    rho: float
    # Open interval (a_min, a_max) of admissible a [m/s^2].
    a_min: float
    a_max: float
    # Open interval (rho_min, rho_max = 1) of admissible rho for this a [-].
    rho_min: float
    rho_max: float
    # Smallest admissible maximum finger acceleration (a_f >= a_f_min) [m/s^2].
    a_f_min: float

    def check_a_f(self, a_f: float) -> None:
        """Raise ValueError unless a_f > a_o and a_f >= a_f_min."""
        a_f = _finite("a_f", a_f)
        _check_greater("a_f", a_f, "a_o", self.a_o)
        if a_f < self.a_f_min:
            raise ValueError(
                f"a_f = {a_f!r} breaks 'a_f >= a_f_min = {self.a_f_min:.6g}' "
                f"(Theorem 1 with eps = {self.epsilon:g}, a = {self.a:g}, rho = {self.rho:g})"
            )

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def theorem1_conditions(a_o: float, epsilon: float, a: float, rho: float) -> Theorem1Conditions:
    """Validate eps, a, rho against Theorem 1 and return the ranges and the a_f bound.

    Raises ValueError when eps is outside (0, 2/3), a outside (a_min, a_max) or rho
    outside (rho_min, 1).
    """
    check_positive("a_o", a_o)
    a_o = float(a_o)
    epsilon, a, rho = _finite("epsilon", epsilon), _finite("a", a), _finite("rho", rho)
    check_in_range("epsilon", epsilon, 0.0, 2.0 / 3.0, low_open=True, high_open=True)
    a_min, a_max = theorem1_a_bounds(a_o, epsilon)
    check_in_range("a", a, a_min, a_max, low_open=True, high_open=True)
    rho_min = theorem1_rho_min(a_o, epsilon, a)
    check_in_range("rho", rho, rho_min, 1.0, low_open=True, high_open=True)
    return Theorem1Conditions(
        a_o=a_o,
        epsilon=float(epsilon),
        a=float(a),
        rho=float(rho),
        a_min=a_min,
        a_max=a_max,
        rho_min=rho_min,
        rho_max=1.0,
        a_f_min=theorem1_a_f_bound(a_o, epsilon, a, rho),
    )


def check_theorem1(
    *, a_o: float, epsilon: float, a: float, rho: float, a_f: float
) -> Theorem1Conditions:
    """Raise ValueError unless (eps, a, rho, a_f) satisfy every condition of Theorem 1."""
    conditions = theorem1_conditions(a_o, epsilon, a, rho)
    conditions.check_a_f(a_f)
    return conditions


def worst_case_sliding_errors(
    *, a_f: float, a_o: float, a: float, epsilon: float, d_goal: float
) -> tuple[float, float]:
    """Worst-case undershoot d_2 and overshoot d_3 of the sliding distance, Eqs. (A.1)-(A.2).

    ``d_2`` is reached for mu = mu0 (1 + eps), ``d_3`` for mu = mu0 (1 - eps). Both are
    returned as magnitudes for |d_goal|. Needs eps in [0, 1) so that a + a_o - a_eps > 0.
    """
    a_f, a_o, a = _check_plan_accelerations(a_f, a_o, a)
    epsilon = _finite("epsilon", epsilon)
    check_in_range("epsilon", epsilon, 0.0, 1.0, high_open=True)
    d = abs(_finite("d_goal", d_goal))
    a_eps = a_o * float(epsilon)
    common = (a + a_f) * a_eps * d / (a_f - a_o)
    return common / (a + a_o + a_eps), common / (a + a_o - a_eps)


# --------------------------------------------------------------------------------------
# Exact stick/slip simulation
# --------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class MotionSegment:
    """A time interval with constant finger and relative accelerations (one contact mode)."""

    # Start and end time [s].
    t0: float
    t1: float
    # Contact mode: "stick", "slip+" (d_dot > 0) or "slip-" (d_dot < 0).
    mode: str
    # Finger position, velocity and (constant) acceleration at t0.
    q_f0: float
    v_f0: float
    finger_acceleration: float
    # Relative position, velocity and (constant) acceleration at t0.
    d0: float
    d_dot0: float
    d_ddot: float

    def state_at(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(q_f, v_f, d, d_dot) at times ``t`` in [t0, t1], by exact quadratic evaluation."""
        tau = np.asarray(t, dtype=float) - self.t0
        q_f = self.q_f0 + self.v_f0 * tau + 0.5 * self.finger_acceleration * tau**2
        v_f = self.v_f0 + self.finger_acceleration * tau
        d = self.d0 + self.d_dot0 * tau + 0.5 * self.d_ddot * tau**2
        d_dot = self.d_dot0 + self.d_ddot * tau
        return q_f, v_f, d, d_dot


@dataclasses.dataclass(frozen=True)
class SimulationEvent:
    """A schedule break or a contact-mode switch."""

    # Time of the event [s].
    time: float
    # "start", "break" (schedule break), "slip" (slip starts from sticking), "stick"
    # (d_dot reached 0 and the object sticks), "reverse" (d_dot reached 0 and slip
    # continues the other way), "schedule_end" or "end" (everything at rest relative).
    kind: str
    # Contact mode after the event.
    mode: str


@dataclasses.dataclass(frozen=True)
class OneDofSamples:
    """Dense samples of a simulated motion (all arrays have the shape of ``t``)."""

    t: np.ndarray
    q_f: np.ndarray  # finger position [m]
    v_f: np.ndarray  # finger velocity [m/s]
    a_f: np.ndarray  # finger acceleration [m/s^2]
    q_o: np.ndarray  # object position [m]
    v_o: np.ndarray  # object velocity [m/s]
    a_o: np.ndarray  # object acceleration [m/s^2]
    d: np.ndarray  # relative position q_o - q_f [m]
    d_dot: np.ndarray  # relative velocity [m/s]
    sliding: np.ndarray  # True where the object slides on the finger


@dataclasses.dataclass(frozen=True)
class OneDofSimulation:
    """Result of :func:`simulate_one_dof`: segments, events and the final state."""

    # True maximum object acceleration mu f_N used in the simulation [m/s^2].
    a_o_true: float
    segments: tuple[MotionSegment, ...]
    events: tuple[SimulationEvent, ...]
    # Time at which the simulation ended (schedule end, or later if it had to settle) [s].
    end_time: float
    # Final relative position and velocity and final finger position and velocity.
    final_d: float
    final_d_dot: float
    final_q_f: float
    final_v_f: float

    @property
    def event_times(self) -> np.ndarray:
        return np.array([e.time for e in self.events])

    @property
    def modes(self) -> tuple[str, ...]:
        """Contact mode of each segment, in order."""
        return tuple(s.mode for s in self.segments)

    @property
    def sliding_intervals(self) -> list[tuple[float, float]]:
        """Maximal time intervals during which the object slid [s]."""
        intervals: list[list[float]] = []
        for seg in self.segments:
            if seg.mode == STICK:
                continue
            if intervals and intervals[-1][1] == seg.t0:
                intervals[-1][1] = seg.t1
            else:
                intervals.append([seg.t0, seg.t1])
        return [(a, b) for a, b in intervals]

    def sample(self, t) -> OneDofSamples:
        """Exact states at times ``t`` within [0, end_time] (right-continuous at events)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if t.size and (np.min(t) < 0 or np.max(t) > self.end_time):
            raise ValueError(
                f"t in [{np.min(t):g}, {np.max(t):g}] breaks "
                f"'0 <= t <= end_time = {self.end_time:g}'"
            )
        starts = np.array([s.t0 for s in self.segments])
        index = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(starts) - 1)
        out = {k: np.empty_like(t) for k in ("q_f", "v_f", "a_f", "d", "d_dot", "d_ddot")}
        sliding = np.zeros(t.shape, dtype=bool)
        for i, seg in enumerate(self.segments):
            mask = index == i
            if not np.any(mask):
                continue
            q_f, v_f, d, d_dot = seg.state_at(t[mask])
            out["q_f"][mask], out["v_f"][mask] = q_f, v_f
            out["d"][mask], out["d_dot"][mask] = d, d_dot
            out["a_f"][mask] = seg.finger_acceleration
            out["d_ddot"][mask] = seg.d_ddot
            sliding[mask] = seg.mode != STICK
        return OneDofSamples(
            t=t,
            q_f=out["q_f"],
            v_f=out["v_f"],
            a_f=out["a_f"],
            q_o=out["q_f"] + out["d"],
            v_o=out["v_f"] + out["d_dot"],
            a_o=out["a_f"] + out["d_ddot"],
            d=out["d"],
            d_dot=out["d_dot"],
            sliding=sliding,
        )

    def dense(self, num: int = 400) -> OneDofSamples:
        """Samples on a uniform grid of ``num`` points plus every event time (for plots)."""
        if int(num) < 2:
            raise ValueError(f"num = {num!r} breaks 'num >= 2'")
        grid = np.linspace(0.0, self.end_time, int(num))
        return self.sample(np.unique(np.concatenate([grid, self.event_times])))


def _slip_mode(d_dot: float) -> str:
    return SLIP_POSITIVE if d_dot > 0 else SLIP_NEGATIVE


def simulate_one_dof(
    schedule: AccelerationSchedule,
    *,
    a_o_true: float,
    d0: float = 0.0,
    d_dot0: float = 0.0,
    v_f0: float = 0.0,
    settle: bool = True,
) -> OneDofSimulation:
    """Exact stick/slip motion of the 1-DOF system under a finger schedule (Sec. 4.1.1).

    Piecewise-analytic: between events all accelerations are constant, and events are
    the schedule breaks and the mode switches. Slip starts when sticking and
    ``|q_f_ddot| > a_o_true``; sliding ends when d_dot reaches 0, and the object sticks
    if ``|q_f_ddot| <= a_o_true`` there (else slips the other way). With ``settle`` the
    finger acceleration is zero after the schedule and, if the object still slides, the
    simulation runs on until it sticks, so ``final_d`` is where the object comes to rest.
    The finger starts at q_f = 0 with velocity ``v_f0``; ``d0``, ``d_dot0`` set the object.
    """
    if not isinstance(schedule, AccelerationSchedule):
        raise ValueError(f"schedule = {schedule!r} is not an AccelerationSchedule")
    check_positive("a_o_true", a_o_true)
    a_true = float(a_o_true)
    d, d_dot = _finite("d0", d0), _finite("d_dot0", d_dot0)
    q_f, v_f = 0.0, _finite("v_f0", v_f0)
    t = 0.0

    segments: list[MotionSegment] = []
    events: list[SimulationEvent] = []

    def mode_at_rest(u: float) -> str:
        """Mode once d_dot == 0 under finger acceleration u."""
        return STICK if abs(u) <= a_true else _slip_mode(_sign(u) * a_true - u)

    mode = _slip_mode(d_dot) if d_dot != 0.0 else STICK
    events.append(SimulationEvent(0.0, "start", mode))

    def advance(u: float, duration: float) -> None:
        """Integrate one schedule segment of constant finger acceleration u exactly."""
        nonlocal t, q_f, v_f, d, d_dot, mode
        remaining = duration
        while remaining > 0.0:
            if mode != STICK and d_dot == 0.0:
                # At relative rest (e.g. slip started in a segment too short to move, or
                # at a break) the mode is decided by the current finger acceleration.
                at_rest = mode_at_rest(u)
                if at_rest != mode:
                    mode = at_rest
                    events.append(
                        SimulationEvent(t, "stick" if at_rest == STICK else "reverse", at_rest)
                    )
            if mode == STICK:
                if abs(u) > a_true:  # slip starts at once
                    mode = mode_at_rest(u)
                    events.append(SimulationEvent(t, "slip", mode))
                    continue
                d_ddot, step, switch = 0.0, remaining, None
            else:
                # Friction opposes the sliding direction of the mode (d_dot may still be
                # exactly 0 at the instant slip starts).
                direction = 1.0 if mode == SLIP_POSITIVE else -1.0
                d_ddot = -direction * a_true - u
                step, switch = remaining, None
                if d_ddot * d_dot < 0.0:
                    t_zero = -d_dot / d_ddot
                    if t_zero <= remaining:
                        step, switch = t_zero, "zero"
            segments.append(MotionSegment(t, t + step, mode, q_f, v_f, u, d, d_dot, d_ddot))
            q_f += v_f * step + 0.5 * u * step * step
            v_f += u * step
            if switch == "zero":
                # Exact stop of the sliding: d = d0 - d_dot^2 / (2 d_ddot), d_dot = 0.
                d -= 0.5 * d_dot * d_dot / d_ddot
                d_dot = 0.0
                new_mode = mode_at_rest(u)
                events.append(
                    SimulationEvent(t + step, "stick" if new_mode == STICK else "reverse",
                                    new_mode)
                )
                mode = new_mode
            else:
                d += d_dot * step + 0.5 * d_ddot * step * step
                d_dot += d_ddot * step
            t += step
            remaining -= step

    for duration, u in zip(schedule.durations, schedule.accelerations):
        if duration == 0.0:
            continue
        if segments:
            events.append(SimulationEvent(t, "break", mode))
        advance(u, duration)
    events.append(SimulationEvent(t, "schedule_end", mode))
    if settle and mode != STICK:
        # Finger acceleration 0 after the schedule: sliding decelerates at a_o_true.
        advance(0.0, abs(d_dot) / a_true)
        if mode != STICK:  # rounding left a sub-ulp velocity; it is zero by construction
            d_dot, mode = 0.0, STICK
    if not segments:  # empty or all-zero schedule: one zero-length sticking segment
        segments.append(MotionSegment(0.0, 0.0, mode, q_f, v_f, 0.0, d, d_dot, 0.0))
    events.append(SimulationEvent(t, "end", mode))
    return OneDofSimulation(
        a_o_true=a_true,
        segments=tuple(segments),
        events=tuple(events),
        end_time=t,
        final_d=d,
        final_d_dot=d_dot,
        final_q_f=q_f,
        final_v_f=v_f,
    )


# --------------------------------------------------------------------------------------
# Iterative error reduction, Sec. 4.1.4 and Fig. 4.4
# --------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class ErrorReductionResult:
    """Errors of the iterated plan-and-execute loop of Sec. 4.1.4 (Fig. 4.4)."""

    # True maximum object acceleration used by the simulator [m/s^2].
    a_o_true: float
    # Goal of the whole regrasp [m].
    d_goal: float
    # Remaining error e_k = d_goal - (achieved so far) before iteration k, k = 0..K [m];
    # e_0 = d_goal and iteration k plans for (d_goal)_k = e_k (Eq. A.3).
    errors: np.ndarray
    # Relative displacement achieved by iteration k, k = 0..K-1 [m].
    achieved: np.ndarray
    plans: tuple[OneDofPlan, ...]

    @property
    def normalized_errors(self) -> np.ndarray:
        """e_k / d_goal (the quantity of Fig. 4.4)."""
        return self.errors / self.d_goal

    @property
    def ratios(self) -> np.ndarray:
        """|e_{k+1} / e_k| per iteration (nan where e_k = 0)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.abs(self.errors[1:] / self.errors[:-1])

    def to_dict(self) -> dict:
        return {
            "a_o_true": self.a_o_true,
            "d_goal": self.d_goal,
            "errors": self.errors.tolist(),
            "normalized_errors": self.normalized_errors.tolist(),
            "achieved": self.achieved.tolist(),
        }


def iterate_error_reduction(
    *, a_f: float, a_o: float, a: float, d_goal: float, a_o_true: float, iterations: int
) -> ErrorReductionResult:
    """Replan with (d_goal)_{k+1} = remaining error and re-execute, Eq. (A.3), Fig. 4.4.

    Each iteration plans with the estimate ``a_o`` and executes on the exact simulator
    with ``a_o_true``; the finger starts each iteration at rest with perfect sensing of
    the achieved displacement, as Theorem 1 assumes.
    """
    _check_plan_accelerations(a_f, a_o, a)
    d_goal = _finite("d_goal", d_goal)
    if d_goal == 0.0:
        raise ValueError("d_goal = 0.0 breaks 'd_goal != 0' (nothing to reduce)")
    check_positive("a_o_true", a_o_true)
    if int(iterations) != iterations or iterations < 1:
        raise ValueError(f"iterations = {iterations!r} breaks 'integer >= 1'")
    errors = [d_goal]
    achieved, plans = [], []
    for _ in range(int(iterations)):
        plan = one_dof_plan(a_f, a_o, a, errors[-1])
        sim = simulate_one_dof(plan.schedule(), a_o_true=a_o_true)
        plans.append(plan)
        achieved.append(sim.final_d)
        errors.append(errors[-1] - sim.final_d)
    return ErrorReductionResult(
        a_o_true=float(a_o_true),
        d_goal=d_goal,
        errors=np.array(errors),
        achieved=np.array(achieved),
        plans=tuple(plans),
    )


def worst_case_error_reduction(
    *, a_f: float, a_o: float, a: float, d_goal: float, epsilon: float, iterations: int
) -> tuple[ErrorReductionResult, ErrorReductionResult]:
    """Fig. 4.4: the loop with mu = mu0 (1 - eps) and with mu = mu0 (1 + eps)."""
    epsilon = _finite("epsilon", epsilon)
    check_in_range("epsilon", epsilon, 0.0, 1.0, low_open=True, high_open=True)
    return tuple(
        iterate_error_reduction(
            a_f=a_f, a_o=a_o, a=a, d_goal=d_goal, a_o_true=a_o * factor,
            iterations=iterations,
        )
        for factor in (1.0 - epsilon, 1.0 + epsilon)
    )
