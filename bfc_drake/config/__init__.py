"""The scenario: its typed configuration, loading, value checks and errors.

`schema` (the dataclasses, `Scenario` at the top, and their constants),
`constrained` (the constrained BFC's fields and checks), `loading`
(`load_scenario`, `dump_scenario`: the schema check, `--set`, Drake's typed
loader), `tags` (the raw YAML tree's type tags), `base` (the `base:` variants),
`files` (reading scenario text safely), `validation` (`validate`, the value checks
and the command-line values), `design_errors` (the fields of a failure at build
time) and `errors` (`ScenarioError`, `DesignError`). Imports `bfc_drake.math`,
`bfc`, `baseline`, `resources` and `robot` only.

The public names are re-exported here, lazily (a module `__getattr__`): importing
`bfc_drake.config.errors` alone, as the command line does before its heavy imports,
loads neither the schema nor Drake's YAML.

    from bfc_drake.config import load_scenario
    scenario = load_scenario("scenarios/a_two_feet_push.yaml", ["duration=1.0"])
"""

import importlib

_SCHEMA = (
    "BalanceForceConfig", "ConstrainedBalanceForceConfig", "ContactConfig", "EstimationConfig",
    "FeetDampingConfig", "HoldConfig", "HorizonBalanceForceConfig", "InitialConfig", "ModelErrorConfig",
    "MonitorConfig",
    "PlantConfig", "PushConfig", "RobotConfig", "Scenario", "SensorNoiseConfig", "StabilizerConfig",
    "SupportConfig", "TorqueConfig", "WholeBodyQpConfig",
)
_HOMES = {
    **{name: "schema" for name in _SCHEMA},
    "ConstraintQpConfig": "constrained",
    "HorizonQpConfig": "horizon",
    "DesignError": "errors",
    "ScenarioError": "errors",
    "dump_scenario": "loading",
    "load_scenario": "loading",
    "validate": "validation",
}

__all__ = sorted(_HOMES)


def __getattr__(name: str):
    if name not in _HOMES:
        raise AttributeError(f"module 'bfc_drake.config' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"bfc_drake.config.{_HOMES[name]}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted({*globals(), *_HOMES})
