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

`validate_motion` refuses, naming the field, before any simulation: unknown or repeated
names, a `toward` that is no contact of the scenario, durations out of their bounds, a
path that ends after the run, a target outside the support polygon (the convex hull of
the contacts' soles and palms, projected on the ground; a CoM beyond it cannot be held at
rest on any contact set of the scenario), a target height beyond `MAX_HEIGHT_CHANGE`, and
a target farther from a contact than the robot reaches (`humanoid.kinematic_reach`, the
check of `initial.com`). The reduced model's own check (each contact's wrench along the
path against its f_min, sole and friction cone, `motion.reference.check_feasibility`)
runs when the controller is built, and its failure names the keyframe
(`design_errors`). `motion_path` turns the block into a `CoMKeyframePath`.
"""

import dataclasses as dc

import numpy as np

from bfc_drake.bfc.motion.path import PROFILES, CoMKeyframePath, CoMMove

__all__ = ["CoMKeyframeConfig", "MotionConfig", "keyframe_targets", "motion_path", "validate_motion",
           "keyframe_field", "MAX_KEYFRAMES", "MAX_HEIGHT_CHANGE", "MIN_SEGMENT_DURATION"]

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
    """

    start: float = 0.5
    profile: str = "minimum_snap"
    keyframes: list[CoMKeyframeConfig] = dc.field(default_factory=list)
    gain_fraction_step: float = 0.1
    table_step: float = 0.005


def keyframe_field(motion: MotionConfig, name: str) -> str:
    """`motion.keyframes[i]` of the keyframe called `name` (or of its hold), else `motion.keyframes`."""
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
    from bfc_drake.robot.humanoid import CONTACTS, kinematic_reach  # noqa: PLC0415 - needs Drake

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
    corners = np.concatenate([_sole_corners(c.position, rotation_of(c.rpy_deg), CONTACTS[c.name].half_size)
                              for c in s.contacts])
    reach = kinematic_reach()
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
