"""Every script in diagrams/ runs."""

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
    "custom_stabilizer.py": ["--duration", "0.2"],
    "render_diagram.py": ["--out", "{tmp}/diagram.dot", "--max-depth", "1"],
    "tessellation_study.py": ["--duration", "0.05", "--samples", "5"],
    "mpc_solver_study.py": ["--duration", "0.7", "--samples", "3", "--repeats", "1"],
    "motion_gain_study.py": ["--method", "scipy", "--dt", "0.004"],
    "own_robot.py": ["--duration", "0.2", "--out", "{tmp}/out"],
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


@pytest.mark.slow
def test_custom_stabilizer_stands_and_is_pushed(tmp_path):
    """The user's CoM PD (the stabilizer contract) on the station: it stands still
    (under 3 mm in 0.3 s) and a 150 N push from 0.2 s moves the CoM (over 5 mm)
    without a fall."""
    errors = {}
    for push in ("0", "150"):
        r = _run("custom_stabilizer.py", "--duration", "0.3", "--push", push, cwd=tmp_path)
        assert r.returncode == 0, r.stdout + r.stderr
        line = r.stdout.strip().splitlines()[-1]
        assert line.startswith("custom_stabilizer: stood 0.30 s, CoM error max"), line
        errors[push] = float(line.split("CoM error max ")[1].split(" mm")[0])
    assert errors["0"] < 3.0 and 5.0 < errors["150"] < 50.0, errors


def test_render_diagram_draws_the_station_as_a_block(tmp_path):
    """At depth 1 the station is one node with its exported ports, wired to the controller."""
    out = tmp_path / "diagram.dot"
    r = _run("render_diagram.py", "--out", out, "--max-depth", "1", cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    text = out.read_text()
    assert "name=station" in text and "name=whole_body_qp" in text
    assert "MultibodyPlant" not in text  # inside the station, not drawn at depth 1
    for port in ("measured_wrenches", "actuation", "push_total_force"):
        assert port in text


@pytest.mark.slow
def test_own_robot_writes_a_robot_file_for_a_urdf_and_stands_on_it(tmp_path):
    """`own_robot.py`: a robot file for JVRC-1's URDF given by its path, a scenario naming it,
    and a stand on it whose CoM stays within 5 mm of its start over 0.2 s."""
    import re

    r = _run("own_robot.py", "--duration", "0.2", "--out", tmp_path / "out", cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    robot_file = (tmp_path / "out" / "my_robot.yaml").read_text()
    assert "model: /" in robot_file and robot_file.split("model: ")[1].split("\n")[0].endswith("jvrc1.urdf")
    assert f"file: {tmp_path / 'out' / 'my_robot.yaml'}" in (tmp_path / "out" / "stand.yaml").read_text()
    m = re.search(r"CoM at \[([-0-9.e]+), ([-0-9.e]+), ([-0-9.e]+)\] m", r.stdout)
    assert m, r.stdout
    x, y, _ = (float(v) for v in m.groups())
    assert abs(x) < 0.005 and abs(y) < 0.005, r.stdout
