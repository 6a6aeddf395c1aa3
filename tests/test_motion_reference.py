"""A moving reference for the BFC (paper §VI): the CoM path, x*(t)/u*(t), TVLQR and scheduled gains."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bfc_drake.bfc.design import design_balance_force_controller
from bfc_drake.bfc.model import ReducedContact, contact_wrenches, dynamics, error, retract, rk4_step
from bfc_drake.bfc.motion.feasibility import check_feasibility
from bfc_drake.bfc.motion.path import PROFILES, CoMKeyframe, CoMKeyframePath, CoMMove, point_toward
from bfc_drake.bfc.motion.reference import InfeasibleMotionError, MotionReference
from bfc_drake.bfc.motion.tvlqr import (
    BlendedLqrWeights,
    StaticGain,
    linearize_along,
    scheduled_gains,
    simulate_tracking,
    time_varying_lqr,
)

MASS = 77.0
INERTIA = np.diag([8.0, 7.0, 2.0])
COM = np.array([0.02, 0.0, 0.78])
FOOT = (0.115, 0.065)
LEFT_FOOT = np.array([0.02, 0.1, 0.0])


def two_feet():
    """Scenario (a), Table I (a)."""
    return [ReducedContact(nm, [0.02, y, 0.0], np.eye(3), 3e4, 1e3, 400.0, 15.0, half_size=FOOT)
            for nm, y in (("RF", -0.1), ("LF", 0.1))]


@pytest.fixture(scope="module")
def gains():
    return design_balance_force_controller(MASS, INERTIA, COM, np.eye(3), two_feet())


@pytest.fixture(scope="module")
def shift_path():
    """A short weight shift: 50 % toward the left foot in 0.8 s, hold 0.1 s, back in 0.8 s."""
    goal = point_toward(COM, LEFT_FOOT, 0.5)
    return CoMKeyframePath.from_moves(COM, [CoMMove(goal, 0.8, 0.1, "shift_left"),
                                            CoMMove(COM, 0.8, 0.0, "back")])


@pytest.fixture(scope="module")
def reference(gains, shift_path):
    return MotionReference.from_gains(gains, shift_path, settle_time=0.3)


# --------------------------------------------------------------------------- the path

@pytest.mark.parametrize("profile", PROFILES)
def test_path_is_c2_at_the_keyframes_and_its_derivatives_agree(profile):
    moves = [CoMMove(COM + [0.0, 0.08, -0.02], 1.5, 1.0, "a"),
             CoMMove(COM + [0.03, -0.02, 0.0], 0.7, 0.0, "b")]
    path = CoMKeyframePath.from_moves(COM, moves, profile=profile)
    eps = 1e-7
    for t in path.times:
        a, b = path.sample(t - eps), path.sample(t + eps)
        np.testing.assert_allclose(a.position, b.position, atol=1e-9)
        np.testing.assert_allclose(a.velocity, b.velocity, atol=1e-8)
        np.testing.assert_allclose(a.acceleration, b.acceleration, atol=1e-5)  # jerk · 2ε
        if profile == "minimum_snap":
            np.testing.assert_allclose(a.jerk, b.jerk, atol=1e-4)
    np.testing.assert_allclose(path.sample(1.5).position, COM + [0.0, 0.08, -0.02])
    for t in (0.3, 1.1, 2.8, 3.0):
        h = 1e-5
        lo, mid, hi = path.sample(t - h), path.sample(t), path.sample(t + h)
        np.testing.assert_allclose((hi.position - lo.position) / (2 * h), mid.velocity, atol=1e-8)
        np.testing.assert_allclose((hi.velocity - lo.velocity) / (2 * h), mid.acceleration, atol=1e-7)
        np.testing.assert_allclose((hi.acceleration - lo.acceleration) / (2 * h), mid.jerk, atol=1e-5)
    if profile == "minimum_jerk":  # the quintic's jerk jumps at a keyframe (what minimum_snap removes)
        assert np.linalg.norm(path.sample(1e-9).jerk) > 1.0


def test_path_rejects_bad_keyframes_by_name():
    with pytest.raises(ValueError, match=r"increase strictly: keyframe 1 \(back\)"):
        CoMKeyframePath([CoMKeyframe(1.0, COM, "start"), CoMKeyframe(1.0, COM, "back")])
    with pytest.raises(ValueError, match="keyframe 'up': position must be finite"):
        CoMKeyframe(0.0, [0.0, np.nan, 0.8], "up")
    with pytest.raises(ValueError, match="time must be finite"):
        CoMKeyframe(np.inf, COM)
    with pytest.raises(ValueError, match="unknown path profile"):
        CoMKeyframePath([CoMKeyframe(0.0, COM), CoMKeyframe(1.0, COM)], profile="linear")
    with pytest.raises(ValueError, match=r"move 0 \(left\): duration must be > 0"):
        CoMKeyframePath.from_moves(COM, [CoMMove(COM, 0.0, 0.0, "left")])
    with pytest.raises(ValueError, match="at least 2 keyframes"):
        CoMKeyframePath([CoMKeyframe(0.0, COM)])


# --------------------------------------------------------------------------- the reference

def test_reference_starts_at_the_static_design(gains, reference):
    s = reference.sample(reference.start_time)
    x = s.x_star
    np.testing.assert_allclose(x.p_c, gains.x_star.p_c, atol=1e-12)
    np.testing.assert_allclose(x.R_cb, gains.x_star.R_cb, atol=1e-12)
    np.testing.assert_allclose(s.wrenches_local, gains.wrenches_local, atol=1e-9)
    np.testing.assert_allclose(reference.sample(reference.start_time - 1e-9).u_star, 0.0, atol=1e-9)
    # u* is right-continuous: the quintic's jerk jumps at t_0, and so do the contact accelerations
    assert np.abs(s.u_star).max() > 1.0
    assert reference.settle_residual < 1e-5  # 0.3 s = 8 τ of settling: the lag × e^-8


def test_reference_wrenches_accelerate_the_com_and_solve_the_dynamics(reference):
    m = reference.model
    for t in (0.12, 0.31, 0.55, 0.85, 1.3):
        s = reference.sample(t, check_step=True)
        x = s.x_star
        # the split: Σ f = m(p̈ − g), moments about the CoM vanish
        f, tq = s.wrenches_world[:, :3], s.wrenches_world[:, 3:]
        np.testing.assert_allclose(f.sum(0), MASS * (s.com_acceleration - m.gravity), atol=1e-8)
        pos = x.p_com + x.p_c @ x.R.T
        np.testing.assert_allclose((np.cross(pos - x.p_com, f) + tq).sum(0), 0.0, atol=1e-8)
        # the model's own (spring + damper) wrenches at x* are the reference's
        np.testing.assert_allclose(contact_wrenches(m, x, "world"), s.wrenches_world, atol=1e-7)
        # ẋ* = f(x*, u*), and ẋ* is the derivative of x*(t)
        np.testing.assert_allclose(dynamics(m, x, s.u_star), s.x_star_rate, atol=1e-9)
        h = 1e-4
        fd = error(reference.sample(t + h).x_star, reference.sample(t - h).x_star) / (2 * h)
        # u* differs by O(h²) (h = 1 ms) and at the split's active-set kinks (a CoP reaching its edge)
        np.testing.assert_allclose(fd, s.x_star_rate, atol=1e-3 * max(1.0, np.abs(s.x_star_rate).max()))
        assert s.u_star_step_error < 1e-3 * max(1.0, np.abs(s.u_star).max())
        assert s.split_within_limits


def test_reference_is_continuous_at_the_keyframes(reference):
    for t in reference.breakpoints[1:-1]:
        a, b = reference.sample(t - 1e-6), reference.sample(t + 1e-6)
        np.testing.assert_allclose(error(a.x_star, b.x_star), 0.0, atol=5e-5)  # |u*| · 2 µs


def test_feasibility_flags_a_com_beyond_the_foot(gains):
    beyond = point_toward(COM, LEFT_FOOT, 2.0)   # y = 0.2 m, the sole ends at 0.165 m
    path = CoMKeyframePath.from_moves(COM, [CoMMove(beyond, 1.5, 0.0, "beyond_left_foot")])
    ref = MotionReference.from_gains(gains, path, settle_time=0.05)
    report = check_feasibility(ref, sample_step=0.02)
    assert not report.feasible
    first = report.first
    assert first.keyframe == "beyond_left_foot" and first.sample > 0 and first.time > 0.3
    assert "RF" in report.failing_contacts() or "LF" in report.failing_contacts()
    assert {v.kind for v in report.violations} & {"normal_force", "cop_y"}
    with pytest.raises(InfeasibleMotionError, match="beyond_left_foot"):
        report.raise_if_infeasible()
    assert check_feasibility(ref, times=[0.0]).feasible


# --------------------------------------------------------------------------- the gains

def test_tvlqr_on_a_constant_reference_is_the_static_lqr(gains):
    path = CoMKeyframePath([CoMKeyframe(0.0, COM, "stand"), CoMKeyframe(0.3, COM, "still")])
    ref = MotionReference.from_gains(gains, path, settle_time=0.0)
    tv = time_varying_lqr(ref, BlendedLqrWeights.from_gains(gains), sample_step=0.05, gain_step=0.05)
    scale = np.abs(gains.K).max()
    for t in (-1.0, 0.0, 0.1, 0.25, 0.3, 2.0):
        np.testing.assert_allclose(tv.gain(t), gains.K, atol=1e-8 * scale)


def test_tvlqr_drake_and_scipy_agree(gains, reference):
    """Drake's FiniteHorizonLinearQuadraticRegulator and the scipy Riccati integration give
    the same K(t). Drake's at an accuracy of 1e-5 (10 s; 29 s at 1e-7, for the same gap of
    8.7e-7 of the gains' scale against scipy's at 1e-7)."""
    w = BlendedLqrWeights.from_gains(gains)
    a = time_varying_lqr(reference, w, sample_step=0.02, method="drake", rtol=1e-5)
    b = time_varying_lqr(reference, w, sample_step=0.02, method="scipy", rtol=1e-7)
    scale = np.abs(gains.K).max()
    gap = max(np.abs(a.gain(t) - b.gain(t)).max() for t in np.linspace(0, reference.end_time, 23))
    assert gap < 1e-3 * scale
    np.testing.assert_allclose(a.gain(reference.end_time), a.K_after, atol=1e-6 * scale)


def test_scheduled_gain_at_a_grid_point_is_the_static_design_there(gains, reference):
    sg = scheduled_gains(reference, BlendedLqrWeights.from_gains(gains), fraction_step=0.25)
    t = 0.4  # τ = ½ of the first segment: s(½) = ½ for both time laws
    assert reference.path.sample(t).fraction == pytest.approx(0.5)
    com = reference.path.position(t)
    pos, rot, wl = reference.static_contact_poses(com)
    contacts = [dataclasses.replace(c, position=pos[i], rotation=rot[i]) for i, c in enumerate(two_feet())]
    there = design_balance_force_controller(MASS, INERTIA, com, np.eye(3), contacts, desired_wrenches=wl)
    np.testing.assert_allclose(there.model.rest_positions, reference.model.rest_positions, atol=1e-12)
    np.testing.assert_allclose(sg.gain(t), there.K, atol=1e-8 * np.abs(there.K).max())
    np.testing.assert_allclose(sg.gain(-1.0), gains.K, atol=1e-8 * np.abs(gains.K).max())


def test_moving_reference_linearization_matches_the_error_dynamics(gains, reference):
    """A(t) δ ≈ d/dt error(x(t), x*(t)) for x = x* ⊕ δ, x and x* each flowing on (the Riccati's A)."""
    t, h = 0.31, 1e-4
    w = BlendedLqrWeights.from_gains(gains)
    lin = linearize_along(reference, [t], w)
    s = reference.sample(t)
    rng = np.random.default_rng(3)
    delta = 1e-6 * rng.standard_normal(reference.model.n_state)
    x = retract(s.x_star, delta)
    m = reference.model
    ahead, behind = rk4_step(m, x, h, s.u_star), rk4_step(m, x, -h, s.u_star)
    rate = (error(ahead, reference.sample(t + h).x_star)
            - error(behind, reference.sample(t - h).x_star)) / (2 * h)
    np.testing.assert_allclose(rate, lin.A[0] @ delta, atol=2e-3 * np.abs(lin.A[0] @ delta).max())


def test_closed_loops_on_the_reduced_model_stay_bounded(gains, reference):
    w = BlendedLqrWeights.from_gains(gains)
    dt = 0.002
    times = np.arange(int(round(reference.end_time / dt)) + 1) * dt
    samples = [reference.sample(t) for t in times]
    x0 = retract(samples[0].x_star, np.r_[0.003, -0.002, 0.0, np.zeros(33)])
    tv = time_varying_lqr(reference, w, sample_step=0.02, method="scipy")
    for g in (StaticGain(gains.K), tv, scheduled_gains(reference, w)):
        run = simulate_tracking(reference.model, reference.model, samples, g, w.w_diag, x0, dt)
        assert len(run.times) == len(samples), g.label
        assert run.com_error.max() < 0.02, g.label
        assert run.com_error[-1] < 0.5 * run.com_error[0], g.label  # the 3.6 mm offset decays


def test_the_table_interpolates_every_field_as_its_own_formula_and_pickles_without_its_rows(gains, reference):
    """`ReferenceTable.at` (all fields as one row) gives each field's (1 − a)·y_k + a·y_k+1
    to the last bit, before, inside and after the table; the design cache's pickle leaves
    the derived rows out and a loaded table rebuilds them."""
    import pickle

    from bfc_drake.bfc.motion.table import ReferenceTable

    table = ReferenceTable(reference, scheduled_gains(reference, BlendedLqrWeights.from_gains(gains),
                                                      fraction_step=0.25), step=0.01)
    rng = np.random.default_rng(7)
    times = np.concatenate([[-1.0, 0.0, table.step, table.times[-1], table.times[-1] + 3.0],
                            rng.uniform(0.0, table.times[-1], 200)])
    for t in times:
        k, a = table._bracket(float(t))
        sample = table.at(t)
        for f in table._FIELDS:
            y = table._data[f]
            expected = (1.0 - a) * y[k] + a * y[k + 1]
            got = getattr(sample, f)
            assert got.shape == expected.shape and got.tobytes() == expected.tobytes(), (f, t)
    assert "_rows" in table.__dict__
    loaded = pickle.loads(pickle.dumps(table))
    assert "_rows" not in loaded.__dict__
    assert loaded.at(0.37).K.tobytes() == table.at(0.37).K.tobytes()
