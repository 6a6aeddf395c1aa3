"""The design cache (`bfc_drake.design_cache`): a changed input is never served an old
entry, a damaged entry is rebuilt with a warning, concurrent writers leave a whole entry,
`--no-cache` and `BFC_DRAKE_CACHE_DIR=off` build afresh, and a motion's reference loaded
from the cache equals the one built (scenario (d))."""

import multiprocessing
import os
import pickle

import numpy as np
import pytest

from bfc_drake import cli, design_cache


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv(design_cache.ENV_VAR, str(folder))
    return folder


def _counting(value):
    calls = []

    def build():
        calls.append(1)
        return value

    return build, calls


def test_an_entry_is_built_once_and_loaded_equal(cache):
    build, calls = _counting({"K": np.arange(6.0).reshape(2, 3)})
    first = design_cache.cached("unit", ("a", 1.0), build)
    second = design_cache.cached("unit", ("a", 1.0), build)
    assert len(calls) == 1
    assert np.array_equal(first["K"], second["K"]) and second["K"].dtype == first["K"].dtype
    assert len(list(cache.glob("unit-*.pkl"))) == 1
    assert oct(cache.stat().st_mode & 0o777) == "0o700"


@pytest.mark.parametrize("changed", [("a", 1.0 + 1e-15), ("b", 1.0), ("a", 1), ("a", np.float64(1.0))],
                         ids=["last_bit", "string", "int", "numpy_scalar"])
def test_a_changed_input_is_never_served_the_old_entry(cache, changed):
    design_cache.cached("unit", ("a", 1.0), lambda: "old")
    assert design_cache.cached("unit", changed, lambda: "new") == "new"


def test_the_kind_and_the_code_are_in_the_key(cache, monkeypatch):
    design_cache.cached("unit", 1, lambda: "unit")
    assert design_cache.cached("other", 1, lambda: "other") == "other"
    monkeypatch.setattr(design_cache, "code_fingerprint", lambda: b"another version of the code")
    assert design_cache.cached("unit", 1, lambda: "rebuilt") == "rebuilt"


@pytest.mark.parametrize("damage", ["truncate", "flip", "empty", "foreign", "garbage_pickle"])
def test_a_damaged_entry_is_rebuilt_with_a_warning(cache, capsys, damage):
    design_cache.cached("unit", 7, lambda: list(range(1000)))
    (path,) = cache.glob("unit-*.pkl")
    data = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "flip":
        path.write_bytes(data[:-10] + bytes([data[-10] ^ 0xFF]) + data[-9:])
    elif damage == "empty":
        path.write_bytes(b"")
    elif damage == "foreign":
        path.write_bytes(pickle.dumps("not an entry"))
    else:  # a whole header over a payload that does not unpickle
        payload = b"\x80\x05not a pickle"
        import hashlib

        key = data[len(design_cache._MAGIC):len(design_cache._MAGIC) + 32]
        path.write_bytes(design_cache._MAGIC + key + len(payload).to_bytes(8, "little")
                         + hashlib.sha256(payload).digest() + payload)
    capsys.readouterr()
    assert design_cache.cached("unit", 7, lambda: "rebuilt") == "rebuilt"
    err = capsys.readouterr().err
    assert err.startswith("warning: design cache: ") and path.name in err, err
    assert design_cache.cached("unit", 7, lambda: "third") == "rebuilt", "the rebuilt entry is whole"


def _write_many(folder, value, n):
    os.environ[design_cache.ENV_VAR] = str(folder)
    for _ in range(n):
        design_cache._store(folder, folder / "unit-shared.pkl", design_cache.entry_key("unit", 0), value)


def test_concurrent_writers_leave_a_whole_entry(cache):
    value = np.random.default_rng(0).standard_normal(200_000)  # 1.6 MB: writes that overlap
    ctx = multiprocessing.get_context("fork")
    procs = [ctx.Process(target=_write_many, args=(cache, value, 15)) for _ in range(3)]
    cache.mkdir()
    for p in procs:
        p.start()
    loaded = []
    while any(p.is_alive() for p in procs):  # a reader meanwhile sees a whole entry or none
        got, found = design_cache._load(cache / "unit-shared.pkl", design_cache.entry_key("unit", 0))
        if found:
            loaded.append(got)
    for p in procs:
        p.join()
        assert p.exitcode == 0
    got, found = design_cache._load(cache / "unit-shared.pkl", design_cache.entry_key("unit", 0))
    assert found and np.array_equal(got, value)
    assert all(np.array_equal(x, value) for x in loaded)
    assert not list(cache.glob(".*.tmp")), "no temporary file left"


def test_off_builds_every_time_and_stores_nothing(tmp_path, monkeypatch):
    monkeypatch.setenv(design_cache.ENV_VAR, "off")
    build, calls = _counting(1)
    design_cache.cached("unit", 0, build)
    design_cache.cached("unit", 0, build)
    assert len(calls) == 2 and design_cache.cache_dir() is None


def test_the_default_location_follows_xdg(monkeypatch, tmp_path):
    monkeypatch.delenv(design_cache.ENV_VAR, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert design_cache.cache_dir() == tmp_path / "bfc_drake"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert design_cache.cache_dir() == design_cache.Path.home() / ".cache" / "bfc_drake"


def test_an_unwritable_cache_costs_a_warning_not_the_run(tmp_path, monkeypatch, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("in the way")
    monkeypatch.setenv(design_cache.ENV_VAR, str(blocker / "cache"))
    assert design_cache.cached("unit", 0, lambda: "built") == "built"
    assert "cannot store" in capsys.readouterr().err


def test_eviction_removes_the_least_recently_used(cache):
    cache.mkdir()
    for i in range(4):
        (cache / f"unit-{i}.pkl").write_bytes(b"x" * 1000)
        os.utime(cache / f"unit-{i}.pkl", (1000 + i, 1000 + i))
    design_cache._evict(cache, max_bytes=2500)
    assert sorted(p.name for p in cache.glob("*.pkl")) == ["unit-2.pkl", "unit-3.pkl"]


def test_no_cache_turns_it_off_for_the_command_only(cache, monkeypatch, capsys):
    seen = []

    def fake(args):
        seen.append(design_cache.cache_dir())
        return 0

    from bfc_drake.cli import parser

    monkeypatch.setattr(parser, "cmd_run", fake)
    assert cli.main(["run", "--no-cache"]) == 0
    assert cli.main(["run"]) == 0
    assert seen == [None, cache]
    assert design_cache.cache_dir() == cache


# Scenario (d)'s weight shift without its holds: 3 s of motion (its build: a few seconds)
SHORT_SHIFT = ["motion.start=0.1", "motion.keyframes[0].hold=0.0", "duration=3.2"]


def test_a_motion_reference_from_the_cache_equals_the_built_one(cache):
    """Scenario (d)'s tracking BFC without its holds: a cold build, then a load; the tables and the
    gains agree to the bit."""
    import bfc_drake

    scenario = bfc_drake.load_scenario(str(design_cache._PACKAGE / "scenarios" / "d_weight_shift.yaml"),
                                       SHORT_SHIFT)
    before = design_cache.stats()
    built = bfc_drake.build_diagram(scenario).stabilizer
    loaded = bfc_drake.build_diagram(scenario).stabilizer
    after = design_cache.stats()
    assert after["misses"] - before["misses"] == 1 and after["hits"] - before["hits"] == 1
    for name, column in built.table._data.items():
        assert np.array_equal(column, loaded.table._data[name]), name
    assert np.array_equal(built.table.times, loaded.table.times)
    t = np.linspace(0.0, built.reference.end_time, 37)
    for ti in t:
        assert np.array_equal(built.gain_schedule.gain(ti), loaded.gain_schedule.gain(ti))
