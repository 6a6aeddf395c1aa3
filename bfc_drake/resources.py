"""Paths of the package data: the one place that knows where the models and scenarios are.

- `MODELS_DIR`: the model files (not a Python package): the humanoid (`humanoid.sdf`),
  the visible supports (`environment/<kind>.sdf`) and the contact-patch meshes.
- `MESH_DIR`: the contact-patch meshes (`contact_model.patch_layout`).
- `PACKAGE_XML`: the `package.xml` of the ROS package `bfc_models`, for Drake's
  `PackageMap` (`package://bfc_models/...` URLs).
- `ROBOTS_DIR`: the robot presets (`<preset>.yaml`, `robot.presets`); `preset_names()`
  their names.
- `SCENARIOS_DIR`: the shipped scenario files (YAML).
- `DEFAULT_SCENARIO`: the scenario `bfc-drake run` takes when given none.

The data is package data (`bfc_drake/models/`, `bfc_drake/robots/`, `bfc_drake/scenarios/`,
listed in `pyproject.toml`), so a wheel or a non-editable install carries it; the
repository's top-level `models` and `scenarios` are links to these folders. Pure pathlib: importing
this module loads nothing else.
"""

from pathlib import Path

_DATA_ROOT = Path(__file__).resolve().parent  # the package

MODELS_DIR = _DATA_ROOT / "models"
MESH_DIR = MODELS_DIR / "meshes"
PACKAGE_XML = MODELS_DIR / "package.xml"
ROBOTS_DIR = _DATA_ROOT / "robots"
SCENARIOS_DIR = _DATA_ROOT / "scenarios"
DEFAULT_SCENARIO = SCENARIOS_DIR / "stand_two_feet.yaml"


def preset_names() -> tuple[str, ...]:
    """The robot presets shipped with the package (the stems of `ROBOTS_DIR/*.yaml`), sorted."""
    return tuple(sorted(p.stem for p in ROBOTS_DIR.glob("*.yaml")))
