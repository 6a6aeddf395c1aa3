"""The reference's fixed-step integration: classical RK4 and its dense output (cubic Hermite).

``MotionReference`` (``bfc.motion.reference``) integrates the contacts' deflections piece
by piece between the path's keyframes and the schedule's phase boundaries; where its
right-hand side is discontinuous (a split that leaves the contacts' limits), under a
contact schedule, or for a split that costs an LP per call, with a fixed step. The
piece's states and rates at the steps make its dense output, a cubic Hermite spline,
which the reference samples (its table, its checks, its gains).
"""

from __future__ import annotations

import bisect
import math

import numpy as np

__all__ = ["HermiteDense", "rk4_piece"]


class HermiteDense:
    """Cubic Hermite interpolation of (t_k, y_k, ẏ_k): the fixed-step integration's dense output."""

    def __init__(self, ts: np.ndarray, ys: np.ndarray, dys: np.ndarray):
        self.ts, self.ys, self.dys = ts, ys, dys

    def __getstate__(self):
        state = self.__dict__.copy()
        state.pop("_times", None)  # `ts` as Python floats (`__call__`), derived
        return state

    def __call__(self, t: float) -> np.ndarray:
        # The numpy scalars' arithmetic on Python floats (the same roundings, a fraction of the cost).
        ts = self.__dict__.get("_times")
        if ts is None:
            ts = self.__dict__["_times"] = [float(x) for x in self.ts]
        t = float(t)
        k = min(max(bisect.bisect_right(ts, t) - 1, 0), len(ts) - 2)
        h = ts[k + 1] - ts[k]
        u = (t - ts[k]) / h
        h00, h10 = 2 * u ** 3 - 3 * u ** 2 + 1, u ** 3 - 2 * u ** 2 + u
        h01, h11 = -2 * u ** 3 + 3 * u ** 2, u ** 3 - u ** 2
        return h00 * self.ys[k] + h10 * h * self.dys[k] + h01 * self.ys[k + 1] + h11 * h * self.dys[k + 1]


def rk4_piece(f, a: float, b: float, s: np.ndarray, step: float, settled_rate: float | None = None
              ) -> HermiteDense:
    """ṡ = f(t, s) from s(a) = s to b in ⌈(b − a)/step⌉ equal RK4 steps, as a ``HermiteDense``.

    `settled_rate`: where given (a piece where nothing drives the state), the integration
    ends at the first step whose rate is below it in every entry, and the state is held
    from there to b."""
    n = max(1, int(math.ceil((b - a) / step)))
    ts = np.linspace(a, b, n + 1)
    ys, dys = [s.copy()], []
    for k in range(n):
        t, h, y = ts[k], ts[k + 1] - ts[k], ys[-1]
        k1 = f(t, y)
        if settled_rate is not None and float(np.abs(k1).max()) < settled_rate:
            # Settled where nothing moves: the state is held to the piece's end.
            dys.append(np.zeros_like(k1))
            return HermiteDense(np.array([*ts[:k + 1], b]), np.stack([*ys, y]),
                                np.stack([*dys, np.zeros_like(k1)]))
        k2 = f(t + 0.5 * h, y + 0.5 * h * k1)
        k3 = f(t + 0.5 * h, y + 0.5 * h * k2)
        k4 = f(t + h, y + h * k3)
        dys.append(k1)
        ys.append(y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4))
    dys.append(f(ts[-1], ys[-1]))
    return HermiteDense(ts, np.stack(ys), np.stack(dys))
