"""Motion capture with transport delay (Sec. 3.2.1) and the CAF estimator (Sec. 3.3).

:class:`MotionCaptureSensor` samples the poses of tracked bodies at the camera rate
(360 Hz), adds marker noise, and gives every frame a random transport delay (processing
+ network + a rare spike, :class:`DelayModel`). Frames live in the sensor's abstract
state as ``(t_arrival, t_sample, ...)`` records; its ``frames`` output is computed on
demand and returns the frames that have *arrived* by the context time, in arrival order.
This models variable delay exactly, including out-of-order arrival after a spike
(Drake has no variable-delay system; see shared/notes/drake-notes.md).

:class:`CafEstimator` is the WAM PC's 500 Hz side (Fig. 3.3-3.4): at each tick it takes
the frames that arrived since the previous tick, stamps them with their *receive* time
(the WAM PC cannot know the capture time, Sec. 3.2.1), adds them to one
:class:`drake_slide.caf.ConstantAccelerationFilter` per body, and predicts the pose at
the tick time. It also keeps the newest raw sample it received, for comparison.

Random draws are a pure function of (seed, frame index): the same seed gives the same
delays and noise however the simulation is stepped, copied or restarted.

Poses are 6-vectors [x, y, z, roll, pitch, yaw] [m, rad] (``drake_slide.caf``).
"""

from __future__ import annotations

import bisect
import copy
import math
from typing import NamedTuple

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_slide.caf import ConstantAccelerationFilter
from hardware_sim.scenario import FilterConfig, VisionConfig

__all__ = [
    "CafEstimator",
    "DelayModel",
    "MocapFrame",
    "MotionCaptureSensor",
    "TrackedBody",
    "ESTIMATE_LAYOUT",
    "expected_delay_moments",
    "pose6",
]

_BLOCK = 4096  # frames per block of random draws
_STREAM = 36  # stream id of the vision draws within the scenario seed


def pose6(X: RigidTransform) -> np.ndarray:
    """[x, y, z, roll, pitch, yaw] of a pose [m, rad]."""
    return np.concatenate([X.translation(), RollPitchYaw(X.rotation()).vector()])


class TrackedBody(NamedTuple):
    """A rigid body the cameras track: the pose of frame F fixed in body B."""

    # Name used for the station's ports, e.g. "object" or "hand".
    name: str
    # Index of B in the plant (``Body.index()``).
    body_index: int
    # Pose of the tracked frame F in B.
    X_BF: RigidTransform


class MocapFrame:
    """One camera frame: its capture and arrival times and the tracked poses (immutable)."""

    __slots__ = ("index", "t_sample", "t_arrival", "poses")

    def __init__(self, index: int, t_sample: float, t_arrival: float, poses: np.ndarray):
        self.index = index
        self.t_sample = t_sample
        self.t_arrival = t_arrival
        self.poses = poses  # (n_bodies, 6), read-only
        poses.setflags(write=False)

    def __deepcopy__(self, memo):
        return self  # immutable: the simulator's state copies can share it

    def __repr__(self) -> str:
        return (f"MocapFrame(index={self.index}, t_sample={self.t_sample:.6f}, "
                f"t_arrival={self.t_arrival:.6f})")


class _Frames:
    """The sensor's abstract state: frames in flight or recently arrived, sorted by
    arrival time, and the index of the newest frame captured (immutable)."""

    __slots__ = ("frames", "arrivals", "last_index")

    def __init__(self, frames: tuple, last_index: int):
        self.frames = tuple(sorted(frames, key=lambda f: f.t_arrival))
        self.arrivals = [f.t_arrival for f in self.frames]
        self.last_index = last_index

    def __deepcopy__(self, memo):
        return self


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
    marker noise; it arrives at t_k + delay_k (:class:`DelayModel`).

    Implementation: the system does not need an event at every camera time. Its inputs
    are the plant state now (``plant_state``) and the outputs of a chain of one-step
    ``ZeroOrderHold``s fed by it (``plant_state_hold_1`` ...), which hold the states of
    the ``history`` previous plant steps, enough to cover one ``update_period``. With
    ``sampled_plant_outputs`` (``MultibodyPlantConfig.use_sampled_output_ports``, the
    default) the plant's step is applied before a hold samples it at the same instant, so
    the first hold repeats the current state and the chain has one hold more. Every
    ``update_period`` (the control loop's) it
    stores the frames captured since its last update, and its ``frames`` output, computed
    on demand, returns the stored frames that have arrived by the context time together
    with any captured since the last update. So each camera frame is exact, and the
    Python work runs at the control ticks rather than at 360 extra instants per second.

    Output ``frames``: a tuple of :class:`MocapFrame` that have arrived by the context
    time (newest arrival last), over the last ``keep`` seconds.
    """

    def __init__(self, *, plant, bodies: list[TrackedBody], config: VisionConfig, seed: int,
                 update_period: float, sampled_plant_outputs: bool, keep: float = 0.1):
        super().__init__()
        config.validate("vision")
        time_step = plant.time_step()
        if not time_step > 0:
            raise ValueError(f"plant time_step = {time_step} breaks 'a discrete plant (> 0)'")
        if config.period <= update_period:
            raise ValueError(
                f"vision.rate = {config.rate} Hz breaks 'rate < 1 / update_period = "
                f"{1 / update_period:g} Hz' (at most one camera frame per update)"
            )
        self.bodies = list(bodies)
        self._config = config
        self._delays = DelayModel(config, seed=seed, n_bodies=len(self.bodies))
        self._keep = float(keep)
        self._rate = config.rate
        self._dt = time_step
        self.history = int(math.ceil(update_period / time_step - 1e-9))
        # Index of the hold that carries the state of o steps ago is o + shift (o >= 1).
        self._shift = 1 if sampled_plant_outputs else 0
        self.holds = self.history + self._shift
        self._occlusions = [(iv.start, iv.end) for iv in config.occlusions]
        self._plant = plant
        self._fk_context = plant.CreateDefaultContext()
        self._nq = plant.num_positions()
        self._body_refs = [plant.get_body(BodyIndex(b.body_index)) for b in self.bodies]
        self._frame_cache: dict[int, tuple[np.ndarray, MocapFrame]] = {}
        n = plant.num_multibody_states()
        self.state_inputs = [self.DeclareVectorInputPort("plant_state", n)]
        for d in range(1, self.holds + 1):
            self.state_inputs.append(self.DeclareVectorInputPort(f"plant_state_hold_{d}", n))
        self._frames_index = self.DeclareAbstractState(AbstractValue.Make(_Frames((), -1)))
        self.DeclarePeriodicUnrestrictedUpdateEvent(update_period, 0.0, self._update)
        self.frames_output = self.DeclareAbstractOutputPort(
            "frames", lambda: AbstractValue.Make(()), self._calc_frames,
            prerequisites_of_calc={self.all_input_ports_ticket(),
                                   self.abstract_state_ticket(self._frames_index),
                                   self.time_ticket()})

    @property
    def delay_model(self) -> DelayModel:
        return self._delays

    def _occluded(self, t: float) -> bool:
        return any(start <= t <= end for start, end in self._occlusions)

    def _captured(self, context, after_index: int) -> list[MocapFrame]:
        """Frames with index > after_index captured by the context time (not stored)."""
        t = context.get_time()
        newest = int(math.floor(t * self._rate + 1e-9))
        frames = []
        step_now = math.ceil(t / self._dt - 1e-9)
        for index in range(after_index + 1, newest + 1):
            t_k = index / self._rate
            if self._occluded(t_k):
                continue
            offset = step_now - math.ceil(t_k / self._dt - 1e-9)
            if not 0 <= offset <= self.history:
                raise RuntimeError(
                    f"camera frame {index} at t = {t_k:.6f} s needs the plant state from "
                    f"{offset} steps ago; the sensor keeps {self.history} (updates missed?)"
                )
            x = self.state_inputs[offset + self._shift if offset else 0].Eval(context)
            frames.append(self._frame(index, t_k, x))
        return frames

    def _frame(self, index: int, t_k: float, x: np.ndarray) -> MocapFrame:
        cached = self._frame_cache.get(index)
        q = x[: self._nq]
        if cached is not None and np.array_equal(cached[0], q):
            return cached[1]
        plant, context = self._plant, self._fk_context
        plant.SetPositions(context, q)
        poses = np.array([
            pose6(plant.EvalBodyPoseInWorld(context, body) @ tracked.X_BF)
            for body, tracked in zip(self._body_refs, self.bodies)
        ])
        poses += self._delays.noise(index)
        frame = MocapFrame(index, t_k, t_k + self._delays.delay(index), poses)
        if len(self._frame_cache) > 8:
            self._frame_cache.clear()
        self._frame_cache[index] = (q.copy(), frame)
        return frame

    def _update(self, context, state) -> None:
        t = context.get_time()
        buffer = context.get_abstract_state(self._frames_index).get_value()
        captured = self._captured(context, buffer.last_index)
        kept = [f for f in buffer.frames if f.t_arrival > t - self._keep]
        last = captured[-1].index if captured else max(
            buffer.last_index, int(math.floor(t * self._rate + 1e-9)))
        state.get_mutable_abstract_state(self._frames_index).set_value(
            _Frames(tuple(kept + captured), last))

    def _calc_frames(self, context, output) -> None:
        t = context.get_time()
        buffer = context.get_abstract_state(self._frames_index).get_value()
        arrived = buffer.frames[:bisect.bisect_right(buffer.arrivals, t)]
        fresh = [f for f in self._captured(context, buffer.last_index) if f.t_arrival <= t]
        if fresh:
            arrived = tuple(sorted(arrived + tuple(fresh), key=lambda f: f.t_arrival))
        output.set_value(arrived)


# Layout of an estimator's per-body state vector.
ESTIMATE_LAYOUT = {
    "t_query": 0,  # tick time of the estimate [s]
    "pose": slice(1, 7),  # CAF prediction at t_query [m, rad] (NaN before any sample)
    "stale": 7,  # 1 when no sample for max_age (or fewer than 3 samples), else 0
    "age": 8,  # t_query - receive time of the newest sample [s] (inf before any)
    "samples": 9,  # samples in the filter [-]
    "raw_t_arrival": 10,  # receive time of the newest received raw sample [s]
    "raw_t_sample": 11,  # its capture time [s] (simulation-only knowledge)
    "raw_pose": slice(12, 18),  # its pose [m, rad]
}
_ESTIMATE_SIZE = 18


class _FilterBank:
    """Per-body filters and the time of the last tick (the estimator's abstract state).

    Immutable by convention: the simulator copies abstract states at every event, so
    copies share this object, and :meth:`CafEstimator._tick` replaces it with a new bank
    holding fresh copies of the filters instead of mutating it.
    """

    __slots__ = ("filters", "last_tick")

    def __init__(self, filters, last_tick: float):
        self.filters = tuple(filters)
        self.last_tick = last_tick

    def __deepcopy__(self, memo):
        return self


class CafEstimator(LeafSystem):
    """The 500 Hz constant-acceleration-filter estimate of each tracked body, Sec. 3.3.

    Input ``frames`` (from :class:`MotionCaptureSensor`). For each body name ``b`` the
    outputs ``b.estimate`` (the state vector, see :data:`ESTIMATE_LAYOUT`),
    ``b.pose_estimated`` (6), ``b.pose_measured`` (6, the newest raw sample received)
    and ``b.stale`` (1).
    """

    def __init__(self, *, body_names: list[str], config: FilterConfig):
        super().__init__()
        config.validate("filter")
        self.body_names = list(body_names)
        self._config = config
        self.frames_input = self.DeclareAbstractInputPort("frames", AbstractValue.Make(()))
        filters = [ConstantAccelerationFilter(n=config.n, m=config.m, max_age=config.max_age)
                   for _ in self.body_names]
        self._bank_index = self.DeclareAbstractState(
            AbstractValue.Make(_FilterBank(filters, -math.inf)))
        initial = np.full(_ESTIMATE_SIZE, np.nan)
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

    def _tick(self, context, state) -> None:
        t = context.get_time()
        bank = context.get_abstract_state(self._bank_index).get_value()
        frames = self.frames_input.Eval(context)
        new = [f for f in frames if bank.last_tick < f.t_arrival <= t]
        filters = [copy.deepcopy(f) for f in bank.filters] if new else list(bank.filters)
        state.get_mutable_abstract_state(self._bank_index).set_value(_FilterBank(filters, t))
        for i, (filt, group) in enumerate(zip(filters, self._groups)):
            vector = state.get_mutable_discrete_state(group)
            values = vector.value().copy()
            for frame in new:
                filt.add(frame.t_arrival, frame.poses[i])
            if new:
                newest = new[-1]
                values[ESTIMATE_LAYOUT["raw_t_arrival"]] = newest.t_arrival
                values[ESTIMATE_LAYOUT["raw_t_sample"]] = newest.t_sample
                values[ESTIMATE_LAYOUT["raw_pose"]] = newest.poses[i]
            values[ESTIMATE_LAYOUT["t_query"]] = t
            values[ESTIMATE_LAYOUT["samples"]] = len(filt)
            if len(filt) >= 3:
                prediction = filt.predict(t)
                values[ESTIMATE_LAYOUT["pose"]] = prediction.pose
                values[ESTIMATE_LAYOUT["stale"]] = float(prediction.stale)
                values[ESTIMATE_LAYOUT["age"]] = prediction.age
            else:
                values[ESTIMATE_LAYOUT["pose"]] = values[ESTIMATE_LAYOUT["raw_pose"]]
                values[ESTIMATE_LAYOUT["stale"]] = 1.0
                values[ESTIMATE_LAYOUT["age"]] = (
                    t - filt.newest_time if len(filt) else math.inf)
            vector.SetFromVector(values)
