"""bfc_drake: the balance-force controller of Hamze et al. 2022 on Drake.

The public API (docs/composing.md), imported on first use so that
`import bfc_drake` stays light (the command line installs its signal handlers
before pydrake is imported, `bfc_drake.loop.interrupt`):

    scenario = bfc_drake.load_scenario("scenarios/a_two_feet_push.yaml")
    bfc_drake.validate(scenario)      # a Scenario built or edited in Python: the file's checks
    handles = bfc_drake.build_diagram(scenario)          # or, composed:
    builder = DiagramBuilder()
    station = bfc_drake.add_station(builder, scenario)    # plant, F/T, pushes, Meshcat
    controller = bfc_drake.add_controller(builder, station, scenario, stabilizer=None)
    result = bfc_drake.run(scenario, "runs/a")            # simulate, write the run folder

The systems (LeafSystems) are exported by their class names.

One BLAS thread unless the environment says otherwise: every matrix here is
small (the LQR's Riccati pencil is 144 × 144 with four contacts), and on a loaded
2-core machine OpenBLAS's threads turned the 15 ms LQR synthesis into 0.7–1.3 s. Set
before numpy is imported (the command line imports this package first).
"""

import importlib
import os
import time

IMPORTED_AT = time.perf_counter()  # the command line's start, for its estimates of wall time

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

# name -> (module, attribute)
_EXPORTS = {
    "load_scenario": ("bfc_drake.config.loading", "load_scenario"),
    "validate": ("bfc_drake.config.api_checks", "validate_scenario"),
    "ScenarioError": ("bfc_drake.config.errors", "ScenarioError"),
    "Scenario": ("bfc_drake.config.schema", "Scenario"),
    "add_station": ("bfc_drake.loop.station", "add_station"),
    "assemble_plant": ("bfc_drake.plant.assembly", "assemble_plant"),
    "set_initial_state": ("bfc_drake.loop.diagram", "set_initial_state"),
    "Station": ("bfc_drake.loop.station", "Station"),
    "PlantParts": ("bfc_drake.plant.assembly", "PlantParts"),
    "add_controller": ("bfc_drake.loop.controller", "add_controller"),
    "build_diagram": ("bfc_drake.loop.diagram", "build_diagram"),
    "Controller": ("bfc_drake.loop.controller", "Controller"),
    "DiagramHandles": ("bfc_drake.loop.diagram", "DiagramHandles"),
    "run": ("bfc_drake.loop.simulate", "run"),
    # the systems
    "StateEstimator": ("bfc_drake.systems.sensors", "StateEstimator"),
    "ForceTorqueSensors": ("bfc_drake.systems.sensors", "ForceTorqueSensors"),
    "PushGenerator": ("bfc_drake.systems.push", "PushGenerator"),
    "HoldStabilizer": ("bfc_drake.systems.hold_stabilizer", "HoldStabilizer"),
    "BalanceForceController": ("bfc_drake.systems.balance_force", "BalanceForceController"),
    "ConstrainedBalanceForceController": ("bfc_drake.systems.constrained_balance_force",
                                          "ConstrainedBalanceForceController"),
    "HorizonBalanceForceController": ("bfc_drake.systems.horizon_balance_force",
                                      "HorizonBalanceForceController"),
    "FeetDampingStabilizer": ("bfc_drake.systems.feet_damping", "FeetDampingStabilizer"),
    "InternalForceRegulator": ("bfc_drake.systems.internal_force_regulator", "InternalForceRegulator"),
    "WholeBodyQP": ("bfc_drake.systems.whole_body_qp", "WholeBodyQP"),
    "PassivityTorqueController": ("bfc_drake.systems.passivity", "PassivityTorqueController"),
    "ControlHold": ("bfc_drake.systems.actuation_hold", "ControlHold"),
    "RunLogger": ("bfc_drake.systems.logger", "RunLogger"),
    "ReplayMarkers": ("bfc_drake.systems.replay_markers", "ReplayMarkers"),
}

__all__ = list(_EXPORTS)


def __getattr__(name):
    """The public names, imported from their modules on first access."""
    try:
        module, attr = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'bfc_drake' has no attribute '{name}'") from None
    value = getattr(importlib.import_module(module), attr)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
