"""A `Scenario` built in Python is checked as a scenario file is (`config.api_checks`).

Each bad scenario, given to each public entry (`validate`, `build_diagram`,
`add_station`, `add_controller`, `run`), raises one `ScenarioError` (a `ValueError`)
whose one-line message names the field, before any work: no system added, no run
folder. Valid scenarios (every shipped file, the defaults, NumPy numbers, tuples and
arrays) pass unchanged, and the typed copy the values checks run on is the one Drake's
loader makes of a file. A second controller on one station is refused naming its
`actuation` input. No simulation: one station and controller, added once.
"""

import copy
import dataclasses as dc
import math

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

import bfc_drake
from bfc_drake.config import api_checks
from bfc_drake.config.api_checks import normalized, validate_scenario
from bfc_drake.config.errors import ScenarioError
from bfc_drake.config.loading import dump_scenario, finish_raw, load_scenario
from bfc_drake.config.motion import MotionConfig
from bfc_drake.config.schema import (
    BalanceForceConfig,
    HoldConfig,
    InitialConfig,
    PushConfig,
    Scenario,
    SensorNoiseConfig,
)
from bfc_drake.loop.controller import add_controller
from bfc_drake.loop.diagram import build_diagram
from bfc_drake.loop.simulate import run
from bfc_drake.loop.station import add_station
from bfc_drake.resources import SCENARIOS_DIR

SCENARIO_FILES = sorted(SCENARIOS_DIR.glob("*.yaml"))


def _edited(**fields):
    """A scenario built in Python: the defaults with `fields` (dotted paths) set on the object,
    as a script does (`scenario.contacts[0].stiffness = ...`)."""
    s = Scenario(record=False)
    for path, value in fields.items():
        *parents, last = path.split("__")
        node = s
        for part in parents:
            node = node[int(part)] if part.isdigit() else getattr(node, part)
        setattr(node, last, value)
    return s


# (id, scenario, the field named, a part of the message)
BAD = [
    ("time_step_a_string", lambda: Scenario(time_step="0.001"), "time_step",
     "expected a number, got '0.001'"),
    ("motion_a_dict", lambda: Scenario(motion={"contacts": []}), "motion",
     "expected a MotionConfig, got a dict"),
    ("duration_a_string", lambda: _edited(duration="0.2"), "duration", "expected a number, got '0.2'"),
    ("negative_stiffness", lambda: _edited(contacts__0__stiffness=-3.0e4), "contacts[0].stiffness",
     "must be positive"),
    ("com_of_two_numbers", lambda: _edited(initial__com=[0.02, 0.0]), "initial.com",
     "expected 3 numbers, got 2"),
    ("unknown_stabilizer_object", lambda: _edited(stabilizer=object()), "stabilizer",
     "expected one of HoldConfig, BalanceForceConfig, FeetDampingConfig"),
    ("stabilizer_a_dict", lambda: _edited(stabilizer={"kp": 400.0}), "stabilizer", "got a dict"),
    ("block_of_another_class", lambda: _edited(plant=HoldConfig()), "plant",
     "expected a PlantConfig, got a HoldConfig"),
    ("bool_for_a_number", lambda: _edited(duration=True), "duration", "expected a number, got True"),
    ("float_for_an_integer", lambda: _edited(sensor_noise__seed=1.5), "sensor_noise.seed",
     "expected an integer, got 1.5"),
    ("int_for_a_bool", lambda: _edited(record=1), "record", "expected true or false, got 1"),
    ("nan", lambda: _edited(sensor_noise__force_std=math.nan), "sensor_noise.force_std",
     "must be finite, got nan"),
    ("two_d_array", lambda: _edited(contacts__0__position=np.zeros((3, 1))), "contacts[0].position",
     "got a 2-D array of shape (3, 1)"),
    ("string_for_a_list", lambda: _edited(initial__com="0 0 0.8"), "initial.com",
     "expected a list, got '0 0 0.8'"),
    ("misspelt_field", lambda: _edited(time_stpe=0.002), "time_stpe", "unknown field of Scenario"),
    ("negative_int_gain", lambda: _edited(stabilizer=HoldConfig(kp=-400)), "stabilizer.kp",
     "must be non-negative, got -400.0"),
    ("unknown_push_body", lambda: _edited(pushes=[PushConfig(body="tail")]), "pushes[0].body",
     "unknown body 'tail'"),
    ("motion_under_hold", lambda: _edited(motion=MotionConfig()), "motion",
     "a moving reference is followed by the balance-force controller"),
]


@pytest.fixture(scope="module")
def composed():
    """A builder with one station and its controller (not built): the most this module builds."""
    builder = DiagramBuilder()
    scenario = Scenario(record=False)
    station = add_station(builder, scenario)
    add_controller(builder, station, scenario)
    return builder, station, scenario


def _call_validate(s, composed, tmp_path):
    validate_scenario(s)


def _call_build_diagram(s, composed, tmp_path):
    build_diagram(s)


def _call_add_station(s, composed, tmp_path):
    builder = DiagramBuilder()
    try:
        add_station(builder, s)
    finally:
        assert builder.GetSystems() == []  # refused before anything was added


def _call_add_controller(s, composed, tmp_path):
    builder, station, _ = composed
    before = len(builder.GetSystems())
    try:
        add_controller(builder, station, s)
    finally:
        assert len(builder.GetSystems()) == before


def _call_run(s, composed, tmp_path):
    out = tmp_path / "run"
    try:
        run(s, out, progress=False)
    finally:
        assert not out.exists()  # no run folder


ENTRIES = {"validate": _call_validate, "build_diagram": _call_build_diagram,
           "add_station": _call_add_station, "add_controller": _call_add_controller, "run": _call_run}


@pytest.mark.parametrize("entry", list(ENTRIES))
@pytest.mark.parametrize(("make", "field", "what"), [case[1:] for case in BAD], ids=[c[0] for c in BAD])
def test_a_bad_scenario_is_refused_naming_its_field(make, field, what, entry, composed, tmp_path):
    scenario = make()
    with pytest.raises(ValueError) as caught:  # what a script's `except ValueError` catches
        ENTRIES[entry](scenario, composed, tmp_path)
    assert caught.type is ScenarioError
    message = str(caught.value)
    assert "\n" not in message
    assert message.startswith(f"Scenario 'stand_two_feet': field '{field}': "), message
    assert what in message, message


@pytest.mark.parametrize("entry", list(ENTRIES))
def test_what_is_no_scenario_is_refused(entry, composed, tmp_path):
    with pytest.raises(ScenarioError, match=r"^Scenario: the top level: expected a Scenario, got a dict$"):
        ENTRIES[entry]({"time_step": 0.001}, composed, tmp_path)


def test_a_second_controller_on_one_station_is_refused(composed):
    builder, station, scenario = composed
    before = len(builder.GetSystems())
    with pytest.raises(ValueError, match=r"station 'station': its 'actuation' input already has a "):
        add_controller(builder, station, scenario)
    assert len(builder.GetSystems()) == before


def test_a_second_station_in_one_builder_is_refused(composed):
    builder, _, scenario = composed
    before = len(builder.GetSystems())
    with pytest.raises(ValueError, match=r"this builder already has a system named 'station'"):
        add_station(builder, scenario)
    assert len(builder.GetSystems()) == before


def test_a_controller_in_another_builder_is_refused(composed):
    _, station, scenario = composed
    builder = DiagramBuilder()
    with pytest.raises(ValueError, match=r"station 'station' is not in this builder"):
        add_controller(builder, station, scenario)
    assert builder.GetSystems() == []


# (id, scenario) a file could hold: NumPy numbers, ints, tuples and arrays are accepted
ACCEPTED = [
    ("numpy_float64", lambda: _edited(contacts__0__stiffness=np.float64(2.5e4))),
    ("numpy_float32", lambda: _edited(contacts__1__friction=np.float32(0.5))),
    ("int_in_a_float_field", lambda: _edited(duration=2)),
    ("numpy_int", lambda: _edited(sensor_noise=SensorNoiseConfig(seed=np.int64(7)))),
    ("numpy_bool", lambda: _edited(initial__preload=np.bool_(False))),
    ("tuple", lambda: _edited(initial=InitialConfig(com=(0.02, 0.0, 0.78)))),
    ("array", lambda: _edited(pushes=[PushConfig(force=np.array([50.0, 0.0, 0.0]))])),
    ("union_member", lambda: _edited(stabilizer=BalanceForceConfig(q_com=np.array([1e4, 1, 3e4, 1])))),
]


@pytest.mark.parametrize("make", [c[1] for c in ACCEPTED], ids=[c[0] for c in ACCEPTED])
def test_numbers_and_sequences_a_file_could_hold_are_accepted_unchanged(make):
    scenario = make()
    before = copy.deepcopy(scenario)
    validate_scenario(scenario)
    assert _same(scenario, before)  # not modified, not even converted


@pytest.mark.parametrize("path", [None, *SCENARIO_FILES], ids=lambda p: "defaults" if p is None else p.stem)
def test_every_valid_scenario_passes_unchanged(path):
    scenario = Scenario() if path is None else load_scenario(path)
    before = dump_scenario(scenario)
    validate_scenario(scenario)
    assert dump_scenario(scenario) == before
    assert normalized(scenario) == scenario and dump_scenario(normalized(scenario)) == before


def test_the_typed_copy_is_what_drakes_loader_makes_of_the_tree():
    """`normalized` stands in for the file path's `yaml_load_typed`: the same scenario, of the
    same Python types, on a tree of ints, NumPy numbers, tuples and arrays."""
    scenario = _edited(duration=2, contacts__0__stiffness=np.float64(2.5e4), initial__com=(0.02, 0, 0.78),
                       pushes=[PushConfig(force=np.array([50.0, 0.0, 0.0]))],
                       stabilizer=BalanceForceConfig(p_contact=np.float32(2.0)),
                       sensor_noise=SensorNoiseConfig(seed=np.int64(7)))
    raw = api_checks._raw(scenario, Scenario, "", pytest.fail)
    drake = finish_raw(raw, "<tree>")
    ours = normalized(scenario)
    assert _same(ours, drake) and dump_scenario(ours) == dump_scenario(drake)
    assert type(ours.duration) is float and type(ours.initial.com) is list


def test_the_package_exports_the_check():
    assert bfc_drake.validate is validate_scenario
    assert bfc_drake.ScenarioError is ScenarioError and issubclass(ScenarioError, ValueError)


def test_a_label_starts_the_message():
    with pytest.raises(ScenarioError, match=r"^my_script\.py: field 'contacts\[0\]\.stiffness': must be "):
        validate_scenario(_edited(contacts__0__stiffness=0.0), label="my_script.py")


def _same(a, b) -> bool:
    """Equal values of the same Python types, field by field (arrays elementwise)."""
    if type(a) is not type(b):
        return False
    if dc.is_dataclass(a):
        return all(_same(getattr(a, f.name), getattr(b, f.name)) for f in dc.fields(a))
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and np.array_equal(a, b)
    return a == b or (a != a and b != b)
