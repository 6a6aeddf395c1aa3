"""Bad scenario input of the config side, refused by name before any simulation.

Type tags on typed blocks (a block's own tag is accepted, another refused), work whose
cost grows with a value (the constrained BFC's horizon and QP size, plant steps, list
lengths), stances no posture can take (the model's reach, the inverse kinematics), and
`base:` (scenario variants). Each refusal: exit 2, exactly one `error:` line on stderr,
compared whole, no traceback, no run folder. The command line runs in-process.
"""

import dataclasses as dc
import typing
from pathlib import Path

import numpy as np
import pytest

from bfc_drake import cli
from bfc_drake.config.errors import ScenarioError
from bfc_drake.config.loading import dump_scenario, load_scenario
from bfc_drake.config.schema import Scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
STAND = str(SCENARIOS / "stand_two_feet.yaml")
BFC = str(SCENARIOS / "a_two_feet_push.yaml")
CONSTRAINED = str(SCENARIOS / "a_two_feet_push_constrained.yaml")
TABLE_CONSTRAINED = str(SCENARIOS / "b_four_table_push_constrained.yaml")

# Files written into the test's folder: name -> text. `{a}`: the path of scenario (a).
FILES = {
    "tag_wrong.yaml": "name: x\nplant: !QpConfig {}\n",
    "tag_top.yaml": "--- !QpConfig\nname: x\n",
    "tag_union_foreign.yaml": "name: x\nstabilizer: !PlantConfig {}\n",
    "base_missing.yaml": "base: nowhere.yaml\nname: v\n",
    "base_self.yaml": "base: base_self.yaml\nname: v\n",
    "base_cycle_1.yaml": "base: base_cycle_2.yaml\nname: c1\n",
    "base_cycle_2.yaml": "base: base_cycle_1.yaml\nname: c2\n",
    "base_invalid_base.yaml": "name: b\nduration: fast\n",
    "base_invalid.yaml": "base: base_invalid_base.yaml\nname: v\n",
    "base_number.yaml": "base: 3\nname: v\n",
    "base_empty.yaml": "base: ''\nname: v\n",
    "base_list.yaml": "base: [a.yaml]\nname: v\n",
    "base_folder.yaml": "base: .\nname: v\n",
    "base_no_name.yaml": "base: {a}\nduration: 0.5\n",
    "base_twice.yaml": "base: {a}\nname: v\nbase: {a}\n",
    "base_wrong_tag.yaml": "base: {a}\nname: v\nplant: !QpConfig {}\n",
    "base_bad_field.yaml": "base: {a}\nname: v\nmodel_error: {stifness: 0.5}\n",
    "depth_0.yaml": "name: d0\n",
    "robot_unknown.yaml": "name: x\nrobot: {preset: nao}\n",
    **{f"depth_{i}.yaml": f"base: depth_{i - 1}.yaml\nname: d{i}\n" for i in range(1, 6)},
}

CP = "control period"
# (id, scenario (a path or a FILES name), --set overrides, the error line after
# "error: <scenario>: "; `{tmp}` is the test's folder).
CASES = [
    # -- type tags
    ("tag_wrong_in_file", "tag_wrong.yaml", [],
     "field 'plant': unexpected type tag: tag '!QpConfig' not allowed here; expected !PlantConfig"),
    ("tag_wrong_set", STAND, ["internal_forces=!PlantConfig {}"],
     "field 'internal_forces': unexpected type tag: tag '!PlantConfig' not allowed here; expected "
     "!InternalForceConfig"),
    ("tag_wrong_list_item", STAND, ["contacts[0]=!PushConfig {}"],
     "field 'contacts[0]': unexpected type tag: tag '!PushConfig' not allowed here; expected !ContactConfig"),
    ("tag_wrong_nested_bfc", STAND, ["stabilizer=!ConstrainedBalanceForceConfig {bfc: !HoldConfig {}}"],
     "field 'stabilizer.bfc': unexpected type tag: tag '!HoldConfig' not allowed here; expected "
     "!BalanceForceConfig"),
    ("tag_on_number", STAND, ["duration=!PlantConfig {}"],
     "field 'duration': unexpected type tag: tag '!PlantConfig' not allowed here; expected a number"),
    ("tag_on_list", STAND, ["initial.com=!InitialConfig {}"],
     "field 'initial.com': unexpected type tag: tag '!InitialConfig' not allowed here; expected a list"),
    ("tag_on_top_level", "tag_top.yaml", [],
     "the top level: unexpected type tag: tag '!QpConfig' not allowed here; expected !Scenario"),
    ("tag_union_foreign", "tag_union_foreign.yaml", [],
     "field 'stabilizer': unknown type tag !PlantConfig; expected one of !HoldConfig, "
     "!BalanceForceConfig, !FeetDampingConfig, !ConstrainedBalanceForceConfig, !HorizonBalanceForceConfig"),
    # -- the robot
    ("robot_preset_unknown_in_file", "robot_unknown.yaml", [],
     "field 'robot.preset': unknown robot preset 'nao', allowed: ['g1', 'humanoid', 'jvrc1', 'talos'] "
     "(the files of bfc_drake/robots/)"),
    ("robot_preset_unknown_set", STAND, ["robot.preset=atlas"],
     "field 'robot.preset': unknown robot preset 'atlas', allowed: ['g1', 'humanoid', 'jvrc1', 'talos'] "
     "(the files of bfc_drake/robots/)"),
    ("robot_preset_a_path", STAND, ["robot.preset=../models/humanoid"],
     "field 'robot.preset': unknown robot preset '../models/humanoid', allowed: ['g1', 'humanoid', "
     "'jvrc1', 'talos'] (the files of bfc_drake/robots/)"),
    ("robot_preset_number", STAND, ["robot.preset=3"], "field 'robot.preset': expected a string, got 3"),
    ("robot_unknown_field", STAND, ["robot.model=g1.urdf"],
     "field 'robot.model': unknown field (allowed: ['file', 'preset'])"),
    # -- work that grows with a value
    ("horizon_1e6", CONSTRAINED, ["stabilizer.horizon=1e6"],
     f"field 'stabilizer.horizon': must be at most 10000 {CP}s (10 s at control_period 0.001 s; the "
     "prediction is built one period at a time), got 1000000.0 (1e+09 periods)"),
    ("horizon_just_over", CONSTRAINED, ["stabilizer.horizon=10.001"],
     f"field 'stabilizer.horizon': must be at most 10000 {CP}s (10 s at control_period 0.001 s; the "
     "prediction is built one period at a time), got 10.001 (10001 periods)"),
    ("horizon_scales_with_period", CONSTRAINED, ["time_step=1e-5", "control_period=1e-5",
                                                 "stabilizer.horizon=0.2"],
     f"field 'stabilizer.horizon': must be at most 10000 {CP}s (0.1 s at control_period 1e-05 s; the "
     "prediction is built one period at a time), got 0.2 (20000 periods)"),
    ("horizon_points_huge", CONSTRAINED, ["stabilizer.horizon_points=1000000000000"],
     "field 'stabilizer.horizon_points': must lie in [1, 10000] (the prediction times are rounded to "
     "control periods, at most 10000 in a horizon), got 1000000000000"),
    ("qp_rows", CONSTRAINED, ["stabilizer.horizon=0.5", "stabilizer.horizon_points=193"],
     "field 'stabilizer.horizon_points': gives a constraint QP of 5018 rows (193 points × 2 contacts × "
     "13 rows); at most 5000 keep a control tick within about 1 ms, got 193"),
    ("qp_rows_four_contacts", TABLE_CONSTRAINED, ["stabilizer.horizon=0.5", "stabilizer.horizon_points=97"],
     "field 'stabilizer.horizon_points': gives a constraint QP of 5044 rows (97 points × 4 contacts × "
     "13 rows); at most 5000 keep a control tick within about 1 ms, got 97"),
    ("qp_rows_relaxed", CONSTRAINED, ["stabilizer.soft_weight=10", "stabilizer.horizon=0.05",
                                      "stabilizer.horizon_points=10"],
     "field 'stabilizer.horizon_points': gives a relaxed constraint QP of 260 rows (10 points × 2 "
     "contacts × 13 rows); at most 256 keep a control tick within about 1 ms, got 10"),
    ("friction_facets", CONSTRAINED, ["stabilizer.friction_facets=65"],
     "field 'stabilizer.friction_facets': must lie in [3, 64] (64 facets are within 0.12 % of the "
     "cone; each adds a QP row a contact and point), got 65"),
    ("friction_facets_huge", CONSTRAINED, ["stabilizer.friction_facets=1000000000"],
     "field 'stabilizer.friction_facets': must lie in [3, 64] (64 facets are within 0.12 % of the "
     "cone; each adds a QP row a contact and point), got 1000000000"),
    ("plant_steps", STAND, ["time_step=1e-5", "control_period=1e-5", "duration=36.1"],
     "field 'duration': must be at most 3.6e+06 plant steps (36 s at time_step 1e-05 s), got 36.1 s "
     "(3.61e+06 steps)"),
    ("supports_many", STAND, ["supports=[" + ", ".join(
        ["{name: floor}"] + [f"{{name: f{i}, position: [0, 0, {i}]}}" for i in range(16)]) + "]"],
     "field 'supports': at most 16 supports (each is a body of the plant), got 17"),
    ("pushes_many", STAND, ["pushes=[" + ", ".join(["{start: 0.1}"] * 101) + "]"],
     "field 'pushes': at most 100 pushes (each is looked at in every plant step), got 101"),
    # -- stances no posture can take (the model's reach)
    ("com_3m_away", STAND, ["initial.com[0]=3"],
     "field 'initial.com': the CoM target [3.0, 0.0, 0.78] is 3.082 m from contact RF (contacts[0]), "
     "beyond the 1.124 m the robot reaches from it (the mass-weighted length of the chains from that "
     "contact frame to every body's CoM, models/humanoid.sdf)"),
    ("com_too_high", STAND, ["initial.com[2]=2"],
     "field 'initial.com': the CoM target [0.02, 0.0, 2.0] is 2.002 m from contact RF (contacts[0]), "
     "beyond the 1.124 m the robot reaches from it (the mass-weighted length of the chains from that "
     "contact frame to every body's CoM, models/humanoid.sdf)"),
    ("com_1e308", STAND, ["initial.com=[1e308, 1e308, 1e308]"],
     "field 'initial.com': the CoM target [1e+308, 1e+308, 1e+308] is inf m from contact RF (contacts[0]), "
     "beyond the 1.124 m the robot reaches from it (the mass-weighted length of the chains from that "
     "contact frame to every body's CoM, models/humanoid.sdf)"),
    ("feet_too_far_apart", STAND, ["contacts[1].position=[0.02, 1.9, 0]"],
     "field 'contacts[1].position': contact LF is 2.000 m from RF (contacts[0]), beyond the 1.805 m the "
     "limbs reach between them (the kinematic chain from one contact frame to the other, "
     "models/humanoid.sdf)"),
    ("stiffness_1e-300", STAND, ["contacts[0].stiffness=1e-300"],
     "field 'contacts[0].stiffness': too soft to carry the robot: its static deflection under the "
     "robot's weight, 377.7 N / 1e-300 N/m = 3.78e+302 m, puts contact RF's target beyond the 1.124 m "
     "its limb reaches from the CoM target"),
    ("stiffness_subnormal", STAND, ["contacts[1].stiffness=5e-324"],
     "field 'contacts[1].stiffness': too soft to carry the robot: its static deflection under the "
     "robot's weight, 377.7 N / 4.94066e-324 N/m = inf m, puts contact LF's target beyond the 1.124 m "
     "its limb reaches from the CoM target"),
    ("stiffness_1000", STAND, ["contacts[0].stiffness=1000"],
     "field 'contacts[0].stiffness': too soft to carry the robot: its static deflection under the "
     "robot's weight, 377.7 N / 1000 N/m = 0.378 m, puts contact RF's target beyond the 1.124 m its "
     "limb reaches from the CoM target"),
    # -- base: (variants)
    ("base_missing", "base_missing.yaml", [], "field 'base': {tmp}/nowhere.yaml: file not found"),
    ("base_self", "base_self.yaml", [], "field 'base': a cycle of bases: base_self.yaml -> base_self.yaml"),
    ("base_cycle", "base_cycle_1.yaml", [],
     "field 'base': {tmp}/base_cycle_2.yaml is not a valid scenario: field 'base': a cycle of bases: "
     "base_cycle_1.yaml -> base_cycle_2.yaml -> base_cycle_1.yaml"),
    ("base_invalid", "base_invalid.yaml", [],
     "field 'base': {tmp}/base_invalid_base.yaml is not a valid scenario: field 'duration': expected a "
     "number, got 'fast'"),
    ("base_number", "base_number.yaml", [],
     "field 'base': expected the path of a scenario file (relative to this file's folder), got 3"),
    ("base_empty", "base_empty.yaml", [],
     "field 'base': expected the path of a scenario file (relative to this file's folder), got ''"),
    ("base_list", "base_list.yaml", [],
     "field 'base': expected the path of a scenario file (relative to this file's folder), got ['a.yaml']"),
    ("base_folder", "base_folder.yaml", [], "field 'base': {tmp} is a folder, not a scenario file"),
    ("base_no_name", "base_no_name.yaml", [],
     "field 'name': a scenario with a base gives its own name (it would take its base's, and its run "
     "folder)"),
    ("base_twice", "base_twice.yaml", [], "field 'base': key given twice (line 3, column 1; first at line 1, "
     "column 1)"),
    ("base_too_deep", "depth_5.yaml", [],
     "field 'base': {tmp}/depth_4.yaml is not a valid scenario: field 'base': {tmp}/depth_3.yaml is not a "
     "valid scenario: field 'base': {tmp}/depth_2.yaml is not a valid scenario: field 'base': "
     "{tmp}/depth_1.yaml is not a valid scenario: field 'base': bases nested deeper than 4 levels "
     "(depth_5.yaml -> depth_4.yaml -> depth_3.yaml -> depth_2.yaml -> depth_1.yaml -> depth_0.yaml)"),
    ("base_set", str(SCENARIOS / "a_two_feet_push_k50.yaml"), ["base=a_two_feet_push.yaml"],
     "field 'base': a file's base applies in the scenario file, not with --set"),
    ("base_variant_wrong_tag", "base_wrong_tag.yaml", [],
     "field 'plant': unexpected type tag: tag '!QpConfig' not allowed here; expected !PlantConfig"),
    ("base_variant_bad_field", "base_bad_field.yaml", [],
     "field 'model_error.stifness': unknown field (allowed: ['damping', 'rotational_damping', "
     "'rotational_stiffness', 'stiffness'])"),
]


def _write_files(folder: Path) -> None:
    for name, text in FILES.items():
        (folder / name).write_text(text.replace("{a}", BFC))


def _main(capsys, argv):
    code = cli.main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_cases_are_distinct():
    assert len({c[0] for c in CASES}) == len(CASES)
    assert len({(c[1], tuple(c[2])) for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_config_is_refused_by_name(case, tmp_path, capsys, monkeypatch):
    name, scenario, overrides, words = case
    monkeypatch.chdir(tmp_path)
    _write_files(tmp_path)
    if scenario in FILES:
        scenario = str(tmp_path / scenario)
    argv = ["run", scenario, "--no-record", "--out", tmp_path / "out"]
    for item in overrides:
        argv += ["--set", item]
    code, out, err = _main(capsys, argv)
    assert code == 2, (out, err)
    lines = [line for line in err.splitlines() if line.startswith("error:")]
    assert lines == [f"error: {scenario}: {words.replace('{tmp}', str(tmp_path))}"], err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists(), "bad input must not start a run"


# --------------------------------------------------------------------------- type tags

def _typed_blocks():
    """(field, dataclass) of every typed block of the scenario, a list's items as `field[0]`."""
    out = []
    for f in dc.fields(Scenario):
        t = typing.get_type_hints(Scenario)[f.name]
        if dc.is_dataclass(t):
            out.append((f.name, t))
        elif typing.get_origin(t) is list and dc.is_dataclass(typing.get_args(t)[0]):
            out.append((f"{f.name}[0]", typing.get_args(t)[0]))
        elif typing.get_origin(t) is typing.Union:
            out += [(f.name, m) for m in typing.get_args(t) if m is not type(None)]
    return out


def test_every_typed_block_is_covered():
    names = {field for field, _ in _typed_blocks()}
    assert names == {"robot", "plant", "supports[0]", "contacts[0]", "initial", "model_error", "pushes[0]",
                     "sensor_noise", "estimation", "stabilizer", "baseline", "qp", "torque",
                     "internal_forces", "split_load", "monitor", "motion"}


def _tag_every_block(node, annotation):
    """A raw scenario tree with every block tagged with its own type (`yaml.dump`-able)."""
    from bfc_drake.config.loading import _Tagged
    from bfc_drake.config.tags import _node_class

    if isinstance(node, dict):
        cls = _node_class(annotation, node)
        hints = typing.get_type_hints(cls)
        return _Tagged(cls.__name__, {k: _tag_every_block(v, hints[k]) for k, v in node.items()})
    if isinstance(node, list):
        return [_tag_every_block(v, typing.get_args(annotation)[0]) for v in node]
    return node


@pytest.mark.parametrize("path", [CONSTRAINED, str(SCENARIOS / "b_four_table_push.yaml"),
                                  str(SCENARIOS / "d_weight_shift.yaml")],
                         ids=["a_constrained", "b", "d_motion"])
def test_own_tags_in_a_file_change_nothing(tmp_path, path):
    """Every block of a resolved scenario tagged with its own type: the same Scenario."""
    import yaml

    from bfc_drake.config.tags import _Loader

    plain = load_scenario(path)
    raw = yaml.load(dump_scenario(plain), Loader=_Loader)
    tagged = yaml.dump(_tag_every_block(raw, Scenario), sort_keys=False)
    for field, cls in _typed_blocks():
        value = getattr(plain, field.split("[")[0])
        if field != "stabilizer" and value is not None and value != []:  # (d): a motion, no push
            assert f"{field.split('[')[0]}: !{cls.__name__}" in tagged or f"- !{cls.__name__}" in tagged
    assert tagged.startswith("!Scenario") and "!PlantConfig" in tagged
    if "Constrained" in tagged:
        assert "bfc: !BalanceForceConfig" in tagged
    (tmp_path / "tagged.yaml").write_text(tagged)
    assert load_scenario(tmp_path / "tagged.yaml") == plain


@pytest.mark.parametrize("field, cls", _typed_blocks(), ids=[f"{f}:{c.__name__}" for f, c in _typed_blocks()])
def test_own_tag_through_set(field, cls):
    """`--set field=!Type {...}` equals `--set field={...}` for every block and Union member."""
    body = {"contacts[0]": "{name: RF, position: [0.02, -0.1, 0.0]}", "supports[0]": "{name: floor}",
            "pushes[0]": "{force: [1.0, 0.0, 0.0]}",
            "motion": "{keyframes: [{name: k, duration: 1.0}]}"}.get(field, "{}")
    base = {"pushes": ["pushes=[{}]"], "motion": ["stabilizer=!BalanceForceConfig {}"]}.get(
        field.split("[")[0], [])
    tagged = load_scenario(STAND, [*base, f"{field}=!{cls.__name__} {body}"])
    if field == "stabilizer":
        assert type(tagged.stabilizer) is cls
        return
    assert tagged == load_scenario(STAND, [*base, f"{field}={body}"])


def test_own_tags_nested_in_the_constrained_stabilizer(tmp_path):
    text = ("name: x\nstabilizer: !ConstrainedBalanceForceConfig\n  horizon: 0.05\n"
            "  bfc: !BalanceForceConfig {p_contact: 2.0}\nplant: !PlantConfig {friction_model: regularized}\n"
            "internal_forces: !InternalForceConfig {mode: regulated}\n")
    (tmp_path / "x.yaml").write_text(text)
    s = load_scenario(tmp_path / "x.yaml")
    assert s.stabilizer.bfc.p_contact == 2.0 and s.stabilizer.horizon == 0.05
    assert s.plant.friction_model == "regularized" and s.internal_forces.mode == "regulated"


# --------------------------------------------------------------------------- bounds

@pytest.mark.parametrize("overrides", [
    ["stabilizer.horizon=10.0"], ["stabilizer.horizon=0.5", "stabilizer.horizon_points=192"],
    ["stabilizer.friction_facets=64"], ["stabilizer.horizon_points=10000"],
    ["stabilizer.soft_weight=10", "stabilizer.horizon=0.05", "stabilizer.horizon_points=9"],
    ["time_step=1e-5", "control_period=1e-5", "duration=36"],
    ["time_step=1e-5", "control_period=1e-5", "stabilizer.horizon=0.1"],
], ids=["horizon_10s", "rows_4992", "facets_64", "points_10000_merged", "relaxed_234_rows", "steps_3.6e6",
    "horizon_1e4_periods"])
def test_bounds_accept_their_limit(overrides):
    load_scenario(CONSTRAINED, overrides)


# --------------------------------------------------------------------------- reach

def test_reach_bounds_hold_in_sampled_postures():
    """`kinematic_reach` bounds every posture within the joint limits (and is nearly tight)."""
    from bfc_drake.robot.humanoid import CONTACTS, kinematic_reach, make_controller_plant

    reach = kinematic_reach()
    plant = make_controller_plant()
    ctx = plant.CreateDefaultContext()
    lo, hi = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    rng = np.random.default_rng(0)
    worst_com, worst_pair = 0.0, 0.0
    for _ in range(300):
        q = plant.GetPositions(ctx)
        joints = np.isfinite(lo) & np.isfinite(hi)
        q[joints] = rng.uniform(lo[joints], hi[joints])
        plant.SetPositions(ctx, q)
        com = plant.CalcCenterOfMassPositionInWorld(ctx)
        p = {n: plant.GetFrameByName(s.frame).CalcPoseInWorld(ctx).translation() for n, s in CONTACTS.items()}
        for n in CONTACTS:
            d = np.linalg.norm(com - p[n])
            assert d <= reach.com[n], (n, d)
            worst_com = max(worst_com, d / reach.com[n])
        for (a, b), r in reach.contacts.items():
            d = np.linalg.norm(p[a] - p[b])
            assert d <= r, (a, b, d)
            worst_pair = max(worst_pair, d / r)
    assert reach.mass == pytest.approx(77.0)
    assert worst_pair > 0.7 and worst_com > 0.5, "the bounds should not be loose by much"


def test_every_shipped_scenario_passes_the_reach_check():
    for path in sorted(SCENARIOS.glob("*.yaml")):
        load_scenario(path)


@pytest.mark.parametrize("override", ["initial.com[0]=0.5", "contacts[0].stiffness=2000"],
                         ids=["com_leaning", "stiffness_2000"])
def test_ik_failure_is_bad_input(tmp_path, capsys, override):
    """Within the reach bounds, but beyond what the IK finds: exit 2 naming the IK's fields."""
    load_scenario(STAND, [override])  # the static checks let it through
    out = tmp_path / "out"
    code, stdout, err = _main(capsys, ["run", STAND, "--no-record", "--set", "duration=0.05",
                                       "--set", override, "--out", out])
    assert code == 2, err
    lines = [line for line in err.splitlines() if line.startswith("error:")]
    assert lines == [
        f"error: {STAND}: field 'initial.com, contacts[*].position, contacts[*].stiffness, "
        "initial.base_rpy_deg, contacts[*].rpy_deg': no initial posture: inverse kinematics (SNOPT, 8 "
        "starts) cannot place the contact frames at their targets (pressed by their static deflections "
        "with initial.preload), the CoM at its target and the base at its orientation within the joint "
        "limits"], err
    assert "Traceback" not in err and not out.exists()


def test_preload_off_skips_the_stiffness_check():
    """Without the preload the targets are the undeformed positions: the stiffness does not move them."""
    with pytest.raises(ScenarioError, match=r"field 'contacts\[0\]\.stiffness'"):
        load_scenario(STAND, ["contacts[0].stiffness=1e-300"])
    load_scenario(STAND, ["contacts[0].stiffness=1e-300", "initial.preload=false"])


# --------------------------------------------------------------------------- base: semantics

def _variant(tmp_path, text, name="v.yaml"):
    path = tmp_path / name
    path.write_text(text.replace("{a}", BFC))
    return path


def test_base_merges_mappings_and_replaces_lists(tmp_path):
    a = load_scenario(BFC)
    v = load_scenario(_variant(tmp_path, "base: {a}\nname: v\nmodel_error: {stiffness: 0.5}\n"
                                         "pushes: [{force: [10.0, 0.0, 0.0]}]\n"))
    assert v.name == "v" and v.description == a.description
    assert v.model_error.stiffness == 0.5 and v.model_error.damping == a.model_error.damping
    assert len(v.pushes) == 1 and v.pushes[0].force == [10.0, 0.0, 0.0] and v.pushes[0].start == 0.5
    assert dc.replace(v, name=a.name, model_error=a.model_error, pushes=a.pushes) == a


def test_base_stabilizer_merges_unless_another_type(tmp_path):
    a = load_scenario(BFC)
    merged = load_scenario(_variant(tmp_path, "base: {a}\nname: v\nstabilizer: {p_contact: 3.0}\n"))
    assert merged.stabilizer == dc.replace(a.stabilizer, p_contact=3.0)
    same_tag = load_scenario(_variant(tmp_path, "base: {a}\nname: v\nstabilizer: !BalanceForceConfig "
                                                "{p_contact: 3.0}\n"))
    assert same_tag.stabilizer == merged.stabilizer
    other = load_scenario(_variant(tmp_path, "base: {a}\nname: v\nstabilizer: !HoldConfig {kp: 3.0}\n"))
    assert other.stabilizer == type(other.stabilizer)(kp=3.0)


def test_own_tag_in_a_variant_merges_with_the_base(tmp_path):
    """A block with its own tag is still that block: it merges into the base's (not a new type)."""
    a = load_scenario(BFC)
    assert a.plant.friction_model == "regularized"
    v = load_scenario(_variant(tmp_path, "base: {a}\nname: v\n"
                                         "plant: !PlantConfig {stiction_tolerance: 0.001}\n"
                                         "initial: !InitialConfig {preload: false}\n"))
    assert v.plant == dc.replace(a.plant, stiction_tolerance=0.001)
    assert v.initial == dc.replace(a.initial, preload=False)
    s = load_scenario(STAND, ["initial=!InitialConfig {com: [0.02, 0.0, 0.75]}", "initial.preload=false"])
    assert s.initial.com == [0.02, 0.0, 0.75] and s.initial.preload is False


def test_base_is_relative_to_the_variant_and_set_applies_after(tmp_path, monkeypatch):
    (tmp_path / "sub").mkdir()
    _variant(tmp_path / "sub", "name: b\nduration: 0.7\n", "b.yaml")
    path = _variant(tmp_path / "sub", "base: b.yaml\nname: v\n")
    monkeypatch.chdir(tmp_path)  # not the variant's folder
    assert load_scenario(path).duration == 0.7
    assert load_scenario(path, ["duration=0.2"]).duration == 0.2
    assert load_scenario(path, ["duration=0.2"]) == dc.replace(load_scenario(path), duration=0.2)


def test_bases_nest_up_to_the_bound(tmp_path):
    _write_files(tmp_path)
    assert load_scenario(tmp_path / "depth_4.yaml").name == "d4"
    with pytest.raises(ScenarioError, match="bases nested deeper than 4 levels"):
        load_scenario(tmp_path / "depth_5.yaml")
