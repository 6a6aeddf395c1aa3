"""`bfc-drake atlas --resume` (`bfc_drake.batch.atlas_resume`): the finished probes of an
earlier atlas in the same folder are reused, exactly those and no others."""

import json

from bfc_drake.batch.atlas import PushBisection, search_in_process
from bfc_drake.batch.atlas_resume import finished_probe_verdict, replay_finished_probes


def _probe_folder(root, magnitude, yaml_text, metrics):
    folder = root / f"{magnitude:g}N"
    folder.mkdir(parents=True)
    (folder / "scenario.yaml").write_text(yaml_text)
    if metrics is not None:
        (folder / "metrics.json").write_text(json.dumps(metrics))
    return folder


def _yaml(magnitude):
    return f"name: probe\npushes:\n- {{force: [{magnitude}, 0.0, 0.0]}}\n"


DONE = {"completed": True, "verdict": "stood"}


def test_a_probe_is_reused_only_when_its_scenario_and_a_finished_run_are_there(tmp_path):
    ok = _probe_folder(tmp_path / "ok", 100.0, _yaml(100.0), DONE)
    assert finished_probe_verdict(ok, _yaml(100.0)) == "stood"
    assert finished_probe_verdict(ok, _yaml(100.5)) is None  # another probe's scenario
    assert finished_probe_verdict(tmp_path / "missing", _yaml(100.0)) is None
    unfinished = [("interrupted", {"completed": False, "interrupted": True, "verdict": "interrupted"}),
                  ("timed_out", {"completed": True, "timed_out": True, "verdict": "timed_out"}),
                  ("error", {"completed": False, "error": "RuntimeError: x", "verdict": "error"}),
                  ("no_metrics", None)]
    for name, metrics in unfinished:
        folder = _probe_folder(tmp_path / name, 100.0, _yaml(100.0), metrics)
        assert finished_probe_verdict(folder, _yaml(100.0)) is None, name
    broken = _probe_folder(tmp_path / "broken", 100.0, _yaml(100.0), None)
    (broken / "metrics.json").write_text("{not json")
    assert finished_probe_verdict(broken, _yaml(100.0)) is None


def test_replay_follows_the_bisection_and_stops_at_the_first_probe_not_run(tmp_path):
    """A cell bisected on [0, 80] at 10 N survives up to 50 N. The earlier atlas ran its first
    two probes (40 N stood, 60 N fell) and was cut: the replay reuses those two, and the search
    goes on at 50 N; the result equals an uninterrupted search's."""
    verdicts = {40.0: "stood", 60.0: "slid"}
    for m, v in verdicts.items():
        _probe_folder(tmp_path, m, _yaml(m), {"completed": True, "verdict": v})
    _probe_folder(tmp_path, 70.0, _yaml(70.0), DONE)  # not on the path: never read

    def probe(key, m):
        return tmp_path / f"{m:g}N", _yaml(m)

    resumed = {"cell": PushBisection(80.0, 10.0)}
    assert replay_finished_probes(resumed, probe, lambda v: v == "stood") == 2
    assert [p[:2] for p in resumed["cell"].probes] == [(40.0, True), (60.0, False)]
    assert resumed["cell"].next_magnitude() == 50.0
    asked = []

    def survives(key, m):
        asked.append(m)
        return m <= 50.0

    search_in_process(resumed, survives)
    fresh = {"cell": PushBisection(80.0, 10.0)}
    search_in_process(fresh, lambda key, m: m <= 50.0)
    assert asked == [50.0]  # only what the earlier atlas had not run
    assert (resumed["cell"].lo, resumed["cell"].hi) == (fresh["cell"].lo, fresh["cell"].hi) == (50.0, 60.0)


def test_a_cell_finished_earlier_is_not_run_again(tmp_path):
    """Every probe of the cell is there: nothing is asked, the bracket is the earlier one."""
    for m, v in {40.0: "stood", 60.0: "stood", 70.0: "fell"}.items():
        _probe_folder(tmp_path, m, _yaml(m), {"completed": True, "verdict": v})
    cells = {"cell": PushBisection(80.0, 10.0)}
    n = replay_finished_probes(cells, lambda key, m: (tmp_path / f"{m:g}N", _yaml(m)), lambda v: v == "stood")
    assert n == 3 and cells["cell"].done and (cells["cell"].lo, cells["cell"].hi) == (60.0, 70.0)
