"""The robot presets: `bfc_drake/robots/<preset>.yaml`, each a `Robot` record.

A preset file holds a robot's numbers (`PresetFile`, read with Drake's typed loader):
the model's URL and package files (paths relative to the preset file, or installed
Python packages), the floating base, the contacts (with the contact plates the project
adds), the posture seed, the joints the model leaves unactuated and what is dropped from
or locked in its text.
`load_preset(name)` returns its `Robot`, once per process (the record's caches, such as
the kinematic reach, key on it). A scenario names its preset in `robot.preset`
(`config.schema.RobotConfig`; an unknown one is refused by `config.validation`).
"""

import dataclasses as dc
import functools
import typing
from pathlib import Path

from pydrake.common.yaml import yaml_load_typed

from bfc_drake.resources import ROBOTS_DIR, preset_names  # noqa: F401 - re-exported
from bfc_drake.robot.record import DEFAULT_MIRRORED_JOINTS, DEFAULT_PLATE_THICKNESS, ContactSpec, Robot


@dc.dataclass
class ContactEntry:
    """One contact of a preset file: `record.ContactSpec`'s fields."""

    name: str = ""
    kind: str = "sole"
    side: str = ""
    body: str = ""
    frame: str = ""
    weld: str = ""
    size: list[float] = dc.field(default_factory=list)
    frame_pose: typing.Optional[list[float]] = None
    limb: str = ""


@dc.dataclass
class PresetFile:
    """A preset file: `record.Robot`'s fields, as YAML."""

    model: str = ""
    package_xmls: list[str] = dc.field(default_factory=list)
    base_body: str = ""
    contacts: list[ContactEntry] = dc.field(default_factory=list)
    side_prefixes: dict[str, str] = dc.field(default_factory=dict)
    mirrored_side: str = ""
    mirrored_joints: list[str] = dc.field(default_factory=lambda: list(DEFAULT_MIRRORED_JOINTS))
    posture_seed: dict[str, float] = dc.field(default_factory=dict)
    reaching_arm: dict[str, float] = dc.field(default_factory=dict)
    actuated_joints: list[str] = dc.field(default_factory=list)
    drop_mimic_tags: bool = False
    drop_collisions: bool = False
    locked_joints: list[str] = dc.field(default_factory=list)
    python_packages: list[str] = dc.field(default_factory=list)
    distribution_packages: dict[str, str] = dc.field(default_factory=dict)
    pip_extra: str = ""
    plate_mass: float = 0.0
    plate_thickness: float = DEFAULT_PLATE_THICKNESS


@functools.cache
def load_preset(name: str) -> Robot:
    """The `Robot` of preset `name` (`bfc_drake/robots/<name>.yaml`).

    Raises:
        ValueError: for a name that is not a shipped preset (`preset_names`).
    """
    if name not in preset_names():
        raise ValueError(f"unknown robot preset '{name}', allowed: {list(preset_names())}")
    return _robot_from_file(ROBOTS_DIR / f"{name}.yaml", name)


@functools.cache
def load_robot_file(path: str) -> Robot:
    """The `Robot` of a robot file of one's own (`PresetFile`'s format; `RobotConfig.file`),
    named by its file's stem. A `model` that is not a `package://` URL is a path relative to
    the file.

    Raises:
        ValueError: the file is missing or not a robot file (Drake's typed loader's message).
    """
    file = Path(path)
    if not file.is_file():
        raise ValueError(f"{path}: no such file")
    try:
        return _robot_from_file(file, file.stem)
    except RuntimeError as e:  # Drake's typed loader: an unknown field, a wrong type
        raise ValueError(f"{path}: {str(e).splitlines()[0]}") from None


def _robot_from_file(path: Path, name: str) -> Robot:
    f = yaml_load_typed(schema=PresetFile, filename=str(path))
    model = f.model
    if model and not model.startswith("package://"):
        model = str((path.parent / model).resolve())
    contacts = {c.name: ContactSpec(
        name=c.name, kind=c.kind, body=c.body, frame=c.frame, weld=c.weld, size=tuple(c.size),
        side=c.side, frame_pose=None if c.frame_pose is None else tuple(c.frame_pose), limb=c.limb)
        for c in f.contacts}
    return Robot(
        name=name, model_url=model,
        package_xmls=tuple(str((path.parent / p).resolve()) for p in f.package_xmls),
        base_body=f.base_body, contacts=contacts, posture_seed=dict(f.posture_seed),
        reaching_arm=dict(f.reaching_arm), side_prefixes=dict(f.side_prefixes),
        mirrored_side=f.mirrored_side, mirrored_joints=tuple(f.mirrored_joints),
        actuated_joints=tuple(f.actuated_joints), drop_mimic_tags=f.drop_mimic_tags,
        drop_collisions=f.drop_collisions, locked_joints=tuple(f.locked_joints),
        python_packages=tuple(f.python_packages),
        distribution_packages=dict(f.distribution_packages), pip_extra=f.pip_extra, plate_mass=f.plate_mass,
        plate_thickness=f.plate_thickness)
