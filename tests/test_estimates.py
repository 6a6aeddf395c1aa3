"""A batch's estimated wall time (`bfc_drake.batch.estimates`) and the machine's run-cost
history it reads (`bfc_drake.run_costs`): the schedule, the design cache's cold and warm
builds, the history preferred to the constants, a damaged history, `--no-cache`."""

import dataclasses as dc
import json
import multiprocessing

import pytest

from bfc_drake import design_cache, run_costs
from bfc_drake.batch import estimates, limits
from bfc_drake.config.loading import load_scenario
from bfc_drake.config.schema import FeetDampingConfig
from bfc_drake.resources import SCENARIOS_DIR


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv(design_cache.ENV_VAR, str(folder))
    return folder


@pytest.fixture(scope="module")
def scenario_a():
    return load_scenario(SCENARIOS_DIR / "a_two_feet_push.yaml")


@pytest.fixture(scope="module")
def scenario_e():
    return load_scenario(SCENARIOS_DIR / "e_hand_on_table.yaml")


def _cost(design="x", cold=10.0, warm=1.0, is_warm=False, simulate=2.0, write=1.0):
    return estimates.RunCost(design, cold, warm, is_warm, simulate, write, False)


def test_schedule_is_list_scheduling_in_order():
    costs = [_cost(f"d{i}", cold=1.0, is_warm=True, warm=1.0, simulate=s, write=0.0)
             for i, s in enumerate([3.0, 1.0, 1.0, 1.0])]
    span, starts = estimates.schedule(costs, workers=2, first_run_s=0.0)
    # worker 0: 4 s; worker 1: 2 + 2 + 2 = 6 s (runs 2, 3 and 4 go to the first free one).
    assert span == pytest.approx(6.0)
    assert starts == pytest.approx(4.0)
    assert estimates.schedule(costs, workers=1, first_run_s=0.0)[0] == pytest.approx(10.0)


def test_a_missing_design_is_cold_until_the_first_build_stores_it():
    """Ten runs of one motion scenario on two workers, the cache cold: both first runs
    build cold (they start together), the other eight load the stored design."""
    costs = [_cost("e", cold=40.0, warm=3.0, simulate=10.0, write=1.0)] * 10
    span, starts = estimates.schedule(costs, workers=2, first_run_s=0.0)
    assert starts == pytest.approx(2 * 40.0 + 8 * 3.0)
    assert span == pytest.approx(40.0 + 11.0 + 4 * (3.0 + 11.0))
    warm = [dc.replace(c, warm=True) for c in costs]
    assert estimates.schedule(warm, workers=2, first_run_s=0.0)[1] == pytest.approx(10 * 3.0)


def test_the_estimate_adds_the_measured_start_up_and_the_tail():
    costs = [_cost(is_warm=True, warm=1.0, simulate=2.0, write=1.0)] * 4
    e = estimates.estimate(costs, workers=2, elapsed_s=5.0, tail_s=4.0, cores=2)
    assert e.total_s == pytest.approx(5.0 + 2 * 4.0 + estimates.FIRST_RUN_S + 4.0)
    # More local workers than cores share them: the simulation slows by workers / cores.
    slow = estimates.estimate(costs, workers=4, elapsed_s=0.0, cores=2)
    assert slow.simulate_work_s == pytest.approx(2 * e.simulate_work_s)
    line = limits.plan_line("bfc-drake batch", [1.0] * 4, 2, estimate=e)
    assert line.startswith("bfc-drake batch: 4 run(s), 4 s simulated on 2 worker(s); about ")
    assert "of start-up done" in line and "the report about 4 s" in line and "\n" not in line


def test_without_history_the_constants(cache, scenario_a, scenario_e):
    model = estimates.CostModel([])
    a = model.run_cost(scenario_a, record=False)
    assert not a.from_history
    assert a.simulate_s == pytest.approx(estimates.SIM_RATE["BalanceForceConfig"] * scenario_a.duration)
    assert a.write_s == pytest.approx(estimates.WRITE_S)
    assert a.warm  # nothing of a static scenario is cached: its one start
    e = model.run_cost(scenario_e, record=True)
    assert not e.warm and e.start_cold_s == estimates.START_MOTION_COLD_S
    assert e.write_s > estimates.WRITE_S  # the recording


def _record(scenario, controller, **costs):
    entry = {"design": run_costs.design_digest(scenario), "rate": f"{scenario.name}|{controller}",
             "kind": run_costs.scenario_kind(scenario), "cache": "none", "entries": [], "build_s": 0.5,
             "simulated_s": 2.0, "sim_wall_s": 3.0, "write_s": 0.7, "recorded": False}
    entry.update(costs)
    run_costs.record(entry)


def test_the_history_is_preferred_and_its_median_used(cache, scenario_a):
    for wall in (3.0, 100.0, 4.0):  # one outlier
        _record(scenario_a, "BalanceForceConfig", sim_wall_s=wall)
    cost = estimates.CostModel().run_cost(scenario_a, record=False, duration=1.0)
    assert cost.from_history
    assert cost.simulate_s == pytest.approx(4.0 / 2.0)
    assert cost.write_s == pytest.approx(0.7)
    assert cost.start_cold_s == pytest.approx(0.5)
    # A shortened run of the same scenario shares the build's record.
    short = dc.replace(scenario_a, duration=0.5)
    assert run_costs.design_digest(short) == run_costs.design_digest(scenario_a)
    other = dc.replace(scenario_a, stabilizer=FeetDampingConfig())
    assert run_costs.design_digest(other) != run_costs.design_digest(scenario_a)


def test_warm_only_while_the_cache_holds_the_entries(cache, scenario_e):
    cache.mkdir(parents=True)
    (cache / "motion_reference-abc.pkl").write_bytes(b"x")
    _record(scenario_e, "TrackingBalanceForce", cache="miss", build_s=40.0,
            entries=["motion_reference-abc.pkl"])
    _record(scenario_e, "TrackingBalanceForce", cache="hit", build_s=2.0,
            entries=["motion_reference-abc.pkl"])
    cost = estimates.CostModel().run_cost(scenario_e, "TrackingBalanceForce", record=False)
    assert cost.warm and cost.start_warm_s == pytest.approx(2.0) and cost.start_cold_s == pytest.approx(40.0)
    (cache / "motion_reference-abc.pkl").unlink()  # the cache cleared: cold again
    assert not estimates.CostModel().run_cost(scenario_e, "TrackingBalanceForce", record=False).warm


def test_a_damaged_history_is_skipped(cache, scenario_a):
    _record(scenario_a, "BalanceForceConfig")
    with open(cache / run_costs.FILE_NAME, "a") as f:
        f.write('{"v": 1, "design": tru\n\x00\x01 garbage\n{"v": 99}\n')
    _record(scenario_a, "BalanceForceConfig")
    assert len(run_costs.load()) == 2
    good = run_costs.load()[0]
    with open(cache / run_costs.FILE_NAME, "a") as f:  # parsed, but of another shape
        for bad in ({"design": [1]}, {"build_s": "x"}, {"sim_wall_s": -1.0}, {"write_s": True},
                    {"entries": "abc"}, {"entries": [3]}):
            f.write(json.dumps({**good, **bad}) + "\n")
        f.write('{"v": 1, "design": "d", "build_s": NaN}\n')
    assert len(run_costs.load()) == 2
    assert estimates.CostModel().run_cost(scenario_a, record=False).from_history


def test_no_history_with_the_cache_off(monkeypatch, scenario_a):
    monkeypatch.setenv(design_cache.ENV_VAR, "off")
    _record(scenario_a, "BalanceForceConfig")
    assert run_costs.load() == [] and run_costs.history_path() is None


def _append_many(folder, tag, n):
    import os

    os.environ[design_cache.ENV_VAR] = str(folder)
    for i in range(n):
        run_costs.record({"design": tag, "i": i, "pad": "y" * 300})


def test_concurrent_writers_leave_whole_lines(cache):
    ctx = multiprocessing.get_context("spawn")
    procs = [ctx.Process(target=_append_many, args=(cache, f"w{k}", 200)) for k in range(3)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
    lines = (cache / run_costs.FILE_NAME).read_text().splitlines()
    assert len(lines) == 600
    assert all(json.loads(line)["pad"] == "y" * 300 for line in lines)


def test_the_history_is_trimmed_to_its_newest_half(cache, monkeypatch):
    monkeypatch.setattr(run_costs, "MAX_LINES", 20)
    shape = {"design": "d", "rate": "r", "kind": "k", "cache": "none", "build_s": 1.0, "simulated_s": 1.0,
             "sim_wall_s": 1.0, "write_s": 1.0}
    for i in range(60):
        run_costs.record({**shape, "i": i, "pad": "y" * 400})
    kept = [r["i"] for r in run_costs.load()]
    assert len(kept) <= 20 and kept[-1] == 59 and kept == sorted(kept)


def test_a_run_records_its_costs(cache, scenario_a, tmp_path):
    from bfc_drake.loop import simulate

    short = dc.replace(scenario_a, duration=0.05)
    simulate.run(short, tmp_path / "run", record=False, progress=False)
    (r,) = run_costs.load()
    assert r["design"] == run_costs.design_digest(scenario_a)
    assert r["rate"] == "a_two_feet_push|BalanceForceConfig" and r["cache"] == "none"
    assert r["simulated_s"] == pytest.approx(0.05)
    assert r["build_s"] > 0 and r["sim_wall_s"] > 0 and r["write_s"] > 0 and r["recorded"] is False
