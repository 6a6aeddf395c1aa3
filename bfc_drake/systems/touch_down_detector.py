"""`TouchDownDetector`: when a contact lands on its site and when it leaves it (for the contact transitions).

A contact that is added comes down along an approach path to its site. Its touch-down
has to be detected from what the robot measures, the F/T reading and where the contact
frame is, and not from the clock: the surface may be higher or lower than planned, and
the contact may arrive early or late. For each contact, every control period:

    loaded_i = f_z,i ≥ `touch_force` and |n_sᵀ (p_i − p_s)| ≤ `height_tolerance`
               and ‖(I − n_s n_sᵀ)(p_i − p_s)‖ ≤ `lateral_tolerance`,

with f_z the F/T reading's normal force (contact frame, on the robot), p_i the contact
frame's estimated world position (p_com + R_WB p_rel, from the estimator's `com_state` and
`contact_states`) and (p_s, n_s) the site's point and outward normal. A contact is
declared touched down once `loaded` has held for `debounce` s without a break: an impact's
first bounce, a brush against the support's edge or an F/T spike does not count. A
touched contact is declared lifted once f_z < `release_force` (below `touch_force`: a
hysteresis band against the sensor noise) has held for `debounce` s. Each switch is an
event of the run with its time and its cause (`events(context)`).

Per-run values live in the Context (Drake's rule): per contact, whether it is in contact,
the time of its last touch-down (NaN before one) and how long the current condition has
held, as discrete state updated every `period`.

Inputs: `com_state` (18), `contact_states` (18n), `measured_wrenches` (6n). Outputs:
`in_contact` (n: 1 or 0), `touch_down_time` (n: s, NaN before the first touch-down).
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import LeafSystem

from bfc_drake.systems.event_log import SystemEventLog
from bfc_drake.systems.sensors import COM_STATE_SIZE, CONTACT_STATE_SIZE


@dataclass(frozen=True)
class TouchDownThresholds:
    """The detector's thresholds (module docstring): N, N, m, m, s."""

    touch_force: float = 20.0
    release_force: float = 5.0
    height_tolerance: float = 0.01
    lateral_tolerance: float = 0.03
    debounce: float = 0.02

    def __post_init__(self):
        for name in ("touch_force", "height_tolerance", "lateral_tolerance", "debounce"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number, got {v}")
        if not 0.0 <= self.release_force < self.touch_force:
            raise ValueError(f"release_force must lie in [0, touch_force = {self.touch_force}), "
                             f"got {self.release_force}")


def contact_world_positions(com_state, contact_states, n: int) -> np.ndarray:
    """(n, 3) world positions of the contact frames: p_com + R_WB p_rel (the estimator's)."""
    com_state = np.asarray(com_state, float)
    p_com, R = com_state[0:3], com_state[6:15].reshape(3, 3)
    rel = np.asarray(contact_states, float).reshape(n, CONTACT_STATE_SIZE)[:, 0:3]
    return p_com + rel @ R.T


class TouchDownDetector(LeafSystem):
    """Touch-down and lift-off of each contact from its F/T reading and its position."""

    EVENT_SOURCE = "TouchDownDetector"

    def __init__(self, contact_names: Sequence[str], site_points, site_normals, period: float,
                 thresholds: TouchDownThresholds = TouchDownThresholds(), initially_in_contact=None):
        """`site_points`, `site_normals`: (n, 3) each site's point and outward normal (world);
        `initially_in_contact`: (n,) booleans, all True by default (a stance that starts
        loaded)."""
        super().__init__()
        if not period > 0:
            raise ValueError(f"period must be > 0 s, got {period}")
        self._names = list(contact_names)
        n = len(self._names)
        self._n = n
        self._p_s = np.asarray(site_points, float).reshape(n, 3)
        normals = np.asarray(site_normals, float).reshape(n, 3)
        self._n_s = normals / np.linalg.norm(normals, axis=1, keepdims=True)
        self._th = thresholds
        self._period = float(period)
        init = np.ones(n, bool) if initially_in_contact is None else np.asarray(initially_in_contact, bool)
        self._log = SystemEventLog(self, self.EVENT_SOURCE)
        self._com_in = self.DeclareVectorInputPort("com_state", COM_STATE_SIZE)
        self._contacts_in = self.DeclareVectorInputPort("contact_states", CONTACT_STATE_SIZE * n)
        self._wrench_in = self.DeclareVectorInputPort("measured_wrenches", 6 * n)
        # Per contact: in contact (1/0), last touch-down time (NaN: none), how long the
        # condition that would switch it has held (s).
        self._state = self.DeclareDiscreteState(
            np.concatenate([init.astype(float), np.full(n, np.nan), np.zeros(n)]))
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._period, 0.0, self._update)
        self.DeclareVectorOutputPort("in_contact", n, self._calc_in_contact,
                                     prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("touch_down_time", n, self._calc_touch_time,
                                     prerequisites_of_calc={self.xd_ticket()})

    @property
    def thresholds(self) -> TouchDownThresholds:
        return self._th

    def events(self, context) -> list[dict]:
        """The run's touch-downs and lift-offs, with their causes."""
        return self._log.events(context)

    def site_offsets(self, com_state, contact_states) -> tuple[np.ndarray, np.ndarray]:
        """(height along the site normal, lateral distance) of each contact frame (m)."""
        d = contact_world_positions(com_state, contact_states, self._n) - self._p_s
        h = np.einsum("ij,ij->i", d, self._n_s)
        lateral = np.linalg.norm(d - h[:, None] * self._n_s, axis=1)
        return h, lateral

    def _update(self, context, state):
        n, th = self._n, self._th
        x = context.get_discrete_state(self._state).value().copy()
        in_contact, touch_time, held = x[0:n], x[n:2 * n], x[2 * n:3 * n]
        fz = np.asarray(self._wrench_in.Eval(context), float).reshape(n, 6)[:, 2]
        h, lateral = self.site_offsets(self._com_in.Eval(context), self._contacts_in.Eval(context))
        t = context.get_time()
        for i in range(n):
            if in_contact[i] < 0.5:
                switching = (fz[i] >= th.touch_force and abs(h[i]) <= th.height_tolerance
                             and lateral[i] <= th.lateral_tolerance)
            else:
                switching = fz[i] < th.release_force
            held[i] = held[i] + self._period if switching else 0.0
            if held[i] >= th.debounce - 1e-12:
                held[i] = 0.0
                if in_contact[i] < 0.5:
                    in_contact[i] = 1.0
                    touch_time[i] = t
                    self._log.record(context, "touch_down", (
                        f"{self._names[i]}: F/T f_z = {fz[i]:.1f} N ≥ {th.touch_force:g} N for "
                        f"{th.debounce:g} s, the frame {1000 * h[i]:+.1f} mm from its site along the "
                        f"normal, {1000 * lateral[i]:.1f} mm across"))
                else:
                    in_contact[i] = 0.0
                    self._log.record(context, "lift_off", (
                        f"{self._names[i]}: F/T f_z = {fz[i]:.1f} N < {th.release_force:g} N for "
                        f"{th.debounce:g} s"))
        state.get_mutable_discrete_state().set_value(self._state,
                                                     np.concatenate([in_contact, touch_time, held]))

    def _calc_in_contact(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._state).value()[0:self._n])

    def _calc_touch_time(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._state).value()[self._n:2 * self._n])
