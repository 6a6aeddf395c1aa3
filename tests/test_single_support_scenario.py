"""Contacts removed and added in the loop: the `motion.contacts` events, their checks, and
scenario (f)'s single support closed-loop."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bfc_drake import cli
from bfc_drake.config.loading import load_scenario
from bfc_drake.loop.metrics import verdict_key

ROOT = Path(__file__).resolve().parents[1]
F = str(ROOT / "scenarios" / "f_single_support.yaml")


def test_the_single_support_block_loads_with_its_two_events():
    s = load_scenario(F)
    assert [(e.name, e.contact, e.action) for e in s.motion.contacts] == [
        ("lift_right", "RF", "remove"), ("place_right", "RF", "add")]
    assert s.motion.contacts[0].height == 0.03


EVENT_CASES = [
    ("unknown_contact", ["motion.contacts[0].contact=RH"],
     "field 'motion.contacts[0].contact': unknown contact 'RH': the scenario's contacts are ['RF', 'LF']"),
    ("unknown_action", ["motion.contacts[0].action=jump"],
     "field 'motion.contacts[0].action': unknown action 'jump', allowed: ['remove', 'add']"),
    ("removed_twice", ["motion.contacts[1].action=remove"],
     "field 'motion.contacts[1].action': event 'place_right' removes contact RF, which is already removed"),
    ("starts_free_off_balance", ["motion.contacts[0].action=add"],
     "field 'initial.com': the initial CoM is 35.0 mm outside the support polygon of the contacts that "
     "start loaded (['LF']; ['RF'] start free)"),
    ("the_last_contact", ["motion.contacts[1]={name: lift_left, contact: LF, action: remove, at: 5.9, "
                          "ramp: 0.2, switch: 0.02, travel: 0.1}"],
     "field 'motion.contacts[1].contact': event 'lift_left' removes LF, the last contact that carries the "
     "robot"),
    ("outside_the_polygon_left", ["motion.contacts[0].contact=LF", "motion.contacts[1].contact=LF"],
     "field 'motion.contacts[0].contact': event 'lift_right' removes LF with the CoM 130.0 mm outside the "
     "support polygon of the contacts left (['RF']): nothing carries the robot"),
    ("while_the_com_moves", ["motion.contacts[0].at=3.0"],
     "field 'motion.contacts[0].at': the CoM moves 2.6 mm while event 'lift_right' runs ([3, 4.6] s): a "
     "contact transition needs the CoM at rest (a keyframe's hold)"),
    ("overlap", ["motion.contacts[1].at=5.0"],
     "field 'motion.contacts[1].at': event 'place_right' starts at 5 s, before 'lift_right' ends (5.2 s): "
     "one contact transition at a time"),
    ("too_fast", ["motion.contacts[1].travel=0.5"],
     "field 'motion.contacts[1].travel': event 'place_right' comes down at 0.150 m/s at its peak, faster "
     "than 0.1 m/s: a longer travel"),
    ("too_high", ["motion.contacts[0].height=0.5"],
     "field 'motion.contacts[0].height': must lie in [0.0, 0.15], got 0.5"),
    ("no_name", ["motion.contacts[0].name=''"],
     "field 'motion.contacts[0].name': every contact event needs a name (the run's events and errors "
     "name it)"),
    ("a_keyframes_name", ["motion.contacts[0].name=back"],
     "field 'motion.contacts[0].name': the name 'back' is used twice (events and keyframes share names)"),
    ("hysteresis", ["motion.touch_down.release_force=50.0"],
     "field 'motion.touch_down.release_force': must lie in [0, touch_force = 10.0), got 50.0"),
    ("after_the_run", ["duration=9.0", "motion.keyframes=[{name: over, toward: LF, fraction: 0.95, "
                                       "duration: 3.0, hold: 5.0}]"],
     "field 'motion.contacts[1].at': event 'place_right' ends at 9.9 s, after the run's duration (9 s)"),
]


@pytest.mark.parametrize("case", EVENT_CASES, ids=[c[0] for c in EVENT_CASES])
def test_a_bad_contact_event_is_refused_by_name_before_any_simulation(case, tmp_path, capsys):
    _, overrides, words = case
    argv = ["run", F, "--no-record", "--out", str(tmp_path / "out")]
    for item in overrides:
        argv += ["--set", item]
    code = cli.main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert [line for line in err.splitlines() if line.startswith("error:")] == [f"error: {F}: {words}"], err
    assert "Traceback" not in err and not (tmp_path / "out").exists()


# --------------------------------------------------------------------------- scenario (f), closed loop

@pytest.fixture(scope="module")
def single_support(tmp_path_factory):
    out = tmp_path_factory.mktemp("f") / "run"
    code = cli.main(["run", F, "--no-record", "--out", str(out)])
    metrics = json.loads((out / "metrics.json").read_text())
    return code, metrics, np.load(out / "log.npz")


def test_f_stands_through_the_lift_and_the_touch_down(single_support):
    code, m, _ = single_support
    assert not m["fell"] and m["completed"], m["fall_reason"]
    events = {e["kind"]: e for e in m["events"]}
    # The foot left (the detector's lift-off) and came back (its touch-down, the reference's join).
    assert "lift_off" in events and "touch_down" in events and "contact_joined" in events
    assert "touch_down_missed" not in events
    add = m["motion"]["contact_events"][1]
    assert add["joined_s"] is not None and abs(add["joined_s"] - add["planned_touch_down_s"]) < 0.5


def test_f_single_support_lasts_and_keeps_the_cop_inside(single_support):
    _, m, log = single_support
    ss = m["motion"]["single_support"]
    assert ss["contact"] == "LF" and ss["duration_s"] > 2.0
    assert ss["cop_margin_min_m"] >= 0.010
    # The right foot was in the air: 3 cm above its site at the middle of the hold.
    active = log["active_contacts"]
    assert active[:, 0].min() == 0.0 and active[-1, 0] == 1.0


def test_f_com_error(single_support):
    _, m, _ = single_support
    assert m["motion"]["com_error_max_m"] <= 0.010


def test_f_no_contact_slides_after_its_touch_down(single_support):
    """The put-back foot stays where it landed (≤ 1 mm since its join), the stance foot where
    it started; neither reaches its friction limit while in the model."""
    _, m, _ = single_support
    add = m["motion"]["contact_events"][1]
    assert add["slip_since_join_max_m"] <= 0.001
    assert m["contacts"]["LF"]["slip_final_m"] <= 0.001
    assert not any(c["slid"] for c in m["contacts"].values())


def test_f_friction_ratio_within_the_target(single_support):
    """Every contact's friction ratio ≤ 0.7 while in the model (measured: RF 0.511, LF 0.149;
    0.697 with the regulator's CoP regions 2 cm inside the soles)."""
    _, m, _ = single_support
    assert all(c["friction_ratio_max"] <= 0.7 for c in m["contacts"].values())


def test_f_every_contact_ends_within_1_mm_of_its_initial_point(single_support):
    """Measured: RF 0.87 mm, LF 0.05 mm. The right foot lands 1.2 mm from where it left (the
    free-contact task's tracking error at the touch-down) and slides 0.57 mm during its join,
    in this run back toward its initial point (docs/results/scenario_f.md)."""
    _, m, _ = single_support
    assert all(c["slip_final_m"] < 0.001 for c in m["contacts"].values())


def test_f_verdict_is_stood(single_support):
    _, m, _ = single_support
    assert verdict_key(m) == "stood"
