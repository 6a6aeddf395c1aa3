"""The capture-point limit of the atlas (`bfc_drake.batch.capture_limit`, issue 18 §4): the
polygon's d(θ), the closed forms against a brute-force simulation of the linear inverted
pendulum (the ground truth), the friction limit, and scenario (a)'s numbers."""

import math

import numpy as np
import pytest

from bfc_drake.batch import capture_limit as cl
from bfc_drake.math.constants import GRAVITY

MASS, HEIGHT = 77.0, 0.78
OMEGA = math.sqrt(GRAVITY / HEIGHT)
# Two soles 0.23 x 0.13 m, 0.2 m apart, the CoM 0.02 m behind their centre: not symmetric.
FEET = cl.convex_hull([[x, y] for x in (-0.115, 0.115) for y in (-0.165, -0.035, 0.035, 0.165)])
COM = np.array([-0.02, 0.01])


def _project(vertices, point):
    """The point of the polygon nearest to `point`."""
    if cl.contains(vertices, point):
        return np.asarray(point, float)
    best, best_d = None, math.inf
    for a, b in zip(vertices, np.roll(vertices, -1, axis=0), strict=True):
        s = np.clip(np.dot(point - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
        q = a + s * (b - a)
        if np.linalg.norm(point - q) < best_d:
            best, best_d = q, np.linalg.norm(point - q)
    return best


def simulate_lip(vertices, com, direction_rad, force, duration, friction=math.inf, velocity=0.0,
                 t_end=3.0, dt=5e-4):
    """Brute force: the 2-D LIP c̈ = ω²(c − p) + F/m, semi-implicit Euler. During the push the
    CoP is clamped at the polygon's edge along the push, afterwards at the capture point's
    nearest point of the polygon; the contact force m·ω²·|c − p| is capped at μ·m·g by moving
    the CoP towards the CoM. Returns whether the CoM ends at rest inside the polygon."""
    u = np.array([math.cos(direction_rad), math.sin(direction_rad)])
    edge = com + cl.ray_exit_distance(vertices, com, direction_rad) * u
    normals, offsets = cl.polygon_halfplanes(vertices)
    c, v = np.array(com, float), velocity * u
    for k in range(int(round(t_end / dt))):
        pushing = k * dt < duration
        p = edge if pushing else _project(vertices, c + v / OMEGA)
        lean = p - c
        if np.linalg.norm(lean) > friction * HEIGHT:
            p = c + lean * friction * HEIGHT / np.linalg.norm(lean)
        accel = OMEGA**2 * (c - p) + (force / MASS * u if pushing else 0.0)
        v = v + dt * accel
        c = c + dt * v
        if np.any(normals @ c > offsets + 1e-9):
            return False
    return bool(np.linalg.norm(v) < 0.05)


# --------------------------------------------------------------------------- the polygon

@pytest.mark.parametrize("theta_deg", np.linspace(0, 360, 37))
def test_square_gives_the_analytic_distance(theta_deg):
    half = 0.1
    square = cl.convex_hull([[half, half], [-half, half], [-half, -half], [half, -half], [0, half]])
    assert len(square) == 4  # the collinear point dropped
    th = math.radians(theta_deg)
    expected = half / max(abs(math.cos(th)), abs(math.sin(th)))
    assert cl.ray_exit_distance(square, [0, 0], th) == pytest.approx(expected, rel=1e-12)
    # From an off-centre point: the nearer of the two edges the ray meets.
    x0, y0 = 0.03, -0.05
    c, s = math.cos(th), math.sin(th)
    hits = [((half if c > 0 else -half) - x0) / c if abs(c) > 1e-12 else math.inf,
            ((half if s > 0 else -half) - y0) / s if abs(s) > 1e-12 else math.inf]
    assert cl.ray_exit_distance(square, [x0, y0], th) == pytest.approx(min(hits), rel=1e-12)


def test_distance_is_continuous_in_the_direction():
    thetas = np.linspace(0, 2 * math.pi, 5001)
    d = np.array([cl.ray_exit_distance(FEET, COM, t) for t in thetas])
    # |dd/dθ| = d·tan(angle between the ray and the edge's normal) < 0.5 m/rad here: a step of
    # 1.3e-3 rad moves d by under a millimetre; a jump would be an edge missed.
    assert np.max(np.abs(np.diff(d))) < 1e-3
    assert d[0] == pytest.approx(d[-1])
    assert np.all(d > 0)


def test_distance_from_outside_is_zero():
    assert cl.ray_exit_distance(FEET, [0.5, 0.0], 0.0) == 0.0


# --------------------------------------------------------------------------- the ankle strategy

@pytest.mark.parametrize("theta_deg", [0.0, 30.0, 90.0, 150.0, 200.0, 290.0])
def test_impulse_limit_against_the_simulated_pendulum(theta_deg):
    """A push as an initial velocity J/m: captured just below m·ω·d(θ), not just above."""
    th = math.radians(theta_deg)
    d = cl.ray_exit_distance(FEET, COM, th)
    j = cl.capture_impulse_limit(MASS, HEIGHT, d)
    assert simulate_lip(FEET, COM, th, 0.0, 0.0, velocity=0.99 * j / MASS)
    assert not simulate_lip(FEET, COM, th, 0.0, 0.0, velocity=1.01 * j / MASS)


@pytest.mark.parametrize("theta_deg, duration", [(0.0, 0.1), (60.0, 0.1), (90.0, 0.3), (225.0, 0.05)])
def test_held_force_limit_against_the_simulated_pendulum(theta_deg, duration):
    th = math.radians(theta_deg)
    d = cl.ray_exit_distance(FEET, COM, th)
    f = cl.capture_force_limit(MASS, HEIGHT, d, duration)
    assert simulate_lip(FEET, COM, th, 0.99 * f, duration)
    assert not simulate_lip(FEET, COM, th, 1.01 * f, duration)


def test_no_cop_history_beats_the_held_force_limit():
    """ξ(T) = e^{ωT}c₀ − (e^{ωT} − 1)p̄ + F/(mω²)(e^{ωT} − 1)u for a constant CoP p̄ (any CoP
    history's weighted mean): above the limit no p̄ of the polygon leaves ξ(T) inside it."""
    rng = np.random.default_rng(0)
    lo, hi = FEET.min(axis=0), FEET.max(axis=0)
    cops = [p for p in rng.uniform(lo, hi, size=(4000, 2)) if cl.contains(FEET, p)] + list(FEET)
    for th in np.radians([0.0, 40.0, 90.0, 180.0, 300.0]):
        u = np.array([math.cos(th), math.sin(th)])
        T = 0.1
        f = cl.capture_force_limit(MASS, HEIGHT, cl.ray_exit_distance(FEET, COM, th), T)
        g = math.exp(OMEGA * T) - 1
        xi = (g + 1) * COM - g * np.array(cops) + 1.01 * f / (MASS * OMEGA**2) * g * u
        normals, offsets = cl.polygon_halfplanes(FEET)
        assert np.all(np.any(xi @ normals.T > offsets, axis=1))  # every ξ(T) outside
        at_edge = COM + cl.ray_exit_distance(FEET, COM, th) * u  # the bang CoP: inside at 0.99 F
        assert cl.contains(FEET, (g + 1) * COM - g * at_edge + 0.99 * f / (MASS * OMEGA**2) * g * u)


def test_held_force_limit_tends_to_the_impulse_limit():
    d = 0.115
    j = cl.capture_impulse_limit(MASS, HEIGHT, d)
    for T, rel in ((1e-2, 2e-2), (1e-4, 2e-4), (1e-7, 1e-6)):
        assert cl.capture_force_limit(MASS, HEIGHT, d, T) * T == pytest.approx(j, rel=rel)
    # ...and exceeds it: a held force is met by the CoP at the edge from the start.
    assert cl.capture_force_limit(MASS, HEIGHT, d, 0.1) * 0.1 > 1.15 * j


# --------------------------------------------------------------------------- friction

def test_friction_binds_for_a_small_coefficient_only():
    d, T = 0.115, 0.1
    assert cl.friction_held_force_limit(MASS, HEIGHT, d, T, 1.0) == cl.capture_force_limit(MASS, HEIGHT, d, T)
    assert cl.friction_impulse_limit(MASS, HEIGHT, d, 1.0) == cl.capture_impulse_limit(MASS, HEIGHT, d)
    mu = 0.05  # μ·z = 0.039 m < d
    held = cl.friction_held_force_limit(MASS, HEIGHT, d, T, mu)
    assert held < 0.9 * cl.capture_force_limit(MASS, HEIGHT, d, T)
    assert cl.friction_impulse_limit(MASS, HEIGHT, d, mu) < 0.9 * cl.capture_impulse_limit(MASS, HEIGHT, d)
    # They meet where μ·z = d.
    mu_meet = d / HEIGHT
    assert cl.friction_impulse_limit(MASS, HEIGHT, d, mu_meet * (1 - 1e-9)) == pytest.approx(
        cl.capture_impulse_limit(MASS, HEIGHT, d), rel=1e-6)


@pytest.mark.parametrize("mu, theta_deg, duration", [(0.05, 0.0, 0.1), (0.08, 90.0, 0.2), (0.03, 200.0, 0.02),
                                                      (0.1, 45.0, 0.5)])
def test_friction_limit_against_the_simulated_pendulum(mu, theta_deg, duration):
    th = math.radians(theta_deg)
    d = cl.ray_exit_distance(FEET, COM, th)
    f = cl.friction_held_force_limit(MASS, HEIGHT, d, duration, mu)
    assert f < cl.capture_force_limit(MASS, HEIGHT, d, duration)
    assert simulate_lip(FEET, COM, th, 0.99 * f, duration, friction=mu, t_end=4.0)
    assert not simulate_lip(FEET, COM, th, 1.01 * f, duration, friction=mu, t_end=4.0)


def test_friction_impulse_limit_against_the_simulated_pendulum():
    mu, th = 0.05, 0.0
    d = cl.ray_exit_distance(FEET, COM, th)
    j = cl.friction_impulse_limit(MASS, HEIGHT, d, mu)
    assert simulate_lip(FEET, COM, th, 0.0, 0.0, friction=mu, velocity=0.99 * j / MASS, t_end=4.0)
    assert not simulate_lip(FEET, COM, th, 0.0, 0.0, friction=mu, velocity=1.01 * j / MASS, t_end=4.0)
    # The held-force limit with friction tends to it as T -> 0.
    assert cl.friction_held_force_limit(MASS, HEIGHT, d, 1e-5, mu) * 1e-5 == pytest.approx(j, rel=1e-3)


# --------------------------------------------------------------------------- scenario (a)

def test_scenario_a_limits():
    from bfc_drake.config.loading import load_scenario
    from bfc_drake.resources import SCENARIOS_DIR

    limits = cl.scenario_capture_limits(load_scenario(SCENARIOS_DIR / "a_two_feet_push.yaml"),
                                        [45.0 * k for k in range(8)])
    assert limits.mass_kg == pytest.approx(77.0, abs=0.5)
    assert limits.com_height_m == pytest.approx(0.78) and limits.omega_per_s == pytest.approx(3.546, abs=1e-3)
    assert limits.push_duration_s == 0.1 and limits.friction == 1.0
    by = limits.by_direction()
    assert by[0.0].distance_m == pytest.approx(0.115) and by[180.0].distance_m == pytest.approx(0.115)
    assert by[90.0].distance_m == pytest.approx(0.165)  # the outer edge of the left sole
    assert by[0.0].impulse_ns == pytest.approx(31.4, abs=0.1)
    assert by[0.0].impulse_limit_n == pytest.approx(314, abs=1)
    assert by[0.0].limit_n == pytest.approx(373, abs=1)
    assert all(d.binding == cl.BINDING_CAPTURE_POINT and d.friction_limit_n == d.limit_n
               for d in limits.directions)
    assert cl.CaptureLimits.from_json(limits.to_json()) == limits
    assert limits.at([0.0, 90.0]).directions == [by[0.0], by[90.0]]
    # μ = 0.1 on one foot (the smallest counts): μ·z = 0.078 m < d in every direction.
    slippery = cl.scenario_capture_limits(
        load_scenario(SCENARIOS_DIR / "a_two_feet_push.yaml", ["contacts[1].friction=0.1"]), [0.0, 90.0])
    assert slippery.friction == 0.1
    for d in slippery.directions:
        assert d.binding == cl.BINDING_FRICTION and d.friction_limit_n < 0.95 * d.limit_n
        assert d.effective_limit_n == d.friction_limit_n
