"""Motion capture with transport delay (Sec. 3.2.1) and the CAF estimator (Sec. 3.3).

:class:`MotionCaptureSensor` is the Vision PC side: camera frames at 360 Hz carrying
the tracked poses of the object and the hand at their capture times, plus marker noise,
each stamped with the time it will arrive at the WAM PC after a random transport delay
(processing + network + a rare spike, :class:`DelayModel`).

:class:`CafEstimator` is the WAM PC's 500 Hz side (Fig. 3.3-3.4) and the network in
front of it: at each tick it takes the frames captured since the previous tick, holds
them until their arrival time, passes the ones that have arrived, in arrival order and
stamped with their *receive* time (the WAM PC cannot know the capture time, Sec. 3.2.1),
to one :class:`drake_slide.caf.ConstantAccelerationFilter` per body, and predicts the
pose at the tick time. A frame held up by a spike therefore reaches the filter after
newer ones, as on the real testbed. It also keeps the newest raw sample received.

Random draws are a pure function of (seed, frame index): the same seed gives the same
delays and noise however the simulation is stepped, copied or restarted.

Poses are 6-vectors [x, y, z, roll, pitch, yaw] [m, rad] (``drake_slide.caf``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.systems.primitives import ZeroOrderHold

from drake_slide.caf import ConstantAccelerationFilter
from hardware_sim.common.scenario import FilterConfig, VisionConfig

__all__ = [
    "CafEstimator",
    "DelayModel",
    "MocapFrame",
    "MotionCaptureSensor",
    "TrackedBody",
    "ESTIMATE_LAYOUT",
    "ESTIMATE_SIZE",
    "add_motion_capture",
    "expected_delay_moments",
    "pose6",
]

_BLOCK = 4096  # frames per block of random draws
_STREAM = 36  # stream id of the vision draws within the scenario seed
_FAULT_STREAM = 37  # stream id of the fault draws (outliers, dropout phase): a separate
# stream, so that turning faults on leaves every other draw unchanged


def pose6(X: RigidTransform) -> np.ndarray:
    """[x, y, z, roll, pitch, yaw] of a pose [m, rad] (Drake's RollPitchYaw convention)."""
    return np.array(_pose6_list(X))


def _pose6_list(X: RigidTransform) -> list:
    """:func:`pose6` as a list of floats, in plain ``math`` (the sensor's hot path).

    R = Rz(yaw) Ry(pitch) Rx(roll): pitch = asin(-R20), roll = atan2(R21, R22),
    yaw = atan2(R10, R00) away from pitch = +-pi/2 (the plate and pads stay level), where
    it falls back to Drake's RollPitchYaw.
    """
    matrix = X.GetAsMatrix34().tolist()
    (r00, r01, r02, x), (r10, r11, r12, y), (r20, r21, r22, z) = matrix
    if abs(r20) > 0.999999:
        return [x, y, z, *RollPitchYaw(X.rotation()).vector().tolist()]
    return [x, y, z, math.atan2(r21, r22), math.asin(-r20), math.atan2(r10, r00)]


class TrackedBody(NamedTuple):
    """A rigid body the cameras track: the pose of frame F fixed in body B."""

    # Name used for the station's ports, e.g. "object" or "hand".
    name: str
    # Index of B in the plant (``Body.index()``).
    body_index: int
    # Pose of the tracked frame F in B.
    X_BF: RigidTransform


class MocapFrame:
    """One camera frame: its capture and arrival times and the tracked poses (immutable).

    ``poses`` is an (n_bodies, 6) array or a list of n_bodies lists of 6 floats (the
    sensor's, which skips numpy on its hot path); either way :attr:`poses` is a read-only
    array and :attr:`rows` the same numbers as lists (read-only by convention).
    """

    __slots__ = ("index", "t_sample", "t_arrival", "rows", "_poses")

    def __init__(self, index: int, t_sample: float, t_arrival: float, poses):
        self.index = index
        self.t_sample = t_sample
        self.t_arrival = t_arrival
        if isinstance(poses, np.ndarray):
            poses.setflags(write=False)
            self._poses = poses
            self.rows = poses.tolist()
        else:
            self._poses = None
            self.rows = poses

    @property
    def poses(self) -> np.ndarray:
        """The tracked poses, (n_bodies, 6), read-only [m, rad]."""
        if self._poses is None:
            poses = np.array(self.rows, dtype=float)
            poses.setflags(write=False)
            self._poses = poses
        return self._poses

    def __deepcopy__(self, memo):
        return self  # immutable: the simulator's state copies can share it

    def __repr__(self) -> str:
        return (f"MocapFrame(index={self.index}, t_sample={self.t_sample:.6f}, "
                f"t_arrival={self.t_arrival:.6f})")


class DelayModel:
    """Per-frame transport delay and marker noise of the motion capture, Sec. 3.2.1.

    delay = max(0, N(processing)) + max(0, N(network)) + spike, where spike ~
    U(spike_delay_min, spike_delay_max) with probability ``spike_probability`` and 0
    otherwise. Negative normal draws are clipped to zero (see VisionConfig).
    """

    def __init__(self, config: VisionConfig, *, seed: int, n_bodies: int):
        self._c = config
        self._seed = int(seed)
        self._n_bodies = int(n_bodies)
        self._cache: dict[int, tuple] = {}

    def _block(self, block: int):
        cached = self._cache.get(block)
        if cached is not None:
            return cached
        c = self._c
        rng = np.random.default_rng(np.random.SeedSequence([self._seed, _STREAM, block]))
        processing = np.maximum(rng.normal(c.processing_delay_mean, c.processing_delay_std,
                                           _BLOCK), 0.0)
        network = np.maximum(rng.normal(c.network_delay_mean, c.network_delay_std, _BLOCK),
                             0.0)
        spiked = rng.random(_BLOCK) < c.spike_probability
        spike = np.where(spiked, rng.uniform(c.spike_delay_min, c.spike_delay_max, _BLOCK),
                         0.0)
        noise = np.concatenate(
            [rng.normal(0.0, 1.0, (_BLOCK, self._n_bodies, 3)) * c.position_noise_std,
             rng.normal(0.0, 1.0, (_BLOCK, self._n_bodies, 3)) * c.orientation_noise_std],
            axis=2)
        if len(self._cache) > 4:
            self._cache.clear()
        self._cache[block] = result = (processing + network + spike, spiked, noise)
        return result

    def delay(self, index: int) -> float:
        """Transport delay of frame ``index`` [s]."""
        delays, _, _ = self._block(index // _BLOCK)
        return float(delays[index % _BLOCK])

    def spiked(self, index: int) -> bool:
        """Whether frame ``index`` was held up by a spike."""
        _, spiked, _ = self._block(index // _BLOCK)
        return bool(spiked[index % _BLOCK])

    def noise(self, index: int) -> np.ndarray:
        """Pose noise of frame ``index``, (n_bodies, 6) [m, rad]."""
        _, _, noise = self._block(index // _BLOCK)
        return noise[index % _BLOCK]

    def _fault_block(self, block: int):
        key = ("fault", block)
        cached = self._cache.get(key)
        if cached is not None:
            return cached
        c = self._c
        rng = np.random.default_rng(np.random.SeedSequence([self._seed, _FAULT_STREAM, block]))
        hit = rng.random((_BLOCK, self._n_bodies)) < c.outlier_probability
        direction = rng.normal(0.0, 1.0, (_BLOCK, self._n_bodies, 3))
        direction /= np.maximum(np.linalg.norm(direction, axis=2, keepdims=True), 1e-12)
        jumps = np.where(hit[:, :, None], c.outlier_magnitude * direction, 0.0)
        if len(self._cache) > 8:
            self._cache.clear()
        self._cache[key] = result = (hit, jumps)
        return result

    def outlier(self, index: int) -> np.ndarray | None:
        """Position jumps of frame ``index`` per body, (n_bodies, 3) [m], or None (most
        frames: no outlier)."""
        if self._c.outlier_probability <= 0.0:
            return None
        hit, jumps = self._fault_block(index // _BLOCK)
        k = index % _BLOCK
        return jumps[k] if hit[k].any() else None

    def dropout_phase(self) -> float:
        """Start of the first dropout [s], uniform in [0, dropout_period) from the seed."""
        rng = np.random.default_rng(np.random.SeedSequence([self._seed, _FAULT_STREAM, 2**31]))
        return float(rng.uniform(0.0, self._c.dropout_period))


def expected_delay_moments(config: VisionConfig) -> tuple[float, float]:
    """Mean and standard deviation of :class:`DelayModel`'s delay [s] (closed form)."""

    def clipped_normal(mu, sigma):  # first two moments of max(0, N(mu, sigma^2))
        if sigma == 0:
            m = max(mu, 0.0)
            return m, m * m
        a = mu / sigma
        cdf = 0.5 * (1 + math.erf(a / math.sqrt(2)))
        pdf = math.exp(-0.5 * a * a) / math.sqrt(2 * math.pi)
        return mu * cdf + sigma * pdf, (mu * mu + sigma * sigma) * cdf + mu * sigma * pdf

    c = config
    m1, s1 = clipped_normal(c.processing_delay_mean, c.processing_delay_std)
    m2, s2 = clipped_normal(c.network_delay_mean, c.network_delay_std)
    p, lo, hi = c.spike_probability, c.spike_delay_min, c.spike_delay_max
    m3 = p * (lo + hi) / 2
    s3 = p * (lo * lo + lo * hi + hi * hi) / 3
    mean = m1 + m2 + m3
    second = s1 + s2 + s3 + 2 * (m1 * m2 + m1 * m3 + m2 * m3)
    return mean, math.sqrt(max(second - mean * mean, 0.0))


class MotionCaptureSensor(LeafSystem):
    """OptiTrack-like motion capture at ``config.rate`` with random transport delay.

    Frame k is captured at t_k = k / rate and carries the tracked poses of the plant's
    state at t_k (exactly: a discrete plant's state is constant between its steps), plus
    marker noise; it is stamped with its arrival time t_k + delay_k (:class:`DelayModel`)
    at the receiver, which holds it until then (:class:`CafEstimator`): the network.

    The system has no state and no events, so no Python runs at the 360 camera instants
    per second. Its output ``frames_captured`` (computed on demand) is the tuple of
    :class:`MocapFrame` captured in the window (t - window, t] at context time t, built
    from the plant state now (input ``plant_state``) and the states of the ``history``
    previous plant steps, held by a chain of ``ZeroOrderHold``s of the plant's period fed
    by it (inputs ``plant_state_hold_1`` ...; the same period keeps their updates exactly
    simultaneous with the plant's steps). With ``sampled_plant_outputs``
    (``MultibodyPlantConfig.use_sampled_output_ports``, the default) the plant steps
    before a hold samples it at the same instant, so the first hold repeats the current
    state and the chain needs one hold more (:attr:`holds`). A receiver that reads the
    output at periodic ticks ``window`` seconds apart, aligned with the plant's steps,
    sees every frame exactly once (it deduplicates by index).
    """

    def __init__(self, *, plant, bodies: list[TrackedBody], config: VisionConfig, seed: int,
                 window: float, sampled_plant_outputs: bool):
        super().__init__()
        config.validate("vision")
        time_step = plant.time_step()
        if not time_step > 0:
            raise ValueError(f"plant time_step = {time_step} breaks 'a discrete plant (> 0)'")
        self.bodies = list(bodies)
        self._config = config
        self._delays = DelayModel(config, seed=seed, n_bodies=len(self.bodies))
        self._rate = config.rate
        self._dt = time_step
        self.window = float(window)
        # Plant steps back that a frame in the window may need (0 = the current state).
        steps = window / time_step
        self.history = int(round(steps)) - 1 if abs(steps - round(steps)) < 1e-9 else \
            int(math.ceil(steps))
        self.history = max(self.history, 0)
        # Input index of the state of o >= 1 steps ago is o + shift.
        self._shift = 1 if sampled_plant_outputs else 0
        self.holds = self.history + self._shift if self.history else 0
        self._occlusions = [(iv.start, iv.end) for iv in config.occlusions]
        self._dropout = ((config.dropout_period, config.dropout_duration,
                          self._delays.dropout_phase())
                         if config.dropout_period > 0 and config.dropout_duration > 0 else None)
        self._plant = plant
        self._fk_context = plant.CreateDefaultContext()
        self._nq = plant.num_positions()
        self._body_refs = [plant.get_body(BodyIndex(b.body_index)) for b in self.bodies]
        # A free body tracked at its own frame reads its pose straight from q (quaternion
        # and position); the others need forward kinematics.
        self._free_starts = [
            body.floating_positions_start()
            if body.is_floating_base_body() and tracked.X_BF.IsExactlyIdentity() else None
            for body, tracked in zip(self._body_refs, self.bodies)
        ]
        self._tracks = [(body, tracked.X_BF, start) for body, tracked, start in
                        zip(self._body_refs, self.bodies, self._free_starts)]
        n = plant.num_multibody_states()
        self.state_inputs = [self.DeclareVectorInputPort("plant_state", n)]
        for d in range(1, self.holds + 1):
            self.state_inputs.append(self.DeclareVectorInputPort(f"plant_state_hold_{d}", n))
        self.frames_output = self.DeclareAbstractOutputPort(
            "frames_captured", lambda: AbstractValue.Make(()), self._calc_frames,
            prerequisites_of_calc={self.all_input_ports_ticket(), self.time_ticket()})

    @property
    def delay_model(self) -> DelayModel:
        return self._delays

    def _occluded(self, t: float) -> bool:
        return any(start <= t <= end for start, end in self._occlusions)

    def _dropped(self, t: float) -> bool:
        """Whether a frame at ``t`` falls in a periodic dropout (VisionConfig)."""
        period, duration, phase = self._dropout
        return (t - phase) % period < duration and t >= phase

    def _calc_frames(self, context, output) -> None:
        t = context.get_time()
        rate = self._rate
        newest = int(math.floor(t * rate + 1e-9))
        oldest = int(math.floor((t - self.window) * rate + 1e-9)) + 1
        step_now = math.ceil(t / self._dt - 1e-9)
        frames = []
        for index in range(max(oldest, 0), newest + 1):
            t_k = index / rate
            if self._occlusions and self._occluded(t_k):
                continue
            if self._dropout is not None and self._dropped(t_k):
                continue
            offset = step_now - math.ceil(t_k / self._dt - 1e-9)
            if not 0 <= offset <= self.history:
                raise RuntimeError(
                    f"camera frame {index} at t = {t_k:.6f} s needs the plant state from "
                    f"{offset} steps ago; the sensor holds {self.history}"
                )
            x = self.state_inputs[offset + self._shift if offset else 0].Eval(context)
            frames.append(self._frame(index, t_k, x))
        output.set_value(tuple(frames))

    def _frame(self, index: int, t_k: float, x: np.ndarray) -> MocapFrame:
        """Frame ``index`` captured at ``t_k`` from the plant state ``x`` valid then.

        Plain Python floats on this path (one frame per tick; numpy calls cost more
        than the 12 additions they would do).
        """
        rows = []
        context = None
        for (body, X_BF, start), noise in zip(self._tracks,
                                              self._delays.noise(index).tolist()):
            if start is not None:
                pose = _free_body_pose6(x[start:start + 7].tolist())
            else:
                if context is None:
                    context = self._fk_context
                    self._plant.SetPositions(context, x[: self._nq])
                pose = _pose6_list(self._plant.EvalBodyPoseInWorld(context, body) @ X_BF)
            rows.append([p + n for p, n in zip(pose, noise)])
        jumps = self._delays.outlier(index)
        if jumps is not None:
            for row, jump in zip(rows, jumps.tolist()):
                row[0] += jump[0]
                row[1] += jump[1]
                row[2] += jump[2]
        return MocapFrame(index, t_k, t_k + self._delays.delay(index), rows)


def _free_body_pose6(q7: list) -> list:
    """[x, y, z, roll, pitch, yaw] of a free body from its q = [qw, qx, qy, qz, x, y, z]."""
    w, a, b, c, x, y, z = q7
    norm = w * w + a * a + b * b + c * c  # Drake keeps it ~1; normalise the formulas
    r20 = 2.0 * (a * c - w * b) / norm
    if abs(r20) > 0.999999:
        rpy = RollPitchYaw(Quaternion(np.array([w, a, b, c]) / math.sqrt(norm))).vector()
        return [x, y, z, *rpy.tolist()]
    roll = math.atan2(2.0 * (b * c + w * a), norm - 2.0 * (a * a + b * b))
    yaw = math.atan2(2.0 * (a * b + w * c), norm - 2.0 * (b * b + c * c))
    return [x, y, z, roll, math.asin(-r20), yaw]


# Layout of an estimator's per-body state vector.
ESTIMATE_LAYOUT = {
    "t_query": 0,  # tick time of the estimate [s]
    "pose": slice(1, 7),  # CAF prediction at t_query [m, rad] (NaN before any sample)
    "stale": 7,  # 1 when no sample for max_age, fewer than 3 samples or a non-finite
    # prediction, else 0
    "age": 8,  # t_query - receive time of the newest sample [s] (inf before any)
    "samples": 9,  # samples in the filter [-]
    "raw_t_arrival": 10,  # receive time of the newest received raw sample [s]
    "raw_t_sample": 11,  # its capture time [s] (simulation-only knowledge)
    "raw_pose": slice(12, 18),  # its pose [m, rad]
    "raw_index": 18,  # its frame number (NatNet sends it; with the frame rate it gives the
    # capture time up to the camera-to-host clock offset) [-]
}
ESTIMATE_SIZE = 19  # length of one body's estimate vector


def _arrival(frame: MocapFrame) -> float:
    return frame.t_arrival


class _FilterBank:
    """Per-body filters and the frames still in flight (the estimator's abstract state).

    Immutable by convention: the simulator copies abstract states at every event, so
    copies share this object, and :meth:`CafEstimator._tick` replaces it with a new bank
    holding fresh copies of the filters (``ConstantAccelerationFilter.copy``) instead of
    mutating it, and only when something changed.
    """

    __slots__ = ("filters", "last_index", "in_flight", "rejected_run", "rejected")

    def __init__(self, filters, last_index: int, in_flight: tuple,
                 rejected_run: tuple | None = None, rejected: tuple | None = None):
        self.filters = tuple(filters)
        # Index of the newest frame taken from the sensor, and the frames still in flight.
        self.last_index = last_index
        self.in_flight = in_flight
        # Per filter: samples rejected as outliers in a row, and in total.
        zeros = (0,) * len(self.filters)
        self.rejected_run = zeros if rejected_run is None else tuple(rejected_run)
        self.rejected = zeros if rejected is None else tuple(rejected)

    def __deepcopy__(self, memo):
        return self


class CafEstimator(LeafSystem):
    """The 500 Hz constant-acceleration-filter estimate of each tracked body, Sec. 3.3.

    Input ``frames`` (``frames_captured`` of :class:`MotionCaptureSensor`, read every
    tick; frames wait in the estimator's state until their arrival time). For each body
    name ``b`` the outputs ``b.estimate`` (the state vector, see :data:`ESTIMATE_LAYOUT`),
    ``b.pose_estimated`` (6), ``b.pose_measured`` (6, the newest raw sample received)
    and ``b.stale`` (1).
    """

    def __init__(self, *, body_names: list[str], config: FilterConfig,
                 estimated: list[str] | None = None):
        """``body_names``: the sensor's tracked bodies, in its order; ``estimated``: the
        ones to filter (default all)."""
        super().__init__()
        config.validate("filter")
        estimated = list(body_names) if estimated is None else list(estimated)
        unknown = [name for name in estimated if name not in body_names]
        if unknown:
            raise ValueError(f"estimated = {unknown} are not tracked; valid names are: "
                             f"{list(body_names)}")
        self.body_names = estimated
        self._columns = [list(body_names).index(name) for name in estimated]
        self._config = config
        self.frames_input = self.DeclareAbstractInputPort("frames", AbstractValue.Make(()))
        filters = [self._new_filter() for _ in self.body_names]
        self._bank_index = self.DeclareAbstractState(
            AbstractValue.Make(_FilterBank(filters, -1, ())))
        initial = np.full(ESTIMATE_SIZE, np.nan)
        initial[ESTIMATE_LAYOUT["stale"]] = 1.0
        initial[ESTIMATE_LAYOUT["age"]] = math.inf
        initial[ESTIMATE_LAYOUT["samples"]] = 0.0
        self._groups = [self.DeclareDiscreteState(BasicVector(initial.copy()))
                        for _ in self.body_names]
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.period, 0.0, self._tick)
        for name, group in zip(self.body_names, self._groups):
            self.DeclareStateOutputPort(f"{name}.estimate", group)
            self._declare_slice(f"{name}.pose_estimated", group, ESTIMATE_LAYOUT["pose"])
            self._declare_slice(f"{name}.pose_measured", group, ESTIMATE_LAYOUT["raw_pose"])
            stale = ESTIMATE_LAYOUT["stale"]
            self._declare_slice(f"{name}.stale", group, slice(stale, stale + 1))

    def _declare_slice(self, name: str, group: int, index: slice) -> None:
        size = index.stop - index.start
        self.DeclareVectorOutputPort(
            name, size,
            lambda context, out: out.SetFromVector(
                context.get_discrete_state(group).value()[index]),
            prerequisites_of_calc={self.xd_ticket()})

    def _new_filter(self) -> ConstantAccelerationFilter:
        c = self._config
        return ConstantAccelerationFilter(n=c.n, m=c.m, max_age=c.max_age)

    def rejected_samples(self, context) -> dict:
        """Samples rejected as outliers so far, per estimated body (``filter.outlier_gate``)."""
        bank = context.get_abstract_state(self._bank_index).get_value()
        return dict(zip(self.body_names, bank.rejected))

    def _tick(self, context, state) -> None:
        # ``state`` starts as a copy of the context's state (Drake's contract for
        # unrestricted updates), so only what changes is written.
        t = context.get_time()
        bank = context.get_abstract_state(self._bank_index).get_value()
        last_index = bank.last_index
        in_flight = bank.in_flight
        frames = self.frames_input.Eval(context)
        if frames and frames[-1].index > last_index:  # frames come in index order
            captured = tuple(f for f in frames if f.index > last_index)
            last_index = captured[-1].index
            in_flight += captured
        new = [f for f in in_flight if f.t_arrival <= t]
        if new:
            new.sort(key=_arrival)  # arrival order (stable, like sorted())
            in_flight = tuple(f for f in in_flight if f.t_arrival > t)
            filters = [f.copy() for f in bank.filters]
        else:
            filters = bank.filters
        run, rejected = list(bank.rejected_run), list(bank.rejected)
        gate = self._config.outlier_gate
        for j, (i, filt) in enumerate(zip(self._columns, filters)):
            for frame in new:
                row = frame.rows[i]
                if gate > 0 and len(filt) >= 3:
                    predicted, _ = filt.predict_values(frame.t_arrival)
                    if math.dist(predicted[:3], row[:3]) > gate:
                        if run[j] < self._config.outlier_max_rejections:
                            run[j] += 1
                            rejected[j] += 1
                            continue
                        # Too many in a row: the body really moved; restart the filter
                        # from this sample (the older ones no longer describe it).
                        filt = filters[j] = self._new_filter()
                run[j] = 0
                filt.add_values(frame.t_arrival, row)
        if new or last_index != bank.last_index:
            state.get_mutable_abstract_state(self._bank_index).set_value(
                _FilterBank(filters, last_index, in_flight, run, rejected))
        for i, filt, group in zip(self._columns, filters, self._groups):
            vector = state.get_mutable_discrete_state(group)
            if new:
                newest = new[-1]
                raw = [newest.t_arrival, newest.t_sample, *newest.rows[i], float(newest.index)]
            else:
                raw = None  # unchanged: the newest raw sample stays in the state
            count = len(filt)
            if count >= 3:
                pose, age = filt.predict_values(t)
                # Stale: no sample for max_age, or a non-finite prediction.
                stale = age > filt.max_age or not math.isfinite(sum(pose))
                head = [t, *pose, float(stale), age, count]
            else:
                age = t - filt.newest_time if count else math.inf
                if raw is None:
                    raw = vector.value()[10:ESTIMATE_SIZE].tolist()
                head = [t, *raw[2:8], 1.0, age, count]
            if raw is None:
                vector.get_mutable_value()[:10] = head
            else:
                vector.SetFromVector(head + raw)


def add_motion_capture(builder, plant, bodies, scenario) -> MotionCaptureSensor:
    """Add the motion-capture sensor "motion_capture" tracking ``bodies`` and wire the
    plant state to it: directly, and through the chain of one-step zero-order holds
    that gives it the states of the previous plant steps (``sensor.holds``). Reads
    ``scenario.vision``, ``random_seed``, ``filter.period`` and ``plant_config``."""
    sensor = builder.AddNamedSystem("motion_capture", MotionCaptureSensor(
        plant=plant, bodies=bodies, config=scenario.vision, seed=scenario.random_seed,
        window=scenario.filter.period,
        sampled_plant_outputs=scenario.plant_config.use_sampled_output_ports))
    previous = plant.get_state_output_port()
    builder.Connect(previous, sensor.state_inputs[0])
    for d in range(1, sensor.holds + 1):
        hold = builder.AddNamedSystem(f"plant_state_hold_{d}", ZeroOrderHold(
            scenario.plant_config.time_step, plant.num_multibody_states()))
        builder.Connect(previous, hold.get_input_port())
        builder.Connect(hold.get_output_port(), sensor.state_inputs[d])
        previous = hold.get_output_port()
    return sensor
