"""One BLAS thread before numpy is imported, as `bfc_drake/__init__.py` sets for the
command line (test modules import numpy before the package).

The design cache (`bfc_drake.design_cache`) of a test session is a fresh folder of its
own, made by the controlling process and inherited by the xdist workers and the
processes the tests start: a reference built by one test is loaded by the others (the
suite's scenarios (d), (e) and (f) are each built by several modules, with the BFC and
the MPC), and nothing is read from an earlier session or the user's cache."""

import os
import shutil
import tempfile

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

_SESSION_CACHE = "BFC_DRAKE_TEST_SESSION_CACHE"


def pytest_configure(config):
    if hasattr(config, "workerinput"):  # an xdist worker: the controller's folder, inherited
        return
    folder = tempfile.mkdtemp(prefix="bfc_drake_test_cache_")
    os.environ["BFC_DRAKE_CACHE_DIR"] = os.environ[_SESSION_CACHE] = folder


def pytest_unconfigure(config):
    if hasattr(config, "workerinput"):
        return
    folder = os.environ.pop(_SESSION_CACHE, None)
    if folder:
        shutil.rmtree(folder, ignore_errors=True)


import json  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def run_scenario(tmp_path_factory, scenario: str, label: str):
    """`bfc-drake run <scenario> --no-record` into a fresh folder: (exit code, metrics, log)."""
    import numpy as np  # noqa: PLC0415

    from bfc_drake import cli  # noqa: PLC0415

    out = tmp_path_factory.mktemp(label) / "run"
    code = cli.main(["run", str(scenario), "--no-record", "--out", str(out)])
    metrics = json.loads((out / "metrics.json").read_text())
    return code, metrics, np.load(out / "log.npz")


@pytest.fixture(scope="session")
def scenario_run(tmp_path_factory):
    """`run_scenario` bound to the session's temporary folders: scenario_run(path, label)."""
    return lambda scenario, label: run_scenario(tmp_path_factory, scenario, label)


@pytest.fixture(scope="session")
def weight_shift(tmp_path_factory):
    """Scenario (d) run in full with its file's tracking BFC: (exit code, metrics, log)."""
    return run_scenario(tmp_path_factory, SCENARIOS / "d_weight_shift.yaml", "d")
