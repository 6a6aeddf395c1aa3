"""A scenario's `motion:` block: a moving CoM reference for the BFC (paper §VI), its checks.

The paper's BFC is designed around one static equilibrium (§IV.A); §VI names the next
step, "a linearization around a time-dependent reference trajectory, using the same
architecture". A scenario's `motion:` block says where the CoM should go:

    motion:
      start: 0.5                  # s: the path leaves the initial CoM then
      profile: minimum_snap       # bfc.motion.path.PROFILES
      keyframes:
      - {name: over_left, toward: LF, fraction: 0.8, duration: 1.5, hold: 1.0}
      - {name: back, duration: 1.5}

Each keyframe is a CoM target reached `duration` s after the previous one and held
`hold` s: `fraction` of the horizontal way from the initial CoM toward contact `toward`
(its frame's position in `contacts`), plus `offset` (world, m); with no `toward` the
target is the initial CoM plus `offset`, so `{name: back, duration: 1.5}` returns.

Contacts are removed and added by `contacts` events (`bfc.motion.contact_schedule`):

      contacts:
      - {name: lift_right, contact: RF, action: remove, at: 2.2, ramp: 1.0, height: 0.03, travel: 0.5}
      - {name: place_right, contact: RF, action: add, at: 5.8, travel: 0.8, ramp: 1.0}

A removal unloads the contact over `ramp` s to `floor` N, switches the reduced model over
`switch` s and lifts the frame `height` m in `travel` s; an addition brings it down over
`travel` s to its site (its position in `contacts`), waits for the touch-down the
detector sees (`touch_down`, `systems.touch_down_detector`), switches it in and loads it
over `ramp` s. Each event is refused by name if its contact is unknown, is removed twice
or added while in place, if it removes the last contact or leaves the CoM outside the
remaining contacts' support polygon, if two transitions overlap, if the CoM moves while
a transition runs (a transition needs a keyframe's hold), or if an approach comes down
faster than `MAX_APPROACH_SPEED`.

The touch-down detector's thresholds (`touch_down`) are checked with or without contact
events, each bounded by what it means: `touch_force` at most the robot's weight (before it
joins, a landing contact carries no reference load and cannot press harder without lifting
the robot off the others), `release_force` below `touch_force`, `height_tolerance` at most
the highest lift `MAX_LIFT_HEIGHT`, `lateral_tolerance` at most the half-length of the
scenario's largest sole or palm (farther, the frame lands beside its site), `timeout` at
most a keyframe's longest duration and `debounce` shorter than `timeout` (else the
reference reports the touch-down missed before the detector could declare it).

`validate_motion` refuses, naming the field, before any simulation: unknown or repeated
names, a `toward` that is no contact of the scenario, durations out of their bounds, a
path that ends after the run, a target outside the support polygon (the convex hull of
the contacts' soles and palms, projected on the ground; a CoM beyond it cannot be held at
rest on any contact set of the scenario), a target height beyond `MAX_HEIGHT_CHANGE`, and
a target farther from a contact than the robot reaches (`reach.kinematic_reach`, the
check of `initial.com`). The reduced model's own check (each contact's wrench along the
path against its f_min, sole and friction cone, `motion.feasibility.check_feasibility`)
runs when the controller is built, and its failure names the keyframe
(`design_errors`). `motion_path` turns the block into a `CoMKeyframePath`.
"""

import dataclasses as dc

import numpy as np

from bfc_drake.bfc.motion.contact_schedule import ACTIONS, ContactEvent, ContactSchedule
from bfc_drake.bfc.motion.path import PROFILES, CoMKeyframePath, CoMMove
from bfc_drake.math.constants import GRAVITY

__all__ = ["CoMKeyframeConfig", "MotionConfig", "keyframe_targets", "motion_path", "validate_motion",
           "keyframe_field", "motion_end", "MAX_KEYFRAMES", "MAX_HEIGHT_CHANGE", "MIN_SEGMENT_DURATION"]

MAX_KEYFRAMES = 100
# s: a move shorter than this is faster than the contacts' viscoelastic lag (33 ms for
# Table I (a)) lets the reduced model's reference follow; not a quasi-static motion.
MIN_SEGMENT_DURATION = 0.1
MAX_SEGMENT_DURATION = 600.0
# m: the half-sitting's knees allow about this much height change either way without a
# new posture design (the whole-body QP's posture task stays at the initial one).
MAX_HEIGHT_CHANGE = 0.05
MAX_OFFSET = 0.3  # m: an offset beyond this is outside every stance the robot can take
# s: the reference is tabulated every `table_step` (one sample costs about 1 ms to build).
TABLE_STEP_RANGE = (1.0e-3, 0.05)
# m/s: an approach's peak speed (a contact lands at most this fast; scenario (e): 0.1 m/s).
MAX_APPROACH_SPEED = 0.1
MAX_LIFT_HEIGHT = 0.15  # m
EVENT_BOUNDS = {"ramp": (0.2, 60.0), "switch": (0.02, 2.0), "travel": (0.1, 60.0),
                "height": (0.0, MAX_LIFT_HEIGHT), "seek": (0.0, 0.02), "floor": (0.0, 50.0),
                "load": (0.0, 0.9)}


@dc.dataclass
class CoMKeyframeConfig:
    """One CoM target (module docstring): `fraction` of the way toward contact `toward`
    (horizontal, from the initial CoM), plus `offset` (world, m); reached `duration` s
    after the previous keyframe, then held `hold` s."""

    name: str = ""
    duration: float = 1.0
    hold: float = 0.0
    toward: str = ""
    fraction: float = 0.0
    offset: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])


@dc.dataclass
class ContactEventConfig:
    """A contact removed or added (module docstring; `bfc.motion.contact_schedule.ContactEvent`):
    `at` s; `ramp`, `switch`, `travel` s; `height`, `seek` m; `floor` N; `load` an addition's
    held normal force, a fraction of the weight (0: its share). A contact whose first event
    is an addition starts free, `height` above its site."""

    name: str = ""
    contact: str = ""
    action: str = "remove"
    at: float = 0.0
    ramp: float = 1.0
    switch: float = 0.1
    travel: float = 0.5
    height: float = 0.0
    seek: float = 0.005
    floor: float = 10.0
    load: float = 0.0


@dc.dataclass
class TouchDownConfig:
    """The touch-down detector's thresholds (`systems.touch_down_detector.TouchDownThresholds`)
    and how long the reference waits for a touch-down before it reports a miss (s)."""

    touch_force: float = 20.0
    release_force: float = 5.0
    height_tolerance: float = 0.01
    lateral_tolerance: float = 0.03
    debounce: float = 0.02
    timeout: float = 2.0


@dc.dataclass
class MotionConfig:
    """The moving CoM reference (module docstring).

    Args:
        start: s; the CoM holds its initial position until then.
        profile: the segments' time law (`bfc.motion.path.PROFILES`); `minimum_snap`
            keeps u* continuous at the keyframes, `minimum_jerk` makes it jump.
        keyframes: the targets, in order (`CoMKeyframeConfig`).
        gain_fraction_step: the BFC's gains are designed at the static equilibria every
            this fraction of each segment and interpolated (`tvlqr.scheduled_gains`).
        table_step: s; the reference x*(t), u*(t) is tabulated at this step, linear in
            between.
        contacts: contact events, removals and additions (`ContactEventConfig`).
        touch_down: the detector's thresholds for an addition (`TouchDownConfig`).
        free_contact_frequency: rad/s; a free contact tracks its rise or approach with
            a critically damped task of this frequency (`transition_gains`).
        gain_time_step: s; with contact events the gains are designed on this time grid.
    """

    start: float = 0.5
    profile: str = "minimum_snap"
    keyframes: list[CoMKeyframeConfig] = dc.field(default_factory=list)
    gain_fraction_step: float = 0.1
    table_step: float = 0.005
    contacts: list[ContactEventConfig] = dc.field(default_factory=list)
    touch_down: TouchDownConfig = dc.field(default_factory=TouchDownConfig)
    free_contact_frequency: float = 10.0
    gain_time_step: float = 0.05


def keyframe_field(motion: MotionConfig, name: str) -> str:
    """`motion.keyframes[i]` of the keyframe called `name` (or of its hold), `motion.contacts[i]`
    of a contact event (a label "...; contact event 'name'"), else `motion.keyframes`."""
    if "; contact event '" in name:
        event = name.split("; contact event '", 1)[1].rstrip("'")
        for i, ev in enumerate(motion.contacts):
            if ev.name == event:
                return f"motion.contacts[{i}]"
        name = name.split("; contact event", 1)[0]
    base = name.removesuffix(" (hold)")
    for i, kf in enumerate(motion.keyframes):
        if kf.name == base:
            return f"motion.keyframes[{i}]"
    return "motion.keyframes"


def keyframe_targets(motion: MotionConfig, initial_com, contact_positions: dict) -> list[np.ndarray]:
    """Each keyframe's CoM target (world, m), in order (module docstring)."""
    com = np.asarray(initial_com, float)
    out = []
    for kf in motion.keyframes:
        target = com.copy()
        if kf.toward:
            goal = np.asarray(contact_positions[kf.toward], float)
            target[:2] = com[:2] + kf.fraction * (goal[:2] - com[:2])
        out.append(target + np.asarray(kf.offset, float))
    return out


def motion_path(motion: MotionConfig, initial_com, contact_positions: dict) -> CoMKeyframePath:
    """The block as a `CoMKeyframePath`: the initial CoM at t = 0, held to `start`, then the moves."""
    targets = keyframe_targets(motion, initial_com, contact_positions)
    moves = [CoMMove(p, kf.duration, kf.hold, kf.name)
             for kf, p in zip(motion.keyframes, targets, strict=True)]
    return CoMKeyframePath.from_moves(np.asarray(initial_com, float), moves, start_time=0.0,
                                      initial_hold=motion.start, profile=motion.profile)


def contact_events(motion: MotionConfig, contact_names) -> list[ContactEvent]:
    """The block's `contacts` as `ContactEvent`s, contacts by index in `contact_names`."""
    names = list(contact_names)
    return [ContactEvent(e.name, names.index(e.contact), e.action, e.at, e.ramp, e.switch, e.travel, e.height,
                         e.seek, e.floor, e.load) for e in motion.contacts]


def initially_free_contacts(motion) -> dict[str, float]:
    """{contact name: height (m)}: the contacts whose first event is an addition, which start
    that far above their sites (none without a motion)."""
    if motion is None:
        return {}
    out, seen = {}, set()
    for e in sorted(motion.contacts, key=lambda e: e.at):
        if e.contact not in seen and e.action == "add":
            out[e.contact] = e.height
        seen.add(e.contact)
    return out


def contact_schedule(motion: MotionConfig, contact_names) -> ContactSchedule | None:
    """The block's `ContactSchedule`, None without contact events."""
    if not motion.contacts:
        return None
    return ContactSchedule(len(list(contact_names)), contact_events(motion, contact_names))


def _sole_corners(position, rotation, half_size) -> np.ndarray:
    hx, hy = half_size
    local = np.array([[hx, hy, 0.0], [hx, -hy, 0.0], [-hx, -hy, 0.0], [-hx, hy, 0.0]])
    return (np.asarray(position, float) + local @ np.asarray(rotation, float).T)[:, :2]


def support_polygon_distance(points_xy: np.ndarray, target_xy) -> float:
    """Signed distance (m) of `target_xy` inside the convex hull of `points_xy` (< 0: outside)."""
    from scipy.spatial import ConvexHull  # noqa: PLC0415 - only when a motion is checked

    pts = np.asarray(points_xy, float)
    hull = ConvexHull(pts)
    # Each facet: n·x + c ≤ 0 inside, with a unit normal n.
    return float(-np.max(hull.equations[:, :2] @ np.asarray(target_xy, float) + hull.equations[:, 2]))


def validate_motion(s, err, rotation_of) -> None:
    """Refuse a bad `motion:` block of scenario `s` by field (module docstring).

    `err(field, msg)` raises; `rotation_of(rpy_deg)` is the contacts' rotation."""
    from bfc_drake.robot.reach import kinematic_reach  # noqa: PLC0415 - needs Drake

    robot = s.robot.load()
    m = s.motion
    if m.profile not in PROFILES:
        err("motion.profile", f"unknown profile '{m.profile}', allowed: {list(PROFILES)}")
    if not 0.0 <= m.start < s.duration:
        err("motion.start", f"must lie in [0, duration = {s.duration}) s, got {m.start}")
    if not 0.0 < m.gain_fraction_step <= 1.0:
        err("motion.gain_fraction_step", f"must lie in (0, 1], got {m.gain_fraction_step}")
    lo, hi = TABLE_STEP_RANGE
    if not lo <= m.table_step <= hi:
        err("motion.table_step", f"must lie in [{lo}, {hi}] s, got {m.table_step}")
    if not m.keyframes:
        err("motion.keyframes", "at least one keyframe is needed")
    if len(m.keyframes) > MAX_KEYFRAMES:
        err("motion.keyframes", f"at most {MAX_KEYFRAMES} keyframes, got {len(m.keyframes)}")
    names = [c.name for c in s.contacts]
    seen = {}
    end = m.start
    for i, kf in enumerate(m.keyframes):
        f = f"motion.keyframes[{i}]"
        if not kf.name:
            err(f"{f}.name", "every keyframe needs a name (the run's events and errors name it)")
        if kf.name in seen:
            err(f"{f}.name", f"keyframe '{kf.name}' appears twice (also motion.keyframes[{seen[kf.name]}])")
        seen[kf.name] = i
        if not MIN_SEGMENT_DURATION <= kf.duration <= MAX_SEGMENT_DURATION:
            err(f"{f}.duration", f"must lie in [{MIN_SEGMENT_DURATION}, {MAX_SEGMENT_DURATION}] s, "
                f"got {kf.duration}")
        if not 0.0 <= kf.hold <= MAX_SEGMENT_DURATION:
            err(f"{f}.hold", f"must lie in [0, {MAX_SEGMENT_DURATION}] s, got {kf.hold}")
        if kf.toward and kf.toward not in names:
            err(f"{f}.toward", f"unknown contact '{kf.toward}': the scenario's contacts are {names}")
        if not kf.toward and kf.fraction != 0.0:
            err(f"{f}.fraction", "a fraction needs a contact to go toward (`toward`)")
        if not 0.0 <= kf.fraction <= 1.0:
            err(f"{f}.fraction", f"must lie in [0, 1] (of the way to the contact), got {kf.fraction}")
        if len(kf.offset) != 3:
            err(f"{f}.offset", f"must have 3 entries (x, y, z), got {len(kf.offset)}")
        if not float(np.linalg.norm(kf.offset)) <= MAX_OFFSET:
            err(f"{f}.offset", f"must be at most {MAX_OFFSET} m long, got {kf.offset}")
        end += kf.duration + kf.hold
    if end > s.duration + 1e-9:
        err("motion.keyframes", f"the path ends at {end:g} s, after the run's duration ({s.duration:g} s)")
    positions = {c.name: np.asarray(c.position, float) for c in s.contacts}
    targets = keyframe_targets(m, s.initial.com, positions)
    corners = np.concatenate([_sole_corners(c.position, rotation_of(c.rpy_deg),
                                            robot.contacts[c.name].half_size) for c in s.contacts])
    reach = kinematic_reach(robot)
    com0 = np.asarray(s.initial.com, float)
    for i, (kf, p) in enumerate(zip(m.keyframes, targets, strict=True)):
        f = f"motion.keyframes[{i}]"
        dz = float(p[2] - com0[2])
        if abs(dz) > MAX_HEIGHT_CHANGE:
            err(f"{f}.offset", f"keyframe '{kf.name}': the CoM target's height {p[2]:.3f} m is "
                f"{dz:+.3f} m from the initial {com0[2]:.3f} m, beyond ±{MAX_HEIGHT_CHANGE} m")
        if corners.shape[0] >= 3:
            d = support_polygon_distance(corners, p[:2])
            if d < 0.0:
                err(f, f"keyframe '{kf.name}': the CoM target {np.round(p, 4).tolist()} is "
                    f"{-d * 1000:.1f} mm outside the support polygon (the convex hull of the "
                    "contacts' soles and palms): no contact force holds it there at rest")
        for j, c in enumerate(s.contacts):
            dist = float(np.linalg.norm(p - positions[c.name]))
            if dist > reach.com[c.name]:
                err(f, f"keyframe '{kf.name}': the CoM target is {dist:.3f} m from contact {c.name} "
                    f"(contacts[{j}]), beyond the {reach.com[c.name]:.3f} m the robot reaches from it")
    _validate_touch_down(s, err)
    if m.contacts:
        _validate_contact_events(s, err, rotation_of, seen)


def _validate_touch_down(s, err) -> None:
    """`motion.touch_down` of scenario `s`, with or without contact events: each field
    finite and positive (`release_force` may be 0), and within what it can mean (module
    docstring)."""
    from bfc_drake.robot.reach import kinematic_reach  # noqa: PLC0415 - needs Drake

    robot = s.robot.load()
    td = s.motion.touch_down
    f = "motion.touch_down"
    for k in ("touch_force", "release_force", "height_tolerance", "lateral_tolerance", "debounce", "timeout"):
        v = getattr(td, k)
        zero = k == "release_force"
        if not np.isfinite(v) or v < 0 or (v == 0 and not zero):
            err(f"{f}.{k}", f"must be a positive number{' or 0' if zero else ''}, got {v}")
    weight = kinematic_reach(robot).mass * GRAVITY
    if td.touch_force > weight:
        err(f"{f}.touch_force", f"must be at most the robot's weight, {weight:.0f} N (a landing contact "
            "carries no reference load before it joins, and cannot press harder than the weight without "
            "lifting the robot off its other contacts: the touch-down would never be seen), got "
            f"{td.touch_force:g}")
    if not td.release_force < td.touch_force:
        err(f"{f}.release_force", f"must lie in [0, touch_force = {td.touch_force}), got {td.release_force}")
    if td.height_tolerance > MAX_LIFT_HEIGHT:
        err(f"{f}.height_tolerance", f"must be at most {MAX_LIFT_HEIGHT} m, the highest lift (a wider "
            f"tolerance accepts the frame anywhere along its approach), got {td.height_tolerance:g}")
    lateral, widest = max((max(robot.contacts[c.name].half_size), c.name) for c in s.contacts)
    if td.lateral_tolerance > lateral:
        err(f"{f}.lateral_tolerance", f"must be at most {lateral:g} m, the half-length of the scenario's "
            f"largest sole or palm ({widest}'s: a frame farther from its site lands beside it, not on it), "
            f"got {td.lateral_tolerance:g}")
    if td.timeout > MAX_SEGMENT_DURATION:
        err(f"{f}.timeout", f"must be at most {MAX_SEGMENT_DURATION:g} s, a keyframe's longest duration, "
            f"got {td.timeout:g}")
    if not td.debounce < td.timeout:
        err(f"{f}.debounce", f"must be shorter than touch_down.timeout = {td.timeout:g} s (the reference "
            "reports the touch-down missed at the timeout, before a longer debounce could declare it), "
            f"got {td.debounce:g}")


def motion_end(motion: MotionConfig, contact_names) -> tuple[float, str]:
    """(s, what): when the motion ends, its path's last hold or its last contact event,
    whichever is later, and which one it is; a run shorter than this cuts the motion short.
    `contact_names`: the scenario's contacts (the events name theirs)."""
    end = motion.start + sum(kf.duration + kf.hold for kf in motion.keyframes)
    what = "its path ends"
    for config, event in zip(motion.contacts, contact_events(motion, contact_names), strict=True):
        if event.end > end:
            end, what = event.end, f"its contact event '{config.name}' ends"
    return end, what


def _validate_contact_events(s, err, rotation_of, keyframe_names) -> None:
    """The `motion.contacts` events of scenario `s` (module docstring)."""
    contacts = s.robot.load().contacts
    m = s.motion
    names = [c.name for c in s.contacts]
    by_name = {c.name: c for c in s.contacts}
    if s.split != "least_norm":
        err("split", f"contact events need the least_norm split (a prescribed wrench and the rest by "
            f"least norm), got '{s.split}'")
    nested = hasattr(s.stabilizer, "bfc")  # the MPC's BFC block
    bfc = s.stabilizer.bfc if nested else s.stabilizer
    w = list(bfc.w_f) + list(bfc.w_t)
    if any(not v < 1.0 for v in w):
        err("stabilizer.bfc.w_f" if nested else "stabilizer.w_f", f"contact events need blend weights "
            f"below 1 (a free contact tracks its pose), got {w}")
    if not 1.0 <= m.free_contact_frequency <= 100.0:
        err("motion.free_contact_frequency", f"must lie in [1, 100] rad/s, got {m.free_contact_frequency}")
    if not 0.005 <= m.gain_time_step <= 0.5:
        err("motion.gain_time_step", f"must lie in [0.005, 0.5] s, got {m.gain_time_step}")
    for i, ev in enumerate(m.contacts):  # the names first: the checks below read them
        if ev.contact not in names:
            err(f"motion.contacts[{i}].contact", f"unknown contact '{ev.contact}': the scenario's contacts "
                f"are {names}")
        if ev.action not in ACTIONS:
            err(f"motion.contacts[{i}].action", f"unknown action '{ev.action}', allowed: {list(ACTIONS)}")
    path = motion_path(m, s.initial.com, {c.name: np.asarray(c.position, float) for c in s.contacts})
    free = initially_free_contacts(m)
    loaded = {c: c not in free for c in names}
    heights = dict(free)
    touched = set()  # contacts an earlier event moved
    standing = [c for c in names if loaded[c]]
    if not standing:
        err("motion.contacts", "every contact starts free (its first event an addition): nothing carries "
            "the robot")
    if free:
        corners = np.concatenate([_sole_corners(by_name[c].position, rotation_of(by_name[c].rpy_deg),
                                                contacts[c].half_size) for c in standing])
        com0 = np.asarray(s.initial.com, float)[:2]
        d = support_polygon_distance(corners, com0) if len(corners) >= 3 else -1.0
        if d < 0.0:
            err("initial.com", f"the initial CoM is {-d * 1000:.1f} mm outside the support polygon of the "
                f"contacts that start loaded ({standing}; {sorted(free)} start free)")
    seen = {}
    last_end, last_name = -np.inf, ""
    for i, ev in enumerate(sorted(enumerate(m.contacts), key=lambda ie: ie[1].at)):
        i, ev = ev
        f = f"motion.contacts[{i}]"
        if not ev.name:
            err(f"{f}.name", "every contact event needs a name (the run's events and errors name it)")
        if ev.name in seen or ev.name in keyframe_names:
            err(f"{f}.name", f"the name '{ev.name}' is used twice (events and keyframes share names)")
        seen[ev.name] = i
        if ev.contact not in names:
            err(f"{f}.contact", f"unknown contact '{ev.contact}': the scenario's contacts are {names}")
        if ev.action not in ACTIONS:
            err(f"{f}.action", f"unknown action '{ev.action}', allowed: {list(ACTIONS)}")
        if not 0.0 <= ev.at < s.duration:
            err(f"{f}.at", f"must lie in [0, duration = {s.duration}) s, got {ev.at}")
        for k, (lo, hi) in EVENT_BOUNDS.items():
            v = getattr(ev, k)
            if not lo <= v <= hi:
                err(f"{f}.{k}", f"must lie in [{lo}, {hi}], got {v}")
        event = contact_events(dc.replace(m, contacts=[ev]), names)[0]
        if ev.at < last_end - 1e-9:
            err(f"{f}.at", f"event '{ev.name}' starts at {ev.at:g} s, before '{last_name}' ends "
                f"({last_end:g} s): one contact transition at a time")
        if event.end > s.duration + 1e-9:
            err(f"{f}.at", f"event '{ev.name}' ends at {event.end:g} s, after the run's duration "
                f"({s.duration:g} s)")
        ts = np.linspace(ev.at, event.end, 50)
        moved = max(float(np.linalg.norm(path.position(t) - path.position(ev.at))) for t in ts)
        if moved > 1e-9:
            err(f"{f}.at", f"the CoM moves {1000 * moved:.1f} mm while event '{ev.name}' runs "
                f"([{ev.at:g}, {event.end:g}] s): a contact transition needs the CoM at rest (a keyframe's "
                "hold)")
        if ev.action == "remove":
            if not loaded[ev.contact]:
                err(f"{f}.action", f"event '{ev.name}' removes contact {ev.contact}, which is already "
                    "removed")
            others = [c for c in names if loaded[c] and c != ev.contact]
            if not others:
                err(f"{f}.contact", f"event '{ev.name}' removes {ev.contact}, the last contact that carries "
                    "the robot")
            corners = np.concatenate([_sole_corners(by_name[c].position, rotation_of(by_name[c].rpy_deg),
                                                    contacts[c].half_size) for c in others])
            p = path.position(ev.at)
            d = support_polygon_distance(corners, p[:2]) if len(corners) >= 3 else -np.inf
            if d < 0.0:
                err(f"{f}.contact", f"event '{ev.name}' removes {ev.contact} with the CoM {-d * 1000:.1f} mm "
                    f"outside the support polygon of the contacts left ({others}): nothing carries the robot")
            heights[ev.contact] = ev.height
        else:
            if loaded[ev.contact]:
                err(f"{f}.action", f"event '{ev.name}' adds contact {ev.contact}, which is in place "
                    "(a contact is removed before it is added)")
            if ev.contact in free and ev.contact not in touched and ev.height <= 0.0:
                err(f"{f}.height", f"event '{ev.name}' adds {ev.contact}, which starts free: its height "
                    "above its site must be > 0")
            speed = 1.875 * (heights.get(ev.contact, 0.0) + ev.seek) / ev.travel
            if speed > MAX_APPROACH_SPEED + 1e-12:
                err(f"{f}.travel", f"event '{ev.name}' comes down at {speed:.3f} m/s at its peak, faster "
                    f"than {MAX_APPROACH_SPEED} m/s: a longer travel")
        loaded[ev.contact] = ev.action == "add"
        touched.add(ev.contact)
        last_end, last_name = event.end, ev.name
