"""The moving reference tabulated for a 1 kHz loop: x*(t), u*(t), z*(t), the wrenches and K(t).

A ``MotionReference`` sample costs about a millisecond (a split and finite differences,
``bfc.motion.reference``), as much as a whole control tick; the loop reads this table
instead. At build time the reference is sampled every `step` s over [0, end] (the path
starts at its first keyframe; before it and after the reference's end the samples hold
the static equilibria), and per tick ``at(t)`` interpolates linearly between the two
samples around t. What the loop needs of a sample:

* x*(t) (eq. 6) as the blended-error kernel takes it (``compiled_kernels.blended_error``):
  p*, v*, R*ᵀ, ω*, p*_c, R*_cbᵀ, v*_c, ω*_c,b (rotations interpolated entrywise: over 5 ms
  the reference's contacts turn by microradians, so the error is far below the F/T noise);
* u*(t) (eq. 7), the contact accelerations along the path;
* z*(t) = (f_s*, t_s*) of eq. (15) from the reference's own wrenches
  (``tvlqr.reference_blend_vector``);
* the wrenches each contact carries along the reference (contact frame), and the
  static share: the split that holds the CoM still at p(t) (no feed-forward), for the
  metrics;
* K(t) of the chosen gains (``tvlqr.scheduled_gains`` or ``time_varying_lqr``, or
  ``transition_gains.TransitionGains`` with contact events);
* with a contact schedule, each contact's weight in the reduced model, 1 − β
  (``ContactSchedule.active_weights``: 1 in, 0 out, between while its gains blend).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from bfc_drake.bfc.model import _NC, _NCOM
from bfc_drake.bfc.motion.reference import MotionReference
from bfc_drake.bfc.motion.tvlqr import reference_blend_vector

__all__ = ["ReferenceTable", "TableSample"]


@dataclass(frozen=True)
class TableSample:
    """The reference at one time, interpolated (module docstring); arrays are fresh."""

    p_com: np.ndarray
    v_com: np.ndarray
    RT: np.ndarray
    omega: np.ndarray
    p_c: np.ndarray
    RcbT: np.ndarray
    v_c: np.ndarray
    omega_cb: np.ndarray
    zf: np.ndarray
    zt: np.ndarray
    u_star: np.ndarray
    K: np.ndarray
    wrenches_local: np.ndarray
    static_normal_forces: np.ndarray
    active: np.ndarray

    def state_array(self) -> np.ndarray:
        """x* as ``ReducedState.as_array`` lays it out (18 + 18 n)."""
        n = self.p_c.shape[0]
        per = np.concatenate([self.p_c, np.swapaxes(self.RcbT, 1, 2).reshape(n, 9), self.v_c, self.omega_cb],
                             axis=1)
        return np.concatenate([self.p_com, self.v_com, self.RT.T.reshape(9), self.omega, per.reshape(-1)])


class ReferenceTable:
    """Samples of a ``MotionReference`` and of its gains every `step` s (module docstring)."""

    _FIELDS = ("p_com", "v_com", "RT", "omega", "p_c", "RcbT", "v_c", "omega_cb", "zf", "zt", "u_star", "K",
               "wrenches_local", "static_normal_forces", "active")

    def __init__(self, reference: MotionReference, gains, step: float = 0.005, static_step: float = 0.02):
        """`gains`: anything with ``gain(t)`` (``ScheduledGains``, ``TimeVaryingLqrGains``);
        `static_step`: the static shares' grid (each is a split, a few ms), linear in between."""
        if not step > 0 or not static_step > 0:
            raise ValueError(f"the table's steps must be > 0 s, got {step} and {static_step}")
        t0 = time.perf_counter()
        self.reference = reference
        self.step = float(step)
        self.end_time = reference.end_time
        n_steps = max(1, int(math.ceil(self.end_time / self.step)))
        self.times = np.linspace(0.0, n_steps * self.step, n_steps + 1)
        model = reference.model
        n = model.n_contacts
        cols = {k: [] for k in self._FIELDS}
        for t in self.times:
            s = reference.sample(t)
            x = s.x_star
            z = reference_blend_vector(model, s)[_NCOM:].reshape(n, _NC)
            cols["p_com"].append(x.p_com)
            cols["v_com"].append(x.v_com)
            cols["RT"].append(x.R.T)
            cols["omega"].append(x.omega)
            cols["p_c"].append(x.p_c)
            cols["RcbT"].append(np.swapaxes(x.R_cb, 1, 2))
            cols["v_c"].append(x.v_c)
            cols["omega_cb"].append(x.omega_cb)
            cols["zf"].append(z[:, 0:3])
            cols["zt"].append(z[:, 3:6])
            cols["u_star"].append(s.u_star)
            cols["K"].append(gains.gain(t))
            cols["wrenches_local"].append(s.wrenches_local)
            cols["active"].append(np.ones(n) if reference.schedule is None
                                  else reference.schedule.active_weights(t))
        n_static = max(1, int(math.ceil(self.times[-1] / static_step)))
        static_times = np.linspace(0.0, self.times[-1], n_static + 1)
        pos, rot, _ = reference.static_contact_poses(reference.path.positions[0])
        shares = []
        for t in static_times:
            if reference.schedule is None:
                wl, _ = reference.split_wrenches(reference.path.position(t), np.zeros(3), pos, rot)
            else:
                wl = reference.static_share_at(reference.path.position(t), t)
            shares.append(wl[:, 2])
        shares = np.stack(shares)
        cols["static_normal_forces"] = [np.array([np.interp(t, static_times, shares[:, i]) for i in range(n)])
                                        for t in self.times]
        self._data = {k: np.ascontiguousarray(np.stack(v)) for k, v in cols.items()}
        self.build_time_s = time.perf_counter() - t0

    @property
    def n_samples(self) -> int:
        return len(self.times)

    def _bracket(self, t: float) -> tuple[int, float]:
        if not t > 0.0:
            return 0, 0.0
        k = int(t / self.step)
        if k >= len(self.times) - 1:
            return len(self.times) - 2, 1.0
        return k, (t - self.times[k]) / self.step

    def __getstate__(self):
        state = self.__dict__.copy()
        state.pop("_rows", None)  # derived from `_data` (`_sample_rows`)
        return state

    def _sample_rows(self):
        """(every field's samples side by side, (n_samples, total width), and each field's
        (name, start, stop, shape)): one interpolation a tick instead of one a field."""
        rows = self.__dict__.get("_rows")
        if rows is None:
            d, layout, start = self._data, [], 0
            for f in self._FIELDS:
                width = int(np.prod(d[f].shape[1:], dtype=int))
                layout.append((f, start, start + width, d[f].shape[1:]))
                start += width
            flat = np.ascontiguousarray(np.concatenate([d[f].reshape(len(d[f]), -1) for f in self._FIELDS],
                                                       axis=1))
            rows = self.__dict__["_rows"] = (flat, tuple(layout))
        return rows

    def at(self, t: float) -> TableSample:
        """The reference at t, linear between the two samples around it (held outside).

        Every field at once, as one row of `_sample_rows`: the same (1 − a)·y_k + a·y_k+1,
        entry by entry, as each field's own interpolation (the same roundings); each
        field a view into the fresh row."""
        k, a = self._bracket(float(t))
        flat, layout = self._sample_rows()
        row = (1.0 - a) * flat[k] + a * flat[k + 1]
        return TableSample(**{f: row[i:j].reshape(shape) for f, i, j, shape in layout})

    def com_at(self, t: float) -> np.ndarray:
        """p*(t) alone, as ``at(t).p_com`` (the fall monitor's reference)."""
        k, a = self._bracket(float(t))
        p = self._data["p_com"]
        return (1.0 - a) * p[k] + a * p[k + 1]

    def field_at(self, name: str, times) -> np.ndarray:
        """One field (`_FIELDS`) at each of `times`, as ``at(t)`` gives it: (len(times), ...)."""
        d = self._data[name]
        ts = np.asarray(times, float)
        k = np.clip((ts / self.step).astype(int), 0, len(self.times) - 2)
        a = np.where(ts > 0.0, (ts - self.times[k]) / self.step, 0.0)
        last = ts / self.step >= len(self.times) - 1
        k = np.where(last, len(self.times) - 2, k)
        a = np.where(last, 1.0, a)
        a = a.reshape((-1,) + (1,) * (d.ndim - 1))
        return (1.0 - a) * d[k] + a * d[k + 1]

    def column(self, name: str) -> np.ndarray:
        """All samples of one field (``_FIELDS``), a copy."""
        return self._data[name].copy()
