"""`bfc-drake reproduce`'s five columns (issue 18 §4): the regulated and the MPC BFC judged by
the same criteria as the paper's BFC, in the claims table and in Table II, from fake
metrics (no simulation); the plan's new runs; `--controllers`."""

from pathlib import Path

import pytest

from bfc_drake import cli
from bfc_drake.batch import claims, reproduce
from bfc_drake.batch.claims import BASELINE, BFC, CONSTRAINED, MPC, REGULATED, RunFacts, evaluate_claims
from bfc_drake.resources import SCENARIOS_DIR

FIVE = (BFC, REGULATED, CONSTRAINED, MPC, BASELINE)
FOUR_CONTACTS = ("RF", "LF", "RH", "LH")


def fake_run(fell=False, ratio=0.1, margin=0.01, contacts=("RF", "LF"), com_error_final=0.002,
             rms_after_push=0.003) -> RunFacts:
    """A run's facts as `claims.facts_from_log` gives them, from made-up metrics."""
    m = {"fell": fell, "fall_time_s": 1.0 if fell else None, "completed": not fell,
         "verdict": "fell" if fell else "stood", "duration_s": 5.0, "com_error_max_m": 0.05,
         "com_error_final_m": com_error_final, "contacts": {n: {
             "friction_ratio_max": ratio, "cop_margin_min_m": margin, "slid": False,
             "slip_final_m": 0.0, "lost_contact": False} for n in contacts}}
    return RunFacts(m, 0.001, rms_after_push, {n: 0.01 for n in contacts})


def fake_batch() -> tuple[dict, set, list]:
    """Every run of the real plan, made up: the regulated BFC's friction ratios pass A6 and
    Table II for (b) (0.1 in (a), each contact at the paper's value in (b) and (c)), the MPC
    BFC's fail both (0.3 in (a), half the paper's in (b) and (c)); the MPC BFC falls at
    −70 %; the variants' errors grow with the stiffness error; the baseline falls in (a)."""
    tasks, _ = reproduce.plan(SCENARIOS_DIR, Path("unused"), quick=True)
    planned = {(t.info["experiment"], t.info["controller"]) for t in tasks}
    runs = {}
    for e, c in planned:
        if e in claims.TABLE_II:
            paper = claims.TABLE_II[e]
            facts = fake_run(contacts=FOUR_CONTACTS, ratio=0.1)
            for n, contact in facts.metrics["contacts"].items():
                contact["friction_ratio_max"] = paper[n] * (0.5 if c == MPC else 1.0)
        else:
            grows = {"a_k50": 2.0, "a_k70": 3.0}.get(e, 1.0)
            facts = fake_run(ratio=0.3 if c == MPC else 0.1, com_error_final=0.002 * grows,
                             rms_after_push=0.003 * grows, fell=(e, c) == ("a_k70", MPC))
        runs[(e, c)] = facts
    runs[("a", BASELINE)] = fake_run(fell=True)
    return runs, planned, tasks


def fake_report(runs, planned, tasks, controllers=FIVE) -> dict:
    """report.json as `reproduce.reproduce` writes it, of these runs."""
    tasks = [t for t in tasks if t.info["controller"] in controllers]
    return {
        "title": "t", "command": "bfc-drake reproduce --quick", "date_utc": "now", "quick": True,
        "durations_s": [1.5], "cluster": "fake", "batch_wall_time_s": 1.0,
        "plan": "bfc-drake reproduce: 29 run(s), 43.5 s simulated; about 46 s on 2 worker(s)",
        "controllers": list(controllers), "tuning": reproduce.tuning_table(tasks),
        "criteria": {"table_ii_relative_tolerance": claims.TABLE_II_RELATIVE_TOLERANCE},
        "claims": evaluate_claims(runs, planned), "table_ii": claims.table_ii_rows(runs, controllers),
        "runs": [], "figures": [],
        "summary": {"tasks": len(planned), "by_verdict": {"stood": len(planned)}, "not_stood": []},
    }


def _table(md: str, heading: str) -> list[list[str]]:
    """The rows of the first Markdown table under `heading`, each as its cells."""
    rows = []
    for line in md.split(heading, 1)[1].splitlines():
        if line.startswith("|"):
            rows.append([cell.strip() for cell in line.strip()[1:-1].split("|")])
        elif rows:
            break
    return rows


def test_the_columns_are_compare_labels_in_the_issue_order():
    from bfc_drake.experiments.compare import LABELS

    assert list(reproduce.CONTROLLER_LABELS.items()) == list(LABELS.items())
    assert tuple(reproduce.CONTROLLER_LABELS) == claims.CONTROLLERS == FIVE
    assert reproduce.check_controllers(["feet_damping", "mpc", "bfc"]) == (BFC, MPC, BASELINE)
    for bad in (["nope"], [], ["bfc", "bfc"]):
        with pytest.raises(ValueError, match="distinct names from bfc, regulated"):
            reproduce.check_controllers(bad)


def test_new_columns_are_judged_by_the_paper_bfc_criteria():
    runs, planned, _ = fake_batch()
    rows = {r["id"]: r for r in evaluate_claims(runs, planned)}
    for claim in claims.CLAIMS:  # the baseline's claims stay the baseline's
        judged = set(rows[claim.id]["judged"]) | set(rows[claim.id]["not_judged"])
        assert judged == ({BASELINE} if claim.judged == (BASELINE,) else {BFC, REGULATED, CONSTRAINED, MPC})
    verdict = {i: {c: j["verdict"] for c, j in r["judged"].items()} for i, r in rows.items()}
    assert verdict["A6"][REGULATED] == claims.REPRODUCES  # 0.1 <= 0.176
    assert verdict["A6"][MPC] == claims.DOES_NOT  # 0.3
    assert verdict["B4"][REGULATED] == claims.REPRODUCES  # at the paper's values
    assert verdict["B4"][MPC] == claims.DOES_NOT  # half of them: outside ±25 %
    assert verdict["A8"] == {BFC: claims.REPRODUCES, REGULATED: claims.REPRODUCES, MPC: claims.DOES_NOT}
    assert verdict["A9"][REGULATED] == verdict["A9"][MPC] == claims.REPRODUCES
    # The constrained BFC has no run on the stiffness variants: "–", and why.
    assert rows["A8"]["not_judged"] == {CONSTRAINED: "no constrained run of (a_k50) in the batch"}
    assert CONSTRAINED not in rows["A8"]["judged"]


def test_report_has_five_columns_in_the_claims_table_and_table_ii():
    runs, planned, tasks = fake_batch()
    md = reproduce.report_markdown(fake_report(runs, planned, tasks))
    labels = [reproduce.CONTROLLER_LABELS[c] for c in FIVE]
    claims_table = _table(md, "## Claims of §V")
    assert claims_table[0] == ["#", "§", "claim", "criterion", *labels]
    row = {r[0]: dict(zip(labels, r[4:], strict=True)) | {"criterion": r[3]} for r in claims_table[2:]}
    assert len(row) == len(claims.CLAIMS)
    assert row["A6"]["regulated BFC"].startswith("**reproduces**: RF 0.100")
    assert row["A6"]["MPC BFC"].startswith("**does not reproduce**: RF 0.300")
    assert row["A6"]["feet damping (baseline)"] == ""  # a claim about the paper's controller
    assert row["A2"]["regulated BFC"] == row["A2"]["MPC BFC"] == ""  # about the baseline only
    assert row["A8"]["constrained BFC"] == "–"
    assert "(–: constrained BFC: no constrained run of (a_k50) in the batch)" in row["A8"]["criterion"]
    assert row["A8"]["MPC BFC"].startswith("**does not reproduce**: (a_k50) no fall")
    table_ii = _table(md, "## Table II")
    assert table_ii[0] == ["scenario", "contact", "paper", *labels]
    rf_b = dict(zip(labels, table_ii[2][3:], strict=True))
    assert table_ii[2][:2] == ["(b)", "RF"]
    assert rf_b["regulated BFC"] == "0.31 ✓" and rf_b["MPC BFC"] == "0.15"
    assert "Plan: bfc-drake reproduce: 29 run(s)" in md
    controllers = md.split("## The controllers", 1)[1].split("## Figures", 1)[0]
    assert "**MPC BFC**" in controllers
    assert "In this batch: `a_two_feet_push_mpc.yaml` on (a), (a_k50)" in controllers
    assert "**the defaults**" not in controllers  # every MPC run has its tuned file


def test_report_of_some_controllers_has_their_columns_only():
    runs, planned, tasks = fake_batch()
    keep = (BFC, MPC)
    planned = {k for k in planned if k[1] in keep}
    md = reproduce.report_markdown(fake_report({k: runs[k] for k in planned}, planned, tasks, keep))
    assert _table(md, "## Claims of §V")[0][4:] == ["balance-force (BFC)", "MPC BFC"]
    assert _table(md, "## Table II")[0][3:] == ["balance-force (BFC)", "MPC BFC"]
    a4 = next(r for r in _table(md, "## Claims of §V") if r[0] == "A4")
    assert a4[4:] == ["–", "–"] and "no feet_damping run of (a)" in a4[3]  # the baseline not run


def test_plan_has_the_regulated_and_mpc_runs_of_every_experiment_on_soft_pads():
    tasks, scenarios = reproduce.plan(SCENARIOS_DIR, Path("out"), ["record=false"], quick=True)
    keys = [(t.info["experiment"], t.info["controller"]) for t in tasks]
    soft, rigid = ("a", "a_k50", "a_k70", "b", "c"), ("a_rigid", "a_rigid_k50", "a_rigid_k70")
    assert {e.key for e in reproduce.EXPERIMENTS} == set(soft) | set(rigid)
    assert set(keys) == ({(e, c) for e in soft + rigid for c in (BFC, BASELINE)}
                         | {(e, c) for e in soft for c in (REGULATED, MPC)}
                         | {(e, CONSTRAINED) for e in ("a", "b", "c")})
    assert len(tasks) == len(set(keys)) == 29  # 19 before the regulated and MPC columns
    by_key = {(t.info["experiment"], t.info["controller"]): t for t in tasks}
    # The −50 % variant's MPC: (a)'s tuned MPC with its own model error.
    mpc_k50 = scenarios[("a_k50", MPC)]
    assert by_key[("a_k50", MPC)].info["tuning"] == "a_two_feet_push_mpc.yaml"
    assert type(mpc_k50.stabilizer).__name__ == "HorizonBalanceForceConfig"
    assert mpc_k50.model_error.stiffness == 0.5 and mpc_k50.internal_forces.mode == "regulated"
    assert mpc_k50.name == "a_two_feet_push_k50_mpc"
    assert mpc_k50.stabilizer.bfc == scenarios[("a_k50", BFC)].stabilizer
    assert mpc_k50.stabilizer.nodes == scenarios[("a", MPC)].stabilizer.nodes
    regulated = scenarios[("a_k70", REGULATED)]
    assert regulated.model_error.stiffness == 0.7 and regulated.internal_forces.mode == "regulated"
    assert regulated.stabilizer == scenarios[("a_k70", BFC)].stabilizer
    assert scenarios[("b", MPC)].name == "b_four_table_push_mpc"
    assert by_key[("c", MPC)].info["tuning"] == "c_four_noncoplanar_push_mpc.yaml"
    assert {t.info["tuning"] for t in tasks if t.info["controller"] in (BFC, REGULATED, BASELINE)} == {None}
    assert all(t.out_dir.endswith(f"runs/{e}/{c}") for (e, c), t in by_key.items())
    limited, _ = reproduce.plan(SCENARIOS_DIR, Path("out"), quick=True, controllers=(MPC, BFC))
    assert [t.key for t in limited][:3] == ["a/bfc", "a/mpc", "a_k50/bfc"] and len(limited) == 13


def test_plan_without_sibling_files_runs_the_mpc_on_its_defaults():
    from bfc_drake.config.schema import HorizonBalanceForceConfig

    alone = reproduce.Experiment("s", "a_two_feet_push_k50", "tuned by its own siblings: it has none")
    tasks, scenarios = reproduce.plan(SCENARIOS_DIR, Path("out"), quick=True, experiments=(alone,))
    assert [t.info["controller"] for t in tasks] == [BFC, REGULATED, MPC, BASELINE]
    mpc = scenarios[("s", MPC)]
    assert [t.info["tuning"] for t in tasks if t.info["controller"] == MPC] == [None]
    defaults = HorizonBalanceForceConfig(bfc=scenarios[("s", BFC)].stabilizer)
    assert mpc.stabilizer == defaults and mpc.internal_forces.mode == "regulated"
    assert mpc.name == "a_two_feet_push_k50_mpc" and mpc.model_error.stiffness == 0.5
    md = reproduce.tuning_table(tasks)
    assert md == {MPC: {"s": None}}
    lines = reproduce._tuning_lines({"controllers": list(FIVE), "tuning": md})
    assert any("**MPC BFC**" in line and "**the defaults** on (s)" in line for line in lines)


def test_controllers_option_is_checked_by_name(tmp_path, capsys):
    code = cli.main(["reproduce", "--quick", "--controllers", "bfc,nope", "--out", str(tmp_path / "r")])
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert code == 2 and len(lines) == 1, lines
    assert lines[0].startswith("error: ") and "field '--controllers'" in lines[0] and "nope" in lines[0]
    assert not (tmp_path / "r").exists()
