"""`MotionReferenceSource`: the BFC's moving reference as a System (paper §VI).

Outputs, for n contacts in the scenario's order, all read from a `ReferenceTable` built
with the controller (`bfc.motion.table`) at the reference's time τ:

    reference_state                 18 + 18n  x*(τ) (eq. 6), `ReducedState.as_array` layout
    reference_contact_accelerations 6n        u*(τ) (eq. 7), the contacts' accelerations
                                              in the CoM frame along the path
    reference_wrenches              6n        each contact's wrench along the reference
                                              (on the robot, contact frame)
    reference_gain                  6n·(12+12n)  K(τ), row-major
    reference_com                   3         p(τ), world
    static_normal_forces            n         each contact's normal force of the split
                                              that holds the CoM still at p(τ)
    active_contacts                 n         each contact's weight in the reduced model:
                                              1 in, 0 out (free), between while it switches
    reference_time                  1         τ (s)

Without contact additions τ = t, and the outputs are functions of the time alone. An
addition (`ContactSchedule`, action `add`) is not timed by the clock: its contact comes
down toward its site, and the reference waits at the approach's end (τ held one table
step before the planned touch-down) until the `TouchDownDetector` reports the contact
landed (input `in_contact`, with `touch_down_time` after the approach began); a
touch-down before the approach's end moves τ on to it. Then τ runs again from the
planned touch-down, so the load ramp and everything after start from the detected
touch-down, and the contact joins the reduced model where it was measured: its
reference position is offset by δ = p_measured − p*(τ) at the join, in the world (the
estimator's `com_state` and `contact_states`: where the surface was found, a property of
the environment), until it is removed again. (An offset taken in the CoM frame instead,
which zeroes the contact's x^Δ at the join, also keeps the CoM's error of that moment: on
scenario (f), the CoM 4 mm high in single support, the CoM then ended 9.9 mm from its
reference and the foot slid 10 mm, against 6.8 and 4.3 mm with the world offset.) A
reference that has waited `touch_down_timeout` s reports the miss once and keeps waiting (the
contact stays free, the others hold the robot). Each join, wait and miss is an event of the run, with its
cause (`events(context)`). τ's offset, the wait and each addition's join and δ are
discrete state, updated every `period`.
"""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from bfc_drake.bfc.motion.table import ReferenceTable
from bfc_drake.systems.event_log import SystemEventLog
from bfc_drake.systems.sensors import COM_STATE_SIZE, CONTACT_STATE_SIZE
from bfc_drake.systems.touch_down_detector import contact_world_positions

_OFFSET, _PAUSED, _WAITED = 0, 1, 2
_PER_ADDITION = 5  # joined, missed reported, δ (3)


class MotionReferenceSource(LeafSystem):
    """x*(τ), u*(τ), the reference wrenches, K(τ) and p(τ) from a `ReferenceTable`."""

    EVENT_SOURCE = "MotionReferenceSource"

    def __init__(self, table: ReferenceTable, period: float | None = None, touch_down_timeout: float = 2.0,
                 contact_names=None):
        """`period`: the update period of the touch-down wait (the control period; needed
        with contact additions); `contact_names`: for the events (default C0, C1, …)."""
        super().__init__()
        self._table = table
        ref = table.reference
        n = ref.model.n_contacts
        self._n = n
        self._names = list(contact_names) if contact_names is not None else [f"C{i}" for i in range(n)]
        ny = 12 + 12 * n
        schedule = ref.schedule
        self._additions = [] if schedule is None else schedule.additions()
        self._removals = [] if schedule is None else [e for e in schedule.events if e.action == "remove"]
        self._timeout = float(touch_down_timeout)
        prerequisites = {self.time_ticket()}
        if self._additions:
            if period is None or not period > 0:
                raise ValueError("a reference with contact additions needs the update period (> 0 s)")
            self._period = float(period)
            self._log = SystemEventLog(self, self.EVENT_SOURCE)
            self._in_contact = self.DeclareVectorInputPort("in_contact", n)
            self._touch_time = self.DeclareVectorInputPort("touch_down_time", n)
            self._com_in = self.DeclareVectorInputPort("com_state", COM_STATE_SIZE)
            self._contacts_in = self.DeclareVectorInputPort("contact_states", CONTACT_STATE_SIZE * n)
            self._state = self.DeclareDiscreteState(3 + _PER_ADDITION * len(self._additions))
            self.DeclarePeriodicUnrestrictedUpdateEvent(self._period, 0.0, self._update)
            prerequisites = prerequisites | {self.xd_ticket()}
        # The table interpolated once per time (and state), for all the outputs.
        self._sample_cache = self.DeclareCacheEntry(
            "reference_sample",
            ValueProducer(allocate=lambda: AbstractValue.Make(table.at(0.0)),
                          calc=lambda c, v: v.set_value(self.sample(c))),
            prerequisites_of_calc=prerequisites)
        ticket = {self._sample_cache.ticket()}
        for name, size, calc in (
                ("reference_state", 18 + 18 * n, lambda s: s.state_array()),
                ("reference_contact_accelerations", 6 * n, lambda s: s.u_star),
                ("reference_wrenches", 6 * n, lambda s: s.wrenches_local.reshape(-1)),
                ("reference_gain", 6 * n * ny, lambda s: s.K.reshape(-1)),
                ("reference_com", 3, lambda s: s.p_com),
                ("static_normal_forces", n, lambda s: s.static_normal_forces),
                ("active_contacts", n, lambda s: s.active)):
            self.DeclareVectorOutputPort(
                name, size, lambda c, o, f=calc: o.SetFromVector(f(self._sample_cache.Eval(c))),
                prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort("reference_time", 1,
                                     lambda c, o: o.SetFromVector([self.reference_time(c)]),
                                     prerequisites_of_calc=prerequisites)

    @property
    def table(self) -> ReferenceTable:
        return self._table

    @property
    def waits_for_touch_down(self) -> bool:
        """Whether τ depends on detected touch-downs (the reference has contact additions)."""
        return bool(self._additions)

    def events(self, context) -> list[dict]:
        """The run's joins, waits and misses (none without additions)."""
        return self._log.events(context) if self._additions else []

    def _pause_time(self, event) -> float:
        return event.touch_down_time - self._table.step

    def reference_time(self, context) -> float:
        """τ at the context's time (module docstring)."""
        t = context.get_time()
        if not self._additions:
            return t
        x = context.get_discrete_state(self._state).value()
        if x[_PAUSED] > 0.5:
            k = self._pending(x)
            return self._pause_time(self._additions[k])
        return t - x[_OFFSET]

    def _pending(self, x) -> int:
        for k in range(len(self._additions)):
            if x[3 + _PER_ADDITION * k] < 0.5:
                return k
        return len(self._additions)

    def sample(self, context):
        """The table at τ, with each joined contact's measured offset δ (module docstring)."""
        tau = self.reference_time(context)
        s = self._table.at(tau)
        if not self._additions:
            return s
        x = context.get_discrete_state(self._state).value()
        for k, ev in enumerate(self._additions):
            b = 3 + _PER_ADDITION * k
            if x[b] < 0.5 or tau < ev.touch_down_time:
                continue
            if any(r.contact == ev.contact and ev.start < r.start <= tau for r in self._removals):
                continue  # removed again since
            s.p_c[ev.contact] += s.RT @ x[b + 2:b + 5]
        return s

    def _update(self, context, state):
        x = context.get_discrete_state(self._state).value().copy()
        t = context.get_time()
        k = self._pending(x)
        if k < len(self._additions):
            ev = self._additions[k]
            b = 3 + _PER_ADDITION * k
            tau = self._pause_time(ev) if x[_PAUSED] > 0.5 else t - x[_OFFSET]
            if tau >= ev.start:
                j = ev.contact
                approach_began = ev.start + x[_OFFSET]
                touch_time = float(self._touch_time.Eval(context)[j])
                landed = (self._in_contact.Eval(context)[j] > 0.5 and np.isfinite(touch_time)
                          and touch_time >= approach_began - 1e-9)
                name = self._names[j]
                if landed:
                    planned = self._table.at(ev.touch_down_time)
                    p_ref = planned.p_com + planned.RT.T @ planned.p_c[j]
                    p_meas = contact_world_positions(self._com_in.Eval(context),
                                                     self._contacts_in.Eval(context), self._n)[j]
                    delta = p_meas - p_ref  # world
                    lag = t - (ev.touch_down_time + x[_OFFSET])  # after the planned touch-down
                    when = (f"{-lag:.3f} s before" if lag < 0 else f"{lag:.3f} s after")
                    self._log.record(context, "contact_joined", (
                        f"{name} ('{ev.name}'): the detector's touch-down at {touch_time:.3f} s, {when} the "
                        f"planned one; it joins the reduced model at its measured position, "
                        f"{np.round(1000 * delta, 1).tolist()} mm from its reference (world), and its load "
                        f"ramps over {ev.ramp:g} s"))
                    x[b] = 1.0
                    x[b + 2:b + 5] = delta
                    x[_OFFSET] = t - ev.touch_down_time
                    x[_PAUSED] = 0.0
                    x[_WAITED] = 0.0
                elif x[_PAUSED] < 0.5 and tau >= self._pause_time(ev):
                    x[_PAUSED] = 1.0
                    x[_WAITED] = 0.0
                    self._log.record(context, "waiting_for_touch_down", (
                        f"{name} ('{ev.name}'): at the end of its approach with no touch-down detected; "
                        "the reference waits"))
                elif x[_PAUSED] > 0.5:
                    x[_WAITED] += self._period
                    if x[_WAITED] >= self._timeout and x[b + 1] < 0.5:
                        x[b + 1] = 1.0
                        self._log.record(context, "touch_down_missed", (
                            f"{name} ('{ev.name}'): no touch-down {self._timeout:g} s after the approach "
                            "ended; the contact stays free and the reference keeps waiting"))
        state.get_mutable_discrete_state().set_value(self._state, x)
