"""What the robot presets' tests share: a scenario run through the command line, and the
contact plates' F/T readings of a robot standing still with its joints locked."""

from __future__ import annotations

import contextlib
import dataclasses as dc
import json
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from bfc_drake import cli
from bfc_drake.config.loading import load_scenario
from bfc_drake.loop.station import add_station


def run_output(capsys, scenario: Path, out: Path, *overrides) -> str:
    """`bfc-drake run SCENARIO --no-record --set ... --out OUT` (it must exit 0): its stdout."""
    sets = [a for o in overrides for a in ("--set", o)]
    assert cli.main(["run", str(scenario), "--no-record", *sets, "--out", str(out)]) == 0
    return capsys.readouterr().out


def run_metrics(capsys, scenario: Path, out: Path, *overrides) -> dict:
    """`run_output`'s run, its metrics.json."""
    run_output(capsys, scenario, out, *overrides)
    return json.loads((out / "metrics.json").read_text())


def locked_stand_readings(stand: Path, duration: float) -> tuple[np.ndarray, float]:
    """(n, 6) the noiseless F/T readings of `stand`'s contacts after `duration` s with every
    one-degree-of-freedom joint locked (a rigid robot on its compliant feet, SAP stiction),
    and the robot's mass (kg)."""
    scenario = load_scenario(str(stand))
    scenario = dc.replace(scenario, plant=dc.replace(scenario.plant, friction_model="stiction"),
                          sensor_noise=dc.replace(scenario.sensor_noise, force_std=0.0, torque_std=0.0))
    builder = DiagramBuilder()
    station = add_station(builder, scenario)
    simulator = Simulator(builder.Build())
    context = simulator.get_mutable_context()
    plant, plant_context = station.plant, station.plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, station.robot, station.q0)
    for i in plant.GetJointIndices(station.robot):
        if plant.get_joint(i).num_velocities() == 1:
            plant.get_joint(i).Lock(plant_context)
    station.actuation_input.FixValue(station.diagram.GetMyMutableContextFromRoot(context),
                                     np.zeros(plant.num_actuators()))
    simulator.AdvanceTo(duration)
    wrenches = station.true_wrenches.Eval(station.diagram.GetMyContextFromRoot(context)).reshape(-1, 6)
    return wrenches, plant.CalcTotalMass(plant_context, [station.robot])


@contextlib.contextmanager
def fresh_robot_caches():
    """The presets' and the robot checks' caches cleared around the block, for a test that
    changes what a preset resolves to (a package made missing, a patched presets folder):
    its loads are its own, and the tests after it load the real presets again."""
    from bfc_drake.config import validation
    from bfc_drake.robot import presets

    caches = (presets.load_preset, validation.robot_bodies, validation.robot_model_problem)
    for cache in caches:
        cache.cache_clear()
    try:
        yield
    finally:
        for cache in caches:
            cache.cache_clear()
