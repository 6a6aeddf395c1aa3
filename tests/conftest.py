"""One BLAS thread before numpy is imported, as `bfc_drake/__init__.py` sets for the
command line (test modules import numpy before the package)."""

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")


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
