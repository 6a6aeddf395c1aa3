"""Every script in diagrams/ runs (design.md: each one is tested to run)."""

import subprocess
import sys
from pathlib import Path

import pytest

DIAGRAMS = Path(__file__).resolve().parents[1] / "diagrams"

# script -> arguments for a short run ("{tmp}" is the test's temporary directory)
SCRIPTS = {
    "hold_two_feet.py": ["--duration", "0.2"],
    "balance_force_two_feet.py": ["--duration", "0.2", "--out", "{tmp}/out"],
    "feet_damping_two_feet.py": ["--duration", "0.2", "--out", "{tmp}/out"],
    "compliant_shear_study.py": ["--duration", "0.2", "--plant-steps", "5"],
    "tessellation_study.py": ["--duration", "0.05", "--samples", "5"],
}


def _run(script, *args, cwd):
    args = [str(a).replace("{tmp}", str(cwd)) for a in args]
    return subprocess.run([sys.executable, str(DIAGRAMS / script), *args],
                          cwd=cwd, capture_output=True, text=True, timeout=600)


def test_every_script_is_tested():
    assert sorted(p.name for p in DIAGRAMS.glob("*.py")) == sorted(SCRIPTS)


@pytest.mark.slow
@pytest.mark.parametrize("script", sorted(SCRIPTS))
def test_script_runs(script, tmp_path):
    r = _run(script, *SCRIPTS[script], cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr


@pytest.mark.slow
def test_hold_two_feet_output_and_recording(tmp_path):
    html = tmp_path / "hold.html"
    r = _run("hold_two_feet.py", "--duration", "0.2", "--html", html, cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    line = r.stdout.strip().splitlines()[-1]
    assert line.startswith("hold_two_feet: stood 0.20 s, CoM error max")
    error_mm = float(line.split("CoM error max ")[1].split(" mm")[0])
    assert error_mm < 10.0
    assert html.stat().st_size > 10_000 and "<html" in html.read_text()[:2000].lower()
