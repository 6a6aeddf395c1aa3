"""The feet-damping baseline in closed loop, and the comparison.

The baseline is first checked where it is known to work (near-rigid pads, 1e6 N/m),
then on the soft pads of scenario (a). No test picks a winner: the comparison test
checks that both controllers ran on the same scenario and that the table holds
both controllers' metrics.
"""

import json
from pathlib import Path

import pytest

from bfc_drake.config.loading import load_scenario
from bfc_drake.experiments.compare import baseline_variant, compare
from bfc_drake.loop.simulate import run

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"

pytestmark = pytest.mark.slow


def baseline_run(name, *overrides):
    s = load_scenario(SCENARIOS / f"{name}.yaml", ["record=false", *overrides])
    return run(baseline_variant(s), None, progress=False)


def test_baseline_stands_on_soft_pads_without_push():
    m = baseline_run("a_two_feet_push", "pushes=[]", "duration=3.0").metrics
    assert m["completed"] and not m["fell"], m["fall_reason"]
    assert m["num_events"] == 0
    assert m["com_error_max_m"] < 0.005
    for c in m["contacts"].values():
        assert c["cop_margin_min_m"] > 0.03
        assert c["friction_ratio_max"] < 0.2


def test_baseline_survives_the_push_on_near_rigid_pads():
    m = baseline_run("a_two_feet_push_rigid").metrics
    assert m["completed"] and not m["fell"], m["fall_reason"]
    assert m["com_error_final_m"] < 0.01
    for c in m["contacts"].values():
        assert not c["lost_contact"]
        assert c["friction_ratio_max"] < 1.0


def test_compare_runs_both_controllers_end_to_end(tmp_path):
    s = load_scenario(SCENARIOS / "a_two_feet_push.yaml", ["duration=0.8"])
    result = compare(s, tmp_path, progress=False)
    table = json.loads((tmp_path / "comparison.json").read_text())
    assert set(table["runs"]) == {"bfc", "feet_damping"}
    for key in ("bfc", "feet_damping"):
        row = table["runs"][key]
        assert set(row["friction_ratio_max"]) == {"RF", "LF"}
        assert row["com_error_max_m"] is not None
        for name in ("metrics.json", "log.npz", "recording.html", "scenario.yaml"):
            assert (tmp_path / key / name).is_file()
    assert (tmp_path / "com_error_x.png").stat().st_size > 0
    assert (tmp_path / "cop_x_RF.png").stat().st_size > 0
    md = (tmp_path / "comparison.md").read_text()
    assert "feet damping (baseline)" in md and "balance-force (BFC)" in md
    # Same scenario and noise seed for both; only the stabilizer differs.
    bfc, fd = result["runs"]["bfc"].scenario, result["runs"]["feet_damping"].scenario
    assert bfc.sensor_noise == fd.sensor_noise and bfc.pushes == fd.pushes
    assert type(bfc.stabilizer).__name__ == "BalanceForceConfig"
    assert type(fd.stabilizer).__name__ == "FeetDampingConfig"


def test_compare_three_controllers(tmp_path):
    """`--controllers bfc,constrained,feet_damping`: three run folders, one overlay, and the
    constrained variant takes the QP fields of scenarios/a_two_feet_push_constrained.yaml."""
    from bfc_drake.experiments.compare import controller_variants

    s = load_scenario(SCENARIOS / "a_two_feet_push.yaml", ["duration=0.3", "record=false"])
    controllers = ("bfc", "constrained", "feet_damping")
    variants = controller_variants(s, controllers)
    tuned = load_scenario(SCENARIOS / "a_two_feet_push_constrained.yaml").stabilizer
    assert type(variants["constrained"].stabilizer).__name__ == "ConstrainedBalanceForceConfig"
    assert variants["constrained"].stabilizer.friction_margin == tuned.friction_margin
    assert variants["constrained"].stabilizer.bfc == s.stabilizer
    # From the constrained scenario, `bfc` is its nested block: the paper's controller again.
    back = controller_variants(load_scenario(SCENARIOS / "a_two_feet_push_constrained.yaml"), ("bfc",))
    assert back["bfc"].stabilizer == tuned.bfc and back["bfc"].name == "a_two_feet_push"
    compare(s, tmp_path, progress=False, controllers=controllers)
    table = json.loads((tmp_path / "comparison.json").read_text())
    assert table["controllers"] == list(controllers)
    for key in controllers:
        assert (tmp_path / key / "metrics.json").is_file()
    assert "constrained BFC" in (tmp_path / "comparison.md").read_text()
    with pytest.raises(ValueError, match="distinct names"):
        controller_variants(s, ("bfc", "bogus"))


def test_compare_refuses_unknown_controllers_by_name(capsys):
    from bfc_drake.cli import main

    assert main(["compare", "--controllers", "bfc,bogus"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: bfc-drake compare: field '--controllers'")
