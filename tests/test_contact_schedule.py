"""Contacts removed and added along a motion (issue 19 §2): the schedule, the reference, the gains."""

from __future__ import annotations

import numpy as np
import pytest

from bfc_drake.bfc.design import design_balance_force_controller
from bfc_drake.bfc.model import ReducedContact
from bfc_drake.bfc.motion.contact_schedule import ContactEvent, ContactSchedule, smooth_step
from bfc_drake.bfc.motion.feasibility import check_feasibility
from bfc_drake.bfc.motion.path import CoMKeyframePath, CoMMove, point_toward
from bfc_drake.bfc.motion.reference import MotionReference
from bfc_drake.bfc.motion.transition_gains import TransitionGains, embed_gain, free_contact_gain
from bfc_drake.bfc.motion.tvlqr import BlendedLqrWeights

MASS = 77.0
INERTIA = np.diag([8.0, 7.0, 2.0])
COM = np.array([0.02, 0.0, 0.78])
FOOT = (0.115, 0.065)
LEFT_FOOT = np.array([0.02, 0.1, 0.0])
WEIGHTS = (1e4, 1e4, 1.0, 1e4, 1e4, 1e4)  # scenario (d)'s split weights
EPS = 1e-6


def two_feet():
    return [ReducedContact(nm, [0.02, y, 0.0], np.eye(3), 3e4, 1e3, 400.0, 15.0, half_size=FOOT)
            for nm, y in (("RF", -0.1), ("LF", 0.1))]


LIFT = ContactEvent("lift", 0, "remove", 1.2, ramp=0.4, switch=0.1, travel=0.3, height=0.03)
PLACE = ContactEvent("place", 0, "add", 2.2, travel=0.4, switch=0.1, ramp=0.4)


@pytest.fixture(scope="module")
def gains():
    return design_balance_force_controller(MASS, INERTIA, COM, np.eye(3), two_feet(), wrench_weights=WEIGHTS)


@pytest.fixture(scope="module")
def reference(gains):
    """Over the left foot (95 %) in 0.8 s, the right foot lifted 3 cm and put back, and back."""
    goal = point_toward(COM, LEFT_FOOT, 0.95)
    moves = [CoMMove(goal, 0.8, 2.2, "over_left"), CoMMove(COM, 0.8, 0.0, "back")]
    path = CoMKeyframePath.from_moves(COM, moves, initial_hold=0.1)
    schedule = ContactSchedule(2, [LIFT, PLACE])
    return MotionReference.from_gains(gains, path, schedule=schedule, wrench_weights=WEIGHTS,
                                      integration_step=0.001, split_frames="rest", settle_time=0.3)


@pytest.fixture(scope="module")
def transition_gains(reference, gains):
    return TransitionGains(reference, BlendedLqrWeights.from_gains(gains), time_step=0.05)


# --------------------------------------------------------------------------- the schedule

def test_smooth_step_is_the_minimum_jerk_law_with_its_derivatives():
    for tau in (0.1, 0.37, 0.8):
        h = 1e-6
        d1 = (smooth_step(tau + h) - smooth_step(tau - h)) / (2 * h)
        d2 = (smooth_step(tau + h, 1) - smooth_step(tau - h, 1)) / (2 * h)
        assert smooth_step(tau, 1) == pytest.approx(d1, rel=1e-6)
        assert smooth_step(tau, 2) == pytest.approx(d2, rel=1e-5)
    assert smooth_step(0.0) == 0.0 and smooth_step(1.0) == 1.0 and smooth_step(0.5) == pytest.approx(0.5)


def test_phases_follow_the_events_in_order():
    sch = ContactSchedule(2, [LIFT, PLACE])
    modes = [sch.phase(t, 0).mode for t in (1.0, 1.3, 1.65, 1.8, 2.3, 2.65, 2.8, 3.5)]
    assert modes == ["loaded", "unloading", "releasing", "free", "approaching", "joining", "loading",
                     "loaded"]
    assert all(sch.phase(t, 1).mode == "loaded" for t in np.linspace(0, 4, 41))
    assert sch.phase(2.0, 0).offset == pytest.approx(0.03)  # risen and held
    assert sch.phase(PLACE.touch_down_time - EPS, 0).offset == pytest.approx(-PLACE.seek, abs=1e-9)
    assert list(sch.active_weights(2.0)) == [0.0, 1.0]


@pytest.mark.parametrize("boundary", sorted({b for e in (LIFT, PLACE) for b in e.boundaries}))
def test_the_prescribed_wrench_and_the_blend_are_continuous_at_every_phase_boundary(boundary):
    sch = ContactSchedule(2, [LIFT, PLACE])
    before, after = sch.phase(boundary - EPS, 0), sch.phase(boundary + EPS, 0)
    for f in ("share_weight", "floor_weight", "beta", "offset_rate", "offset_acceleration"):
        assert getattr(after, f) == pytest.approx(getattr(before, f), abs=1e-4), f
    if boundary != PLACE.touch_down_time:  # where the approach ends `seek` below the site and joins
        assert after.offset == pytest.approx(before.offset, abs=1e-6)


@pytest.mark.parametrize("events, message", [
    ([LIFT, ContactEvent("again", 0, "remove", 3.0)], "already removed"),
    ([LIFT, PLACE, ContactEvent("twice", 0, "add", 4.0)], "adds a contact that is in place"),
    ([ContactEvent("a", 0, "add", 1.0, height=0.02), ContactEvent("b", 1, "add", 3.0, height=0.02)],
     "every contact starts free"),
    ([LIFT, ContactEvent("other", 1, "remove", 3.0)], "the last contact"),
    ([LIFT, ContactEvent("early", 0, "add", 1.5)], "one transition at a time"),
])
def test_the_schedule_refuses_events_out_of_order(events, message):
    with pytest.raises(ValueError, match=message):
        ContactSchedule(2, events)


def test_an_event_refuses_bad_durations():
    with pytest.raises(ValueError, match="ramp must be > 0"):
        ContactEvent("x", 0, "remove", 1.0, ramp=0.0)
    with pytest.raises(ValueError, match="unknown action"):
        ContactEvent("x", 0, "jump", 1.0)


# --------------------------------------------------------------------------- the reference

def test_the_reference_balances_the_robot_at_every_sample(reference):
    m, g = MASS, reference.model.gravity
    for t in np.arange(0.0, reference.end_time, 0.05):
        s = reference.sample(t)
        net = s.wrenches_world[:, :3].sum(0)
        assert net == pytest.approx(m * (s.com_acceleration - g), abs=1e-6 * m * 9.81)
        lever = s.x_star.p_c @ s.x_star.R.T
        moment = (np.cross(lever, s.wrenches_world[:, :3]) + s.wrenches_world[:, 3:]).sum(0)
        assert np.abs(moment).max() < 1e-6 * m * 9.81


def test_the_free_contact_exerts_nothing_and_rises_along_its_normal(reference):
    s = reference.sample(2.0)
    assert np.abs(s.wrenches_local[0]).max() == 0.0
    p_rf = s.x_star.p_com + s.x_star.R @ s.x_star.p_c[0]
    assert p_rf[2] - reference.model.rest_positions[0, 2] == pytest.approx(0.03, abs=1e-4)
    assert p_rf[:2] == pytest.approx(reference.model.rest_positions[0, :2], abs=1e-4)
    mid = reference.sample(1.7 + 0.15)  # mid-rise: the reference accelerates it along z
    assert abs(mid.x_star.v_c[0, 2]) > 0.05


def test_the_unloading_ramps_the_normal_force_to_the_floor(reference):
    fz = [reference.wrenches_at(t)[0][0, 2] for t in (1.2, 1.4, 1.6 - EPS)]
    assert fz[0] > fz[1] > fz[2] > 0.0
    assert fz[2] <= LIFT.floor + 1e-6  # the floor, or the share where it is below
    assert reference.wrenches_at(1.75)[0][0, 2] == 0.0


@pytest.mark.parametrize("boundary", [LIFT.boundaries[1], LIFT.boundaries[2], PLACE.boundaries[2]])
def test_x_star_and_u_star_are_continuous_at_the_switch(reference, boundary):
    """x* and the wrenches: over a 100 times narrower interval the change is about 100 times
    smaller (a jump would keep it). u* (central or one-sided differences of the contacts' rates,
    `fd_step` 1 ms) keeps a step of a few mm/s² there: the ramps' minimum-jerk law has a jerk
    that jumps at its ends, and the differences' truncation error differs on the two sides
    (measured 2.4-3.2e-3 m/s², against 0.06-0.07 m/s² of change over ±1 ms)."""
    def change(h):
        a, b = reference.sample(boundary - h), reference.sample(boundary + h)
        return (np.abs(a.x_star.as_array() - b.x_star.as_array()).max(), np.abs(a.u_star - b.u_star).max(),
                np.abs(a.wrenches_local - b.wrenches_local).max())

    (x_wide, _, w_wide), (x_narrow, u_narrow, w_narrow) = change(1e-3), change(1e-5)
    assert x_narrow < 0.1 * x_wide + 1e-9
    assert w_narrow < 0.1 * w_wide + 1e-9
    assert u_narrow < 5e-3


def test_the_reference_with_contact_events_is_feasible_and_the_foot_lands_on_its_site(reference):
    assert check_feasibility(reference).feasible
    s = reference.sample(PLACE.boundaries[2])
    p_rf = s.x_star.p_com + s.x_star.R @ s.x_star.p_c[0]
    # On its site, pressed by the floor force (10 N on 3e4 N/m).
    assert p_rf[:2] == pytest.approx(reference.model.rest_positions[0, :2], abs=1e-5)
    assert p_rf[2] - reference.model.rest_positions[0, 2] == pytest.approx(-PLACE.floor / 3e4, abs=1e-4)


def test_split_frames_rest_keeps_a_lightly_loaded_foot_from_rolling_away(gains):
    """In the deflected frames the split's feedback through the roll diverges near an unloaded
    foot (module docstring of MotionReference, measured 0.32 rad on the plant's stiffness)."""
    weak = [ReducedContact(nm, [0.02, y, 0.0], np.eye(3), 2.4e4, 900.0, [101.7, 317.7, 209.7],
                           [3.8, 11.9, 7.9], half_size=FOOT) for nm, y in (("RF", -0.1), ("LF", 0.1))]
    g = design_balance_force_controller(MASS, INERTIA, COM, np.eye(3), weak, wrench_weights=WEIGHTS)
    goal = point_toward(COM, LEFT_FOOT, 1.0)
    path = CoMKeyframePath.from_moves(COM, [CoMMove(goal, 1.0, 0.5, "over_left")], initial_hold=0.1)
    rolls = {}
    for frames in ("deflected", "rest"):
        ref = MotionReference.from_gains(g, path, wrench_weights=WEIGHTS, integration_step=0.001,
                                         split_frames=frames, settle_time=0.0)
        rolls[frames] = float(np.abs(ref.deflection(path.end_time).reshape(2, 6)[:, 3:6]).max())
    assert rolls["deflected"] > 0.05
    assert rolls["rest"] < 0.01


# --------------------------------------------------------------------------- the gains

def test_the_gains_equal_the_static_design_before_any_event(transition_gains, gains):
    assert np.abs(transition_gains.gain(0.0) - gains.K).max() < 1e-6 * np.abs(gains.K).max()


def test_the_gains_are_continuous_through_every_switch(transition_gains):
    ts = np.arange(0.0, transition_gains.reference.end_time, 0.001)
    K = np.stack([transition_gains.gain(t) for t in ts])
    jump = np.abs(np.diff(K, axis=0)).max()
    assert jump < 0.05 * np.abs(K).max()


def test_a_free_contact_has_the_free_task_and_no_lqr_columns(transition_gains):
    K = transition_gains.gain(2.0)
    free = free_contact_gain(2, 0, transition_gains.weights.w_diag, base_rotation=np.eye(3))
    assert np.array_equal(K[0:6, 0:6], free[0:6, 0:6]) and np.array_equal(K[0:6, 12:], free[0:6, 12:])
    assert np.abs(K[0:3, 6:12]).max() > 10.0  # the base's orientation on the foot's lever
    assert free[0, 0] == pytest.approx(100.0) and free[0, 3] == pytest.approx(20.0)  # the world error
    assert not np.any(K[6:12, 12:24])  # the stance foot's rows ignore the free foot
    assert free[0, 12] == pytest.approx(100.0 / (1.0 - transition_gains.weights.w_diag[12]))
    assert free[0, 18] == pytest.approx(20.0)


def test_embed_gain_places_the_sub_model_blocks():
    K_sub = np.arange(6 * 24, dtype=float).reshape(6, 24)
    K = embed_gain(K_sub, [1], 2)
    assert np.array_equal(K[6:12, 0:12], K_sub[:, 0:12]) and np.array_equal(K[6:12, 24:36], K_sub[:, 12:24])
    assert not np.any(K[0:6]) and not np.any(K[:, 12:24])


# --------------------------------------------------------------------------- the reference as a System

@pytest.fixture(scope="module")
def table(reference, transition_gains):
    from bfc_drake.bfc.motion.table import ReferenceTable

    return ReferenceTable(reference, transition_gains, step=0.005)


def _run_source(table, touch_at=None, offset=(0.0, 0.0, -0.002), until=3.6, timeout=0.5):
    """The source alone, its detector inputs fixed: RF touches down at `touch_at` (s of the
    simulation; None: never), its frame measured `offset` (m) from its reference there."""
    from pydrake.systems.analysis import Simulator

    from bfc_drake.systems.motion_reference_source import MotionReferenceSource

    source = MotionReferenceSource(table, period=0.005, touch_down_timeout=timeout,
                                   contact_names=["RF", "LF"])
    sim = Simulator(source)
    ctx = sim.get_mutable_context()
    planned = table.at(PLACE.touch_down_time)
    com_state = np.zeros(18)
    com_state[0:3] = planned.p_com
    com_state[6:15] = np.eye(3).ravel()
    contacts = np.zeros(36)
    contacts[0:3] = planned.p_c[0] + np.asarray(offset)
    contacts[18:21] = planned.p_c[1]
    source.GetInputPort("com_state").FixValue(ctx, com_state)
    source.GetInputPort("contact_states").FixValue(ctx, contacts)

    def detector(landed: bool, when: float):
        source.GetInputPort("in_contact").FixValue(ctx, [1.0 if landed else 0.0, 1.0])
        source.GetInputPort("touch_down_time").FixValue(ctx, [when, np.nan])

    detector(False, np.nan)
    sim.Initialize()
    if touch_at is not None:
        sim.AdvanceTo(touch_at)
        detector(True, touch_at)
    sim.AdvanceTo(until)
    return source, ctx


def test_the_reference_waits_at_the_approach_end_and_reports_a_missed_touch_down(table):
    source, ctx = _run_source(table, touch_at=None, until=3.6, timeout=0.5)
    tau = source.GetOutputPort("reference_time").Eval(ctx)[0]
    assert tau == pytest.approx(PLACE.touch_down_time - table.step)
    assert source.GetOutputPort("active_contacts").Eval(ctx)[0] == 0.0
    kinds = [e["kind"] for e in source.events(ctx)]
    assert kinds == ["waiting_for_touch_down", "touch_down_missed"]


def test_a_late_touch_down_restarts_the_reference_from_the_planned_one_at_the_measured_position(table):
    late = PLACE.touch_down_time + 0.3
    source, ctx = _run_source(table, touch_at=late, until=late + 0.05)
    tau = source.GetOutputPort("reference_time").Eval(ctx)[0]
    assert tau == pytest.approx(PLACE.touch_down_time + 0.05, abs=0.006)
    joined = [e for e in source.events(ctx) if e["kind"] == "contact_joined"]
    assert len(joined) == 1 and "after the planned one" in joined[0]["detail"]
    # The contact's reference moved by the measured offset (2 mm down, world), with the table's.
    x = source.GetOutputPort("reference_state").Eval(ctx)
    s = table.at(tau)
    assert x[18:21] - s.p_c[0] == pytest.approx(s.RT @ np.array([0.0, 0.0, -0.002]), abs=1e-9)


def test_an_early_touch_down_moves_the_reference_on_to_the_join(table):
    early = PLACE.start + 0.3  # mid-approach
    source, ctx = _run_source(table, touch_at=early, until=early + 0.02)
    tau = source.GetOutputPort("reference_time").Eval(ctx)[0]
    assert tau == pytest.approx(PLACE.touch_down_time + 0.02, abs=0.006)
    assert "before the planned one" in source.events(ctx)[0]["detail"]


def test_the_waits_of_two_contexts_are_their_own(table):
    source, ctx = _run_source(table, touch_at=None, until=3.0)
    other = source.CreateDefaultContext()
    assert other.get_discrete_state(0).value()[1] == 0.0  # not paused
    assert ctx.get_discrete_state(0).value()[1] == 1.0


def test_the_free_tasks_world_error_is_the_kinematics_to_first_order():
    """e_W = e_com + R* e_rel − S(ℓ) e_Ω (transition_gains' docstring) against the contact's world
    position, p_com + R p_rel, under small random errors: second-order residual only."""
    from bfc_drake.bfc.model import ReducedState, error, retract
    from bfc_drake.math.so3 import exp_so3, skew

    rng = np.random.default_rng(0)
    xs = ReducedState(COM, np.zeros(3), exp_so3([0.01, -0.02, 0.03]), np.zeros(3),
                      np.array([[0.0, -0.2, -0.78]]), np.eye(3)[None], np.zeros((1, 3)), np.zeros((1, 3)))
    lever = xs.R @ xs.p_c[0]
    for scale in (1e-4, 1e-5):
        dx = scale * rng.standard_normal(24)
        x = retract(xs, dx)
        e = error(x, xs)
        linear = e[0:3] + xs.R @ e[12:15] - skew(lever) @ e[6:9]
        exact = (x.p_com + x.R @ x.p_c[0]) - (xs.p_com + xs.R @ xs.p_c[0])
        assert np.abs(exact - linear).max() < 1e-3 * np.abs(exact).max()
    # The gain's rows carry it: K e for a pure base-orientation error is −ω² R*ᵀ S(ℓ) e_Ω.
    K = free_contact_gain(1, 0, np.zeros(24), base_rotation=xs.R, lever=lever)
    e = np.zeros(24)
    e[6:9] = [1e-3, -2e-3, 5e-4]
    assert K[0:3] @ e == pytest.approx(-100.0 * xs.R.T @ skew(lever) @ e[6:9])


# --------------------------------------------------------------------------- a contact that starts free

HAND = ContactEvent("place_hand", 0, "add", 0.5, travel=0.6, height=0.05, switch=0.1, ramp=0.4, load=0.2)
LIFT_HAND = ContactEvent("lift_hand", 0, "remove", 2.0, ramp=0.4, switch=0.1, height=0.05, travel=0.3)


def test_a_contact_whose_first_event_is_an_addition_starts_free_at_its_height():
    sch = ContactSchedule(2, [HAND, LIFT_HAND])
    assert sch.initially_free == {0: 0.05}
    start = sch.phase(0.0, 0)
    assert start.mode == "free" and start.offset == 0.05 and start.beta == 1.0
    assert sch.phase(HAND.start + 0.3, 0).mode == "approaching"
    # From its height to `seek` below the site.
    assert sch.phase(HAND.touch_down_time - EPS, 0).offset == pytest.approx(-HAND.seek, abs=1e-9)
    assert sch.peak_speed(HAND) == pytest.approx(1.875 * 0.055 / 0.6)


def test_a_held_load_is_the_contacts_share_from_its_join_to_its_removal():
    sch = ContactSchedule(2, [HAND, LIFT_HAND])
    loaded = sch.phase(1.8, 0)
    assert loaded.mode == "loaded" and loaded.target == 0.2 and loaded.prescribed
    assert sch.phase(HAND.boundaries[2] + 0.1, 0).target == 0.2  # loading toward it
    assert sch.phase(LIFT_HAND.start + 0.1, 0).target == 0.2  # unloading from it
    assert sch.phase(LIFT_HAND.end + 0.1, 0).target == 0.0  # free again


@pytest.fixture(scope="module")
def hand_reference(gains):
    """The first contact (RF of the test model) starts 5 cm up, is put down with 20 % of the
    weight held, and lifted again; the CoM still."""
    from bfc_drake.bfc.design import with_free_contacts

    com = COM + [0.0, 0.06, 0.0]  # over the left foot's sole, 40 mm from its centre
    path = CoMKeyframePath.from_moves(com, [CoMMove(com, 0.5, 2.6, "stay")], initial_hold=0.0)
    sub = design_balance_force_controller(MASS, INERTIA, com, np.eye(3), two_feet()[1:],
                                          wrench_weights=WEIGHTS)
    raised = two_feet()
    raised[0] = ReducedContact("RF", [0.02, -0.1, 0.05], np.eye(3), 3e4, 1e3, 400.0, 15.0, half_size=FOOT)
    full = with_free_contacts(sub, raised, {0: 0.05})
    ref = MotionReference.from_gains(full, path, schedule=ContactSchedule(2, [HAND, LIFT_HAND]),
                                     wrench_weights=WEIGHTS, integration_step=0.001, split_frames="rest",
                                     settle_time=0.2)
    return ref, full, sub


def test_with_free_contacts_embeds_the_loaded_design(hand_reference):
    _, full, sub = hand_reference
    assert full.model.rest_positions[0] == pytest.approx([0.02, -0.1, 0.0])  # its site, 5 cm below
    assert not np.any(full.K[0:6]) and not np.any(full.K[:, 12:24])
    assert np.array_equal(full.K[6:12, 24:36], sub.K[:, 12:24])
    assert np.array_equal(full.K[6:12, :12], sub.K[:, :12])
    assert full.Q.shape == (36, 36) and full.W.shape == (36,)


def test_the_held_load_is_carried_and_ramped(hand_reference):
    ref, _, _ = hand_reference
    weight = MASS * 9.81
    assert ref.wrenches_at(0.2)[0][0, 2] == 0.0  # in the air
    s = ref.sample(1.8)
    assert s.wrenches_local[0, 2] == pytest.approx(0.2 * weight, rel=1e-3)
    p_rf = s.x_star.p_com + s.x_star.R @ s.x_star.p_c[0]
    assert p_rf[2] == pytest.approx(-0.2 * weight / 3e4, abs=2e-4)  # on its site, pressed
    ramp = [ref.wrenches_at(t)[0][0, 2] for t in np.linspace(HAND.boundaries[2], HAND.boundaries[3], 6)]
    assert all(b >= a - 1e-9 for a, b in zip(ramp, ramp[1:], strict=False))
    assert check_feasibility(ref).feasible
