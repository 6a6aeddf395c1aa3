"""The capture-point limit of a push, per horizontal direction: the atlas's reference ring.

`atlas` draws the capture-point limit of each direction as a reference ring, and its
table gives each cell as a fraction of that limit. The limit is the ankle strategy's:
J ≤ m·ω·d(θ), with d(θ) the distance from the CoM's ground projection to the support
polygon's edge along θ; where friction binds first, that limit is drawn as well.

The model is the linear inverted pendulum (LIP) of the whole robot: mass m, CoM c at a
constant height z above the support, ω = √(g/z), the contact forces summed into one
force through the centre of pressure p (CoP) and the CoM, and the push F(t) at the CoM:

    c̈ = ω²·(c − p) + F/m,    p ∈ P (the support polygon),

with the capture point ξ = c + ċ/ω, ξ̇ = ω·(ξ − p) + F/(m·ω). The CoM can be brought to
rest iff ξ ∈ P once the push is over (with p = ξ, ξ stays put and c converges to it;
outside P every p ∈ P drives ξ away).

**Impulse limit.** A push of impulse J along the unit vector
u(θ), treated as instantaneous, sets ċ = J/m·u and ξ = c₀ + J/(m·ω)·u. Captured iff
ξ ∈ P, i.e. J ≤ m·ω·d(θ), d(θ) the distance from c₀ to ∂P along u (`ray_exit_distance`).

**Held-force limit** (what the atlas bisects: a force F held for the push's duration T).
The LIP integrates exactly: ξ(T) = e^{ωT}·c₀ − (e^{ωT} − 1)·p̄ + F/(m·ω²)·(e^{ωT} − 1)·u,
with p̄ a weighted mean of p(t), hence any point of P (P convex). Since
P + (e^{ωT} − 1)·P = e^{ωT}·P, ξ(T) ∈ P for some CoP history iff
c₀ + e^{−ωT}·(e^{ωT} − 1)·F/(m·ω²)·u ∈ P, i.e.

    F ≤ F_cp(θ) = m·ω²·d(θ) / (1 − e^{−ωT}),

reached by the CoP at the polygon's edge along θ from the push's start (bang braking).
As T → 0, F_cp·T → m·ω·d(θ), the impulse limit; for the 0.1 s pushes of the paper's
scenarios (ωT ≈ 0.35) F_cp is 19 % above J/T. The atlas's limit (`limit_n`) is F_cp;
J/T is given as well (`impulse_limit_n`).

**Friction limit.** The contacts' horizontal force is H = m·ω²·(p − c) (braking, along
u), and friction bounds it: |H| ≤ μ·m·g (the normal load of the LIP is m·g; μ the
smallest of the contacts' coefficients, so that Σ μ_i·N_i ≥ μ·m·g whatever the load's
split). Along θ (c = c₀ + x·u, edge at x = d) the best braking is the largest allowed,
H = min(m·ω²·(d − x), μ·m·g): the CoP at the edge where the lean from the CoP to the
CoM is within the friction angle (x ≥ x₁ = d − μ·z), the CoP at c + μ·z·u (braking
μ·g) before. Friction binds first iff x₁ > 0, i.e. μ < d(θ)/z: the push then has to
be stopped at μ·g until x₁, and still have ξ ≤ d there (v ≤ ω·μ·z). For an impulse:

    J ≤ J_μ(θ) = m·√(μ·g·(2·d − μ·z))   (μ·z < d),   J_μ ≤ m·ω·d, equal at μ·z = d,

since ω²·d² − μ·g·(2d − μz) = (g/z)·(d − μz)². For a held force, `friction_held_force_limit`
integrates the same two regimes piecewise exactly and bisects F. The friction limit is
reported in every direction (equal to F_cp where friction does not bind); `binding`
names the smaller. For scenario (a) (μ = 1, d ≈ 0.12 m, z = 0.78 m: μ·z ≫ d) friction
does not bind.

**Choices and approximations.** z is the CoM's initial height (`scenario.initial.com`)
above the lowest contact (the floor for every scenario of the paper). P is the convex
hull of the ground projections of every contact face's corners (the size of the robot's
`ContactSpec`, at the contact's pose): for the paper's (a) the two soles. With hands on a table or a
panel, (b) and (c), that hull is the static support region of vertical contact forces,
not the LIP's CoP region (a hand's horizontal force at 0.75 m acts on the CoM's
rotation unlike a foot's), so their limits are indicative only. The LIP ignores the
robot's angular momentum (a hip strategy can exceed the ankle limit), the push's point
of application (the pelvis, not the CoM), the CoM's height change and each contact's
own friction (a foot can slide below μ·m·g in total: the atlas's `stood` counts a slide
as a failure). A scenario with several pushes gets the limit of its longest one, each
push taken alone (the paper's pushes are 2 s apart).
"""

import dataclasses as dc
import functools
import math

import numpy as np

from bfc_drake.math.constants import GRAVITY

BINDING_CAPTURE_POINT = "capture_point"
BINDING_FRICTION = "friction"


# --------------------------------------------------------------------------- the polygon

def convex_hull(points) -> np.ndarray:
    """The convex hull of 2-D `points`, its vertices counter-clockwise (Andrew's monotone chain),
    collinear points dropped."""
    pts = sorted({(float(x), float(y)) for x, y in np.asarray(points, float).reshape(-1, 2)})
    if len(pts) < 3:
        return np.array(pts, float)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def chain(seq):
        out = []
        for p in seq:
            while len(out) >= 2 and cross(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out[:-1]

    return np.array(chain(pts) + chain(reversed(pts)), float)


def polygon_halfplanes(vertices) -> tuple[np.ndarray, np.ndarray]:
    """(N, b) of a counter-clockwise convex polygon: x ∈ P iff N·x ≤ b (unit outward normals)."""
    v = np.asarray(vertices, float)
    edges = np.roll(v, -1, axis=0) - v
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return normals, np.einsum("ij,ij->i", normals, v)


def ray_exit_distance(vertices, origin, direction_rad: float) -> float:
    """d(θ): the distance from `origin` to the edge of the convex polygon along θ.

    The ray c + s·u(θ) leaves the half-plane n·x ≤ b at s = (b − n·c)/(n·u) when n·u > 0;
    d is the smallest such s. 0 when `origin` is on or outside the polygon's edge in
    that direction (no push is capturable there)."""
    normals, offsets = polygon_halfplanes(vertices)
    u = np.array([math.cos(direction_rad), math.sin(direction_rad)])
    slack = offsets - normals @ np.asarray(origin, float)
    along = normals @ u
    leaving = along > 1e-12
    if np.any(slack < -1e-12) or not np.any(leaving):
        return 0.0
    return float(max(0.0, np.min(slack[leaving] / along[leaving])))


def contains(vertices, point, tolerance: float = 0.0) -> bool:
    normals, offsets = polygon_halfplanes(vertices)
    return bool(np.all(normals @ np.asarray(point, float) <= offsets + tolerance))


# --------------------------------------------------------------------------- the limits

def omega(height: float, g: float = GRAVITY) -> float:
    """ω = √(g/z), the LIP's natural frequency (1/s)."""
    return math.sqrt(g / height)


def capture_impulse_limit(mass: float, height: float, distance: float, g: float = GRAVITY) -> float:
    """J_cp = m·ω·d: the largest instantaneous impulse the ankle strategy captures (N·s)."""
    return mass * omega(height, g) * distance


def capture_force_limit(mass: float, height: float, distance: float, duration: float,
                        g: float = GRAVITY) -> float:
    """F_cp = m·ω²·d / (1 − e^{−ωT}): the largest force held for `duration` T that the LIP
    captures, the CoP at the edge from the push's start (exact; the module docstring).
    m·ω·d/T as T → 0."""
    w = omega(height, g)
    if duration <= 0:
        return math.inf
    return mass * w * w * distance / -math.expm1(-w * duration)


def friction_impulse_limit(mass: float, height: float, distance: float, friction: float,
                           g: float = GRAVITY) -> float:
    """J_μ = m·√(μ·g·(2d − μ·z)) when μ·z < d (friction binds first), else m·ω·d."""
    if friction * height >= distance:
        return capture_impulse_limit(mass, height, distance, g)
    return mass * math.sqrt(friction * g * (2 * distance - friction * height))


def friction_braking_captures(force: float, mass: float, height: float, distance: float,
                              duration: float, friction: float, g: float = GRAVITY) -> bool:
    """Whether the LIP, braked by H = min(m·ω²·(d − x), μ·m·g), captures a force held for
    `duration` along the ray (x from the CoM's start, the edge at x = d).

    The two regimes integrate exactly: before x₁ = d − μ·z, constant acceleration
    F/m − μ·g (μ·g after the push); beyond x₁ the LIP with the CoP at the edge, whose
    ξ − d grows as e' = ω·e + F/(m·ω) during the push and stays put after it. The CoM
    moves forward only (at rest, a force below μ·m·g is held by friction)."""
    w = omega(height, g)
    accel = force / mass
    x1 = distance - friction * height
    if x1 <= 0:  # friction never binds: the CoP at the edge from the start
        return accel * -math.expm1(-w * duration) <= w * w * distance
    a = accel - friction * g
    if a <= 0:
        return True
    t1 = math.sqrt(2 * x1 / a)  # when the CoM reaches x1 under the push
    if t1 >= duration:  # the push ends before x1: brake at μ·g, reach x1 at v1 (or stop)
        x_end, v_end = a * duration**2 / 2, a * duration
        v1_squared = v_end**2 - 2 * friction * g * (x1 - x_end)
        return v1_squared <= (w * friction * height) ** 2
    e1 = a * t1 / w - friction * height  # ξ − d on reaching x1
    growth = math.exp(w * (duration - t1))
    return e1 * growth + accel / (w * w) * (growth - 1) <= 0


def friction_held_force_limit(mass: float, height: float, distance: float, duration: float,
                              friction: float, g: float = GRAVITY, rtol: float = 1e-10) -> float:
    """The largest force held for `duration` that `friction_braking_captures` (bisection
    between μ·m·g, always held, and F_cp, which friction can only lower)."""
    top = capture_force_limit(mass, height, distance, duration, g)
    if friction * height >= distance or not math.isfinite(top):
        return top
    lo, hi = min(friction * mass * g, top), top
    if friction_braking_captures(hi, mass, height, distance, duration, friction, g):
        return hi
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        if friction_braking_captures(mid, mass, height, distance, duration, friction, g):
            lo = mid
        else:
            hi = mid
    return lo


# --------------------------------------------------------------------------- per direction

@dc.dataclass(frozen=True)
class DirectionLimit:
    """The limits of one push direction θ (atlas.json's `capture_limit.directions`).

    Args:
        direction_deg: θ (0° = +x forward, 90° = +y left).
        distance_m: d(θ), the CoM's ground projection to the polygon's edge along θ.
        impulse_ns: J_cp = m·ω·d, the instantaneous-impulse limit.
        impulse_limit_n: J_cp / T, the force of that impulse spread over the push (the
            instantaneous-impulse approximation).
        limit_n: F_cp = m·ω²·d / (1 − e^{−ωT}), the held force's capture-point limit.
        friction_limit_n: the held force's limit with the braking bounded by μ·m·g too.
        binding: which is smaller (`capture_point` when they are equal).
    """

    direction_deg: float
    distance_m: float
    impulse_ns: float
    impulse_limit_n: float
    limit_n: float
    friction_limit_n: float
    binding: str

    @property
    def effective_limit_n(self) -> float:
        return min(self.limit_n, self.friction_limit_n)


@dc.dataclass(frozen=True)
class CaptureLimits:
    """The capture-point limits of a scenario's pushes (`scenario_capture_limits`)."""

    mass_kg: float
    com_xy: list
    com_height_m: float
    omega_per_s: float
    friction: float
    push_duration_s: float
    polygon_xy: list  # the support polygon's vertices, counter-clockwise
    directions: list  # [DirectionLimit]

    def to_json(self) -> dict:
        return dc.asdict(self)

    @classmethod
    def from_json(cls, data: dict) -> "CaptureLimits":
        fields = {f.name for f in dc.fields(cls)}
        values = {k: v for k, v in data.items() if k in fields}
        values["directions"] = [DirectionLimit(**d) for d in data["directions"]]
        return cls(**values)

    def by_direction(self) -> dict:
        return {d.direction_deg: d for d in self.directions}

    def at(self, directions_deg) -> "CaptureLimits":
        """The same robot, stance and push at other directions (e.g. the polar plot's ring)."""
        return direction_limits(self.mass_kg, self.com_xy, self.com_height_m, np.asarray(self.polygon_xy),
                                self.push_duration_s, self.friction, directions_deg)

    def describe(self) -> str:
        """What the limit is, in a paragraph (atlas.md; the module docstring in short)."""
        first = self.directions[0]
        bound = [f"{d.direction_deg:g}°" for d in self.directions if d.binding == BINDING_FRICTION]
        return (f"In brackets: the fraction of the direction's capture-point limit (`capture_limit`), "
                f"the largest force held for the push's T = {self.push_duration_s:g} s "
                f"that the ankle strategy of the linear inverted pendulum can stop: "
                f"F = m·ω²·d(θ) / (1 − e^(−ωT)), with m = {self.mass_kg:.1f} kg, ω = √(g/z) = "
                f"{self.omega_per_s:.2f} 1/s (the CoM z = {self.com_height_m:.2f} m above the lowest "
                f"contact), d(θ) the distance from the CoM's ground projection to the edge of the "
                f"support polygon (the convex hull of the contact faces' ground projections) along θ. "
                f"J ≤ m·ω·d(θ) is its instantaneous-impulse limit (T → 0): J/T = "
                f"{first.impulse_limit_n:.0f} N at {first.direction_deg:g}° against "
                f"{first.limit_n:.0f} N held. Where friction (μ = {self.friction:g}, the contacts' "
                f"smallest, on m·g) stops less, the fraction is of that friction limit: "
                + (f"at {', '.join(bound)}." if bound else "in no direction here.")
                + " The pendulum ignores angular momentum (a hip strategy can do more) and each "
                  "contact's own friction (a foot can slide well below the limit).")


def direction_limits(mass: float, com_xy, height: float, polygon, duration: float, friction: float,
                     directions_deg, g: float = GRAVITY) -> CaptureLimits:
    """`CaptureLimits` of a LIP of `mass` with its CoM at `com_xy`, `height` above the polygon."""
    rows = []
    for a in directions_deg:
        d = ray_exit_distance(polygon, com_xy, math.radians(a))
        impulse = capture_impulse_limit(mass, height, d, g)
        limit = capture_force_limit(mass, height, d, duration, g)
        friction_limit = friction_held_force_limit(mass, height, d, duration, friction, g)
        binding = BINDING_FRICTION if friction_limit < limit * (1 - 1e-9) else BINDING_CAPTURE_POINT
        rows.append(DirectionLimit(float(a), d, impulse, impulse / duration if duration > 0 else math.inf,
                                   limit, friction_limit, binding))
    return CaptureLimits(float(mass), [float(x) for x in com_xy], float(height), omega(height, g),
                         float(friction), float(duration),
                         [[float(x), float(y)] for x, y in np.asarray(polygon)], rows)


@functools.cache
def robot_mass(robot) -> float:
    """The total mass (kg) of `robot` (a `robot.record.Robot`), from its model
    (`CalcTotalMass`)."""
    plant = robot.make_controller_plant()
    return float(plant.CalcTotalMass(plant.CreateDefaultContext()))


def contact_face_corners(scenario) -> np.ndarray:
    """The world corners (4 per contact, rows x, y, z) of every contact face of `scenario`,
    each face the size of its robot's `ContactSpec`, centred on its contact frame's origin,
    in its x-y plane."""
    from bfc_drake.robot.posture import contact_pose_target

    specs = scenario.robot.load().contacts
    corners = []
    for c in scenario.contacts:
        hx, hy = specs[c.name].half_size
        X_WC = contact_pose_target(c.position, c.rpy_deg)
        for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
            corners.append(X_WC.multiply(np.array([sx * hx, sy * hy, 0.0])))
    return np.array(corners)


def scenario_capture_limits(scenario, directions_deg, push_duration: float | None = None) -> CaptureLimits:
    """The `CaptureLimits` of `scenario`'s robot and stance, per direction of `directions_deg`,
    for its longest push (or `push_duration`); the module docstring's choices."""
    if push_duration is None:
        if not scenario.pushes:
            raise ValueError("the scenario has no push: give push_duration")
        push_duration = max(p.duration for p in scenario.pushes)
    corners = contact_face_corners(scenario)
    com = np.asarray(scenario.initial.com, float)
    height = float(com[2] - np.min([c.position[2] for c in scenario.contacts]))
    if not height > 0:
        raise ValueError(f"the CoM ({com[2]:g} m) is not above the lowest contact")
    friction = min(c.friction for c in scenario.contacts)
    return direction_limits(robot_mass(scenario.robot.load()), com[:2], height, convex_hull(corners[:, :2]),
                            push_duration, friction, directions_deg)


def _set_options(command: str) -> list[str]:
    """The `--set` values of an atlas's command line (recorded unquoted: a value with spaces
    is lost)."""
    words, values = command.split(), []
    for k, word in enumerate(words):
        if word == "--set" and k + 1 < len(words):
            values.append(words[k + 1])
        elif word.startswith("--set="):
            values.append(word[len("--set="):])
    return values


def atlas_scenario_limits(result: dict, path) -> CaptureLimits:
    """The `CaptureLimits` of an atlas.json (`result`, read from `path`) written without them:
    its scenario (`scenario_file` as given, else in the repository) with its `overrides`
    (else the `--set`s of its `command`), its directions, its longest push. `ScenarioError`
    if the scenario is not found."""
    from pathlib import Path

    from bfc_drake.config.errors import ScenarioError
    from bfc_drake.config.loading import load_scenario
    from bfc_drake.resources import SCENARIOS_DIR

    given = str(result.get("scenario_file") or "")
    candidates = ([Path(given), SCENARIOS_DIR.parent / given, SCENARIOS_DIR / Path(given).name]
                  if given else [])
    found = next((p for p in candidates if p.is_file()), None)
    if found is None:
        raise ScenarioError(f"{path}: field 'scenario_file': {given or 'none'} not found; the "
                            "capture-point limit needs the atlas's scenario")
    overrides = result.get("overrides", _set_options(result.get("command", "")))
    scenario = load_scenario(found, overrides)
    durations = [p["duration"] for p in result.get("pushes", [])]
    return scenario_capture_limits(scenario, result["directions_deg"], max(durations) if durations else None)
