"""A CoM keyframe path: the time-dependent reference the paper's §VI asks for, its geometry.

Hamze et al. 2022 design the balance-force controller around a fixed equilibrium x*
(§IV.A) and note that "more dynamic cases require an adaptation through a linearization
around a time-dependent reference trajectory, using the same architecture" (§VI). This
module is the first piece of that reference: where the CoM should be. Keyframes
(time-stamped CoM targets, optionally named so a scenario can refer to them) are joined
by straight segments travelled with a smooth time law s(τ), τ = (t − t_k)/(t_{k+1} − t_k):

    p(t) = p_k + s(τ) (p_{k+1} − p_k),  ṗ = s'(τ)/T Δ,  p̈ = s''(τ)/T² Δ,  p⃛ = s'''(τ)/T³ Δ.

Two time laws (``PROFILES``):

* ``minimum_jerk``: s = 10τ³ − 15τ⁴ + 6τ⁵, the quintic of least ∫ p⃛² with zero velocity
  and acceleration at both keyframes (Flash and Hogan 1985). p is C² across keyframes;
  the jerk jumps there (s'''(0) = s'''(1) = 60).
* ``minimum_snap``: s = 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷, zero velocity, acceleration and jerk
  at both keyframes: p is C³. The reference's contact accelerations u* (eq. 7) involve the
  jerk (``bfc.motion.reference``), so this law makes u* continuous at the keyframes.

Outside [t_0, t_N] the path holds its first / last keyframe (zero derivatives). Pure numpy.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import polynomial as npoly

__all__ = ["PROFILES", "CoMKeyframe", "CoMMove", "PathSample", "CoMKeyframePath", "point_toward"]

# Coefficients (increasing powers) of s(τ) on [0, 1], s(0) = 0, s(1) = 1.
_PROFILE_COEFFICIENTS = {
    "minimum_jerk": np.array([0.0, 0.0, 0.0, 10.0, -15.0, 6.0]),
    "minimum_snap": np.array([0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0]),
}
PROFILES = tuple(_PROFILE_COEFFICIENTS)


def _finite_vector(what: str, value, size: int = 3) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    if v.shape != (size,):
        raise ValueError(f"{what} must be a {size}-vector, got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{what} must be finite, got {v.tolist()}")
    return v.copy()


def _finite_scalar(what: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what} must be a number, got {value!r}") from exc
    if not math.isfinite(v):
        raise ValueError(f"{what} must be finite, got {v}")
    return v


@dataclass(frozen=True)
class CoMKeyframe:
    """A CoM target `position` (world, m) to be reached at `time` (s), at rest."""

    time: float
    position: np.ndarray
    name: str = ""

    def __post_init__(self):
        label = f"keyframe {self.name!r}" if self.name else "keyframe"
        object.__setattr__(self, "time", _finite_scalar(f"{label}: time", self.time))
        object.__setattr__(self, "position", _finite_vector(f"{label}: position", self.position))


@dataclass(frozen=True)
class CoMMove:
    """Move to `target` in `duration` s, then hold it for `hold` s (``CoMKeyframePath.from_moves``)."""

    target: np.ndarray
    duration: float
    hold: float = 0.0
    name: str = ""


@dataclass(frozen=True)
class PathSample:
    """p, ṗ, p̈, p⃛ at `time`; `segment` = index k of the segment [t_k, t_{k+1}] (−1 before
    the path, N − 1 after it) and `fraction` = s(τ) ∈ [0, 1], the share of Δ travelled."""

    time: float
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    segment: int
    fraction: float


class CoMKeyframePath:
    """Keyframes joined by `profile` segments (``PROFILES``); see the module docstring."""

    def __init__(self, keyframes: Sequence[CoMKeyframe], profile: str = "minimum_jerk"):
        if profile not in _PROFILE_COEFFICIENTS:
            raise ValueError(f"unknown path profile {profile!r}; choose one of {PROFILES}")
        keyframes = tuple(keyframes)
        if len(keyframes) < 2:
            raise ValueError(f"a path needs at least 2 keyframes (start and end), got {len(keyframes)}")
        for i, kf in enumerate(keyframes):
            if not isinstance(kf, CoMKeyframe):
                raise ValueError(f"keyframe {i} must be a CoMKeyframe, got {type(kf).__name__}")
        for i in range(1, len(keyframes)):
            a, b = keyframes[i - 1], keyframes[i]
            if not b.time > a.time:
                raise ValueError(
                    f"keyframe times must increase strictly: keyframe {i} ({b.name or 'unnamed'}) at "
                    f"t = {b.time} s does not follow keyframe {i - 1} ({a.name or 'unnamed'}) "
                    f"at t = {a.time} s")
        self.keyframes = keyframes
        self.profile = profile
        self.times = np.array([k.time for k in keyframes])
        self.positions = np.stack([k.position for k in keyframes])
        c = _PROFILE_COEFFICIENTS[profile]
        self._coefficients = [c, npoly.polyder(c, 1), npoly.polyder(c, 2), npoly.polyder(c, 3)]

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_moves(cls, start: Sequence[float], moves: Sequence[CoMMove], start_time: float = 0.0,
                   initial_hold: float = 0.0, profile: str = "minimum_jerk",
                   start_name: str = "start") -> CoMKeyframePath:
        """Keyframes from a start and moves with durations and holds (a hold adds a keyframe)."""
        t = _finite_scalar("start_time", start_time)
        hold0 = _finite_scalar("initial_hold", initial_hold)
        if hold0 < 0:
            raise ValueError(f"initial_hold must be ≥ 0 s, got {hold0}")
        p = _finite_vector("start", start)
        frames = [CoMKeyframe(t, p, start_name)]
        if hold0 > 0:
            t += hold0
            frames.append(CoMKeyframe(t, p, f"{start_name} (hold)"))
        if not moves:
            raise ValueError("from_moves needs at least one move")
        for i, mv in enumerate(moves):
            label = f"move {i} ({mv.name})" if mv.name else f"move {i}"
            dur = _finite_scalar(f"{label}: duration", mv.duration)
            hold = _finite_scalar(f"{label}: hold", mv.hold)
            if dur <= 0:
                raise ValueError(f"{label}: duration must be > 0 s, got {dur}")
            if hold < 0:
                raise ValueError(f"{label}: hold must be ≥ 0 s, got {hold}")
            target = _finite_vector(f"{label}: target", mv.target)
            t += dur
            frames.append(CoMKeyframe(t, target, mv.name))
            if hold > 0:
                t += hold
                frames.append(CoMKeyframe(t, target, f"{mv.name} (hold)" if mv.name else ""))
        return cls(frames, profile)

    # ------------------------------------------------------------------ queries

    @property
    def start_time(self) -> float:
        return float(self.times[0])

    @property
    def end_time(self) -> float:
        return float(self.times[-1])

    @property
    def n_segments(self) -> int:
        return len(self.keyframes) - 1

    def segment_at(self, t: float) -> int:
        """k with t_k ≤ t < t_{k+1}; −1 before the path, N − 1 (the last segment) at and after its end."""
        t = float(t)
        if t < self.times[0]:
            return -1
        return min(bisect.bisect_right(self._segment_data()[0], t) - 1, self.n_segments - 1)

    def __getstate__(self):
        # What `sample` derives once (`_segment_data`, `_time_laws`): a path pickles as before.
        state = self.__dict__.copy()
        state.pop("_segments", None)
        state.pop("_laws", None)
        return state

    def _segment_data(self) -> tuple[list, list]:
        """(the keyframe times, per segment (t_k, T, T², T³, p_k, Δ)) as Python floats, each
        the value ``sample`` computed with numpy scalars (the same roundings): a path is
        sampled tens of thousands of times per reference, where numpy's per-call overhead on
        scalars and 3-vectors is most of the cost."""
        data = self.__dict__.get("_segments")
        if data is None:
            times = [float(x) for x in self.times]
            segments = []
            for k in range(self.n_segments):
                T = self.times[k + 1] - self.times[k]
                delta = self.positions[k + 1] - self.positions[k]
                segments.append((times[k], float(T), float(T ** 2), float(T ** 3),
                                 [float(x) for x in self.positions[k]], [float(x) for x in delta]))
            data = self.__dict__["_segments"] = (times, segments)
        return data

    def segment_label(self, k: int) -> str:
        """The name of segment k's target keyframe (or 'keyframe i' if unnamed)."""
        if k < 0:
            return self.keyframes[0].name or "keyframe 0"
        kf = self.keyframes[k + 1]
        return kf.name or f"keyframe {k + 1}"

    def segment_endpoints(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        return self.positions[k].copy(), self.positions[k + 1].copy()

    def time_law(self, tau: float, order: int = 0) -> float:
        """s^(order)(τ) on [0, 1] (order 0…3)."""
        return float(npoly.polyval(tau, self._coefficients[order]))

    def _time_laws(self, tau: float) -> list[float]:
        """s and its first three derivatives at τ: ``time_law``'s Horner evaluations (numpy's
        polyval: c = c_N + 0·τ, then c = c_i + c·τ) on Python floats."""
        laws = self.__dict__.get("_laws")
        if laws is None:
            laws = self.__dict__["_laws"] = [[float(c) for c in reversed(cs)] for cs in self._coefficients]
        out = []
        for cs in laws:
            c0 = cs[0] + tau * 0
            for c in cs[1:]:
                c0 = c + c0 * tau
            out.append(c0)
        return out

    def sample(self, t: float) -> PathSample:
        """p(t), ṗ(t), p̈(t), p⃛(t) (module docstring); the first/last keyframe outside the path."""
        t = float(t)
        if not math.isfinite(t):
            raise ValueError(f"path time must be finite, got {t}")
        zero = np.zeros(3)
        if t <= self.times[0]:
            return PathSample(t, self.positions[0].copy(), zero, zero.copy(), zero.copy(),
                              -1 if t < self.times[0] else 0, 0.0)
        if t >= self.times[-1]:
            return PathSample(t, self.positions[-1].copy(), zero, zero.copy(), zero.copy(),
                              self.n_segments - 1, 1.0)
        times, segments = self._segment_data()
        k = min(bisect.bisect_right(times, t) - 1, self.n_segments - 1)
        # p_k + s Δ, s'/T Δ, s''/T² Δ and s'''/T³ Δ, entry by entry.
        t_k, T, T2, T3, p, d = segments[k]
        s0, s1, s2, s3 = self._time_laws((t - t_k) / T)
        v, a, j = s1 / T, s2 / T2, s3 / T3
        return PathSample(t, np.array([p[0] + s0 * d[0], p[1] + s0 * d[1], p[2] + s0 * d[2]]),
                          np.array([v * d[0], v * d[1], v * d[2]]), np.array([a * d[0], a * d[1], a * d[2]]),
                          np.array([j * d[0], j * d[1], j * d[2]]), k, s0)

    def position(self, t: float) -> np.ndarray:
        return self.sample(t).position

    def velocity(self, t: float) -> np.ndarray:
        return self.sample(t).velocity

    def acceleration(self, t: float) -> np.ndarray:
        return self.sample(t).acceleration

    def jerk(self, t: float) -> np.ndarray:
        return self.sample(t).jerk

    def peak_acceleration(self) -> float:
        """max_t ‖p̈(t)‖ over the path (the time law's |s''| peaks at τ = ½ ± √3/6 for the quintic)."""
        tau = np.linspace(0.0, 1.0, 2001)
        s2 = np.abs(npoly.polyval(tau, self._coefficients[2])).max()
        T = np.diff(self.times)
        d = np.linalg.norm(np.diff(self.positions, axis=0), axis=1)
        return float(np.max(s2 * d / T ** 2))


def point_toward(start: Sequence[float], goal: Sequence[float], fraction: float) -> np.ndarray:
    """start + fraction·(goal − start) in the horizontal plane, keeping start's height.

    "The CoM moves 80 % of the way toward the left foot" is ``point_toward(com, foot, 0.8)``.
    """
    a = _finite_vector("start", start)
    b = _finite_vector("goal", goal)
    f = _finite_scalar("fraction", fraction)
    out = a.copy()
    out[:2] = a[:2] + f * (b[:2] - a[:2])
    return out
