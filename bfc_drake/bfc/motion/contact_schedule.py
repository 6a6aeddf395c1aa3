"""Contacts removed and added along a motion: each contact's phase at time t (paper §VI).

§VI: "adding or removing a contact in a statically stable trajectory is possible using
this method". This module says, for each contact and time, what the reduced model does
with it. A removal (`action: remove`), from `start`:

    unloading  [start, +ramp]     its reference wrench goes from its share of the split
                                  to a floor (`floor` N along the normal):
                                  w = (1 − s) share + s floor,  s = σ((t − start)/ramp)
    releasing  [.., +switch]      the floor goes to zero, w = (1 − s) floor, while the
                                  BFC's gains blend from the design with the contact to
                                  the design without it, β = s (`bfc.motion.transition_gains`)
    free       after              out of the reduced model (zero wrench); its frame rises
                                  `height` along the surface normal in `travel` s and stays
                                  there, tracked by the free-contact task (β = 1)

An addition (`action: add`) of a free contact, from `start`:

    approaching [start, +travel]  the frame comes down from its height to `seek` below its
                                  site (so that it presses on a surface where it was
                                  planned and finds one a little lower); the reference
                                  waits at the end until the touch-down is detected
                                  (`systems.motion_reference_source`)
    joining     [.., +switch]     in the reduced model again, the gains blend back (β = 1 − s),
                                  w = s floor
    loading     [.., +ramp]       w = s share + (1 − s) floor; then loaded

σ is the minimum-jerk law 10τ³ − 15τ⁴ + 6τ⁵ (C² joins), as are the frame's rise and
descent. A contact with no event is loaded throughout; a contact whose first event is an
addition starts free, `height` above its site (that event's). Shares come from the split of
the contacts whose wrench is not prescribed (`MotionReference.split_wrenches`), except for
a contact added with a `load` (a fraction of the weight): from its join until its next
removal ends, its "share" is that normal force, held (mode `loaded` with `target`). Pure numpy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["ACTIONS", "PHASES", "ContactEvent", "ContactPhase", "ContactSchedule", "smooth_step"]

ACTIONS = ("remove", "add")
PHASES = ("loaded", "unloading", "releasing", "free", "approaching", "joining", "loading")
IN_MODEL = ("loaded", "unloading", "releasing", "joining", "loading")
PRESCRIBED = ("unloading", "releasing", "joining", "loading")


def smooth_step(tau: float, order: int = 0) -> float:
    """The minimum-jerk law σ(τ) = 10τ³ − 15τ⁴ + 6τ⁵ on [0, 1] (held outside), or its `order`-th
    derivative in τ."""
    if tau <= 0.0:
        return 0.0
    if tau >= 1.0:
        return 1.0 if order == 0 else 0.0
    t2, t3 = tau * tau, tau * tau * tau
    if order == 0:
        return 10 * t3 - 15 * t3 * tau + 6 * t3 * t2
    if order == 1:
        return 30 * t2 - 60 * t3 + 30 * t2 * t2
    if order == 2:
        return 60 * tau - 180 * t2 + 120 * t3
    raise ValueError(f"order must be 0, 1 or 2, got {order}")


@dataclass(frozen=True)
class ContactEvent:
    """One removal or addition of contact `contact` (an index in the model's order).

    `ramp`: the unloading or loading time (s); `switch`: the gain blend (s); `travel`:
    the rise or descent (s); `height`: a removal's rise (m; an addition comes down from
    the height its contact was lifted to, or, for a contact that starts free, from its own
    `height`); `seek`: how far below its site an addition's approach ends (m); `floor`: the
    normal force (N) at the model switch; `load`: an addition's normal force once loaded, a
    fraction of the weight (0: its share of the split)."""

    name: str
    contact: int
    action: str
    start: float
    ramp: float = 1.0
    switch: float = 0.1
    travel: float = 0.5
    height: float = 0.0
    seek: float = 0.005
    floor: float = 10.0
    load: float = 0.0

    def __post_init__(self):
        if self.action not in ACTIONS:
            raise ValueError(f"event {self.name!r}: unknown action {self.action!r}; choose one of {ACTIONS}")
        for f in ("ramp", "switch", "travel"):
            if not getattr(self, f) > 0:
                raise ValueError(f"event {self.name!r}: {f} must be > 0 s, got {getattr(self, f)}")
        if self.height < 0 or self.seek < 0 or self.floor < 0 or not 0.0 <= self.load < 1.0:
            raise ValueError(f"event {self.name!r}: height, seek and floor must be ≥ 0, load in [0, 1)")

    @property
    def boundaries(self) -> tuple[float, ...]:
        """The phase boundaries (s): removal (start, unloaded, released, risen); addition
        (start, approached = where the reference waits for the touch-down, joined, loaded)."""
        if self.action == "remove":
            a = self.start + self.ramp
            b = a + self.switch
            return (self.start, a, b, b + self.travel)
        a = self.start + self.travel
        b = a + self.switch
        return (self.start, a, b, b + self.ramp)

    @property
    def end(self) -> float:
        return self.boundaries[-1]

    @property
    def touch_down_time(self) -> float:
        """An addition's planned touch-down: where its approach ends and the reference waits."""
        if self.action != "add":
            raise ValueError(f"event {self.name!r} is a removal")
        return self.boundaries[1]


@dataclass(frozen=True)
class ContactPhase:
    """Contact's phase at t: `mode` (PHASES); its wrench is `share_weight` × its share plus
    `floor_weight` × the floor (prescribed modes); `beta` the blend toward the design without
    it (0 in the model, 1 out); `offset`, `offset_rate`, `offset_acceleration`: the frame's
    displacement along the surface normal from its rest pose (m, m/s, m/s²); `event` the
    event's name ('' before any); `target` the held load (a fraction of the weight) that
    replaces its share, 0 for none."""

    mode: str
    share_weight: float = 1.0
    floor_weight: float = 0.0
    beta: float = 0.0
    offset: float = 0.0
    offset_rate: float = 0.0
    offset_acceleration: float = 0.0
    event: str = ""
    floor: float = 0.0
    target: float = 0.0

    @property
    def in_model(self) -> bool:
        return self.mode in IN_MODEL

    @property
    def prescribed(self) -> bool:
        """Its wrench is the schedule's (a ramp, or a held target), not the split's."""
        return self.mode in PRESCRIBED or (self.mode == "loaded" and self.target > 0.0)


def _travel(h0: float, h1: float, t: float, t0: float, duration: float) -> tuple[float, float, float]:
    tau = (t - t0) / duration
    d = h1 - h0
    return (h0 + d * smooth_step(tau), d * smooth_step(tau, 1) / duration,
            d * smooth_step(tau, 2) / duration ** 2)


class ContactSchedule:
    """The phases of n contacts under `events` (module docstring); events are checked for order:
    per contact they alternate remove, add, … and do not overlap, and a removal leaves a contact."""

    def __init__(self, n_contacts: int, events: Sequence[ContactEvent]):
        self.n_contacts = int(n_contacts)
        self.events = tuple(sorted(events, key=lambda e: e.start))
        self._per_contact: list[list[ContactEvent]] = [[] for _ in range(self.n_contacts)]
        for e in self.events:
            if not 0 <= e.contact < self.n_contacts:
                raise ValueError(f"event {e.name!r}: contact index {e.contact} out of range")
        loaded = np.ones(self.n_contacts, bool)
        self.initially_free: dict[int, float] = {}
        """{contact: height (m)}: the contacts whose first event is an addition start free."""
        for e in self.events:
            if e.contact not in self.initially_free and e.action == "add" and not any(
                    f.contact == e.contact and f.start < e.start for f in self.events):
                self.initially_free[e.contact] = e.height
                loaded[e.contact] = False
        if not loaded.any():
            raise ValueError("every contact starts free: nothing carries the robot")
        last_end = -np.inf
        for e in self.events:
            if e.start < last_end - 1e-12:
                raise ValueError(f"event {e.name!r} starts at {e.start:g} s, before the previous "
                                 f"transition ends ({last_end:g} s): one transition at a time")
            if e.action == "remove":
                if not loaded[e.contact]:
                    raise ValueError(f"event {e.name!r}: its contact is already removed")
                if loaded.sum() < 2:
                    raise ValueError(f"event {e.name!r} removes the last contact that carries the robot")
            elif loaded[e.contact]:
                raise ValueError(f"event {e.name!r} adds a contact that is in place")
            loaded[e.contact] = e.action == "add"
            last_end = e.end
            self._per_contact[e.contact].append(e)
        self._heights = {}
        self._targets = {}
        for i, evs in enumerate(self._per_contact):
            h = self.initially_free.get(i, 0.0)
            target = 0.0
            for e in evs:
                if e.action == "remove":
                    h = e.height
                    self._targets[e.name] = target  # unloaded from the held load
                    target = 0.0
                else:
                    self._heights[e.name] = h
                    target = e.load
                    self._targets[e.name] = target

    @property
    def breakpoints(self) -> np.ndarray:
        """Every phase boundary of every event (s), sorted."""
        return np.array(sorted({b for e in self.events for b in e.boundaries}))

    @property
    def end_time(self) -> float:
        return max((e.end for e in self.events), default=0.0)

    def additions(self) -> list[ContactEvent]:
        return [e for e in self.events if e.action == "add"]

    def approach_height(self, event: ContactEvent) -> float:
        """The height (m) an addition comes down from: the rise of its contact's last removal."""
        return self._heights[event.name]

    def __getstate__(self):
        # The phases held between events (`_held`) are derived: a schedule pickles as its events.
        state = self.__dict__.copy()
        state.pop("_held_phases", None)
        return state

    def _held(self, key, make) -> ContactPhase:
        """The phase `make()` of a contact at rest between events (loaded, or free and risen),
        built once: a reference asks for each contact's phase at tens of thousands of times,
        most of them between events (a ContactPhase is immutable: one object serves them all)."""
        held = self.__dict__.setdefault("_held_phases", {})
        ph = held.get(key)
        if ph is None:
            ph = held[key] = make()
        return ph

    def phase(self, t: float, i: int) -> ContactPhase:
        """Contact i's phase at t (module docstring)."""
        current = None
        for e in self._per_contact[i]:
            if e.start <= t:
                current = e
        if current is None:
            if i in self.initially_free:
                return self._held((i, "", "free"),
                                  lambda: ContactPhase("free", 0.0, 0.0, 1.0, self.initially_free[i]))
            return self._held((i, "", "loaded"), lambda: ContactPhase("loaded"))
        e, b = current, current.boundaries
        s = smooth_step
        target = self._targets.get(e.name, 0.0)
        if e.action == "remove":
            if t < b[1]:
                u = s((t - b[0]) / e.ramp)
                return ContactPhase("unloading", 1.0 - u, u, 0.0, event=e.name, floor=e.floor, target=target)
            if t < b[2]:
                u = s((t - b[1]) / e.switch)
                return ContactPhase("releasing", 0.0, 1.0 - u, u, event=e.name, floor=e.floor, target=target)
            if (t - b[2]) / e.travel >= 1.0:  # risen: `_travel` holds its end
                return self._held((i, e.name, "free"), lambda: ContactPhase(
                    "free", 0.0, 0.0, 1.0, *_travel(0.0, e.height, t, b[2], e.travel), event=e.name))
            h, v, a = _travel(0.0, e.height, t, b[2], e.travel)
            return ContactPhase("free", 0.0, 0.0, 1.0, h, v, a, event=e.name)
        if t < b[1]:
            h, v, a = _travel(self._heights[e.name], -e.seek, t, b[0], e.travel)
            return ContactPhase("approaching", 0.0, 0.0, 1.0, h, v, a, event=e.name)
        if t < b[2]:
            u = s((t - b[1]) / e.switch)
            return ContactPhase("joining", 0.0, u, 1.0 - u, event=e.name, floor=e.floor, target=target)
        if t < b[3]:
            u = s((t - b[2]) / e.ramp)
            return ContactPhase("loading", u, 1.0 - u, 0.0, event=e.name, floor=e.floor, target=target)
        return self._held((i, e.name, "loaded"), lambda: ContactPhase("loaded", event=e.name, target=target))

    def phases(self, t: float) -> list[ContactPhase]:
        return [self.phase(t, i) for i in range(self.n_contacts)]

    def active_weights(self, t: float) -> np.ndarray:
        """1 − β per contact: 1 in the reduced model, 0 out, in between while the gains blend."""
        return np.array([1.0 - p.beta for p in self.phases(t)])

    def peak_speed(self, event: ContactEvent) -> float:
        """The frame's peak speed (m/s) in the event's rise or descent (minimum jerk: 1.875 × mean)."""
        if event.action == "remove":
            d = event.height
        else:
            d = self._heights[event.name] + event.seek
        return 1.875 * d / event.travel
