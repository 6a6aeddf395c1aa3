"""Loading a scenario: the schema check, `--set` overrides, Drake's typed loader, the dump.

`load_scenario(path, overrides)` reads the file (`files`: the text checks), applies
its `base:` (`base`) and the `--set key.path=value` overrides on the raw tree,
checks that tree against the schema (`_check`: every field known, every value of its
type, every `!Tag` one the field takes; the message names the file and the field),
hands it to Drake's `yaml_load_typed` and checks the values (`validation.validate`).
The raw tree's type tags are `tags`'; `_untag` turns a checked tree back into the YAML
Drake reads. `dump_scenario` writes a resolved scenario back (Drake's
`yaml_dump_typed`), as every run folder holds it.
"""

import dataclasses as dc
import math
import types
import typing
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from bfc_drake.config import base, files
from bfc_drake.config.errors import ScenarioError
from bfc_drake.config.schema import Scenario
from bfc_drake.config.tags import _Loader, _node_class, _TaggedMap
from bfc_drake.config.validation import validate

# ---------------------------------------------------------------------------
# Schema check: names the file and the field before Drake's loader sees the data.


def _type_name(t) -> str:
    return getattr(t, "__name__", str(t))


_EXPECTED = {float: "a number", int: "an integer", bool: "true or false", str: "a string", list: "a list"}


def _check(value, annotation, path: str, err):
    """Check raw YAML `value` against a type annotation; `err(path, msg)` raises."""
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin in (typing.Union, types.UnionType):
        members = [a for a in args if a is not type(None)]
        if value is None and type(None) in args:
            return
        if all(dc.is_dataclass(m) for m in members):
            if not isinstance(value, _TaggedMap):
                # Drake's convention (and `yaml_dump_typed`'s output): an untagged
                # mapping is the first member of the Union.
                return _check(value, members[0], path, err)
            for m in members:
                if m.__name__ == value.tag:
                    return _check(dict(value), m, path, err)
            err(path, f"unknown type tag !{value.tag}; expected one of "
                f"{', '.join('!' + m.__name__ for m in members)}")
        return _check(value, members[0], path, err)
    if isinstance(value, _TaggedMap) and not dc.is_dataclass(annotation):
        err(path, f"unexpected type tag: tag '!{value.tag}' not allowed here; expected "
            f"{_EXPECTED.get(origin or annotation, _type_name(annotation))}")
    if dc.is_dataclass(annotation):
        if not isinstance(value, dict):
            err(path, f"expected a mapping for {annotation.__name__}, got {value!r}")
        # A block may carry its own type's tag (`plant: !PlantConfig {...}`), as a Union
        # member does; `_untag` drops it for Drake, which takes a tag only on a Union.
        if isinstance(value, _TaggedMap) and value.tag != annotation.__name__:
            err(path, f"unexpected type tag: tag '!{value.tag}' not allowed here; expected "
                f"!{annotation.__name__}")
        hints = typing.get_type_hints(annotation)
        for key, sub in value.items():
            if key not in hints:
                err(f"{path}.{key}" if path else str(key), f"unknown field (allowed: {sorted(hints)})")
            _check(sub, hints[key], f"{path}.{key}" if path else key, err)
        return
    if origin is list:
        if not isinstance(value, list):
            err(path, f"expected a list, got {value!r}")
        for i, item in enumerate(value):
            _check(item, args[0], f"{path}[{i}]", err)
        return
    if annotation is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            err(path, f"expected a number, got {value!r}")
        if not math.isfinite(float(value)):
            err(path, f"must be finite, got {value!r}")
        return
    if annotation is int:
        if isinstance(value, bool) or not isinstance(value, int):
            err(path, f"expected an integer, got {value!r}")
        return
    if annotation is bool:
        if not isinstance(value, bool):
            err(path, f"expected true or false, got {value!r}")
        return
    if annotation is str:
        if not isinstance(value, str):
            err(path, f"expected a string, got {value!r}")
        return
    err(path, f"unsupported type {_type_name(annotation)}")


def _set_path(tree: dict, dotted: str, value, schema=None):
    """Set `a.b[1].c` in a nested raw YAML tree.

    A mapping or list the tree lacks on the way is first filled with its default
    (from the `schema` dataclass, `Scenario` by default), so that overriding one
    entry of a field the file leaves out keeps the other defaults.
    Raises KeyError or TypeError for a path that does not exist.
    """
    node = tree
    ann = Scenario if schema is None else schema
    default = None
    parts = dotted.replace("]", "").replace("[", ".").split(".")
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        key: typing.Any = int(part) if part.isdigit() else part
        if isinstance(node, list):
            if not isinstance(key, int) or key >= len(node):
                raise KeyError(dotted)
            child_ann = typing.get_args(ann)[0] if typing.get_origin(ann) is list else None
            child_default = None  # a list item's defaults are its own class's
        elif isinstance(node, dict):
            cls = _node_class(ann, node)
            hints = typing.get_type_hints(cls) if cls is not None else {}
            if cls is not None and not isinstance(default, cls):
                default = cls()
            child_ann = hints.get(key)
            child_default = getattr(default, key) if key in hints else None
        else:
            raise TypeError(dotted)
        if last:
            node[key] = value
            return
        if isinstance(node, dict) and key not in node:
            node[key] = _to_raw(child_default, child_ann) if child_default is not None else {}
        node, ann, default = node[key], child_ann, child_default


def _to_raw(obj, annotation):
    """A default value as raw YAML data (Union members tagged)."""
    if dc.is_dataclass(obj):
        hints = typing.get_type_hints(type(obj))
        data = {f.name: _to_raw(getattr(obj, f.name), hints[f.name]) for f in dc.fields(obj)}
        if typing.get_origin(annotation) in (typing.Union, types.UnionType):
            return _TaggedMap(type(obj).__name__, data)
        return data
    if isinstance(obj, list):
        item = typing.get_args(annotation)[0] if typing.get_origin(annotation) is list else None
        return [_to_raw(x, item) for x in obj]
    return obj


def _raw_from_defaults(scenario: Scenario) -> dict:
    return yaml.load(yaml_dump_typed(scenario), Loader=_Loader) or {}


def load_scenario(path=None, overrides=None) -> Scenario:
    """Load, override (`key.path=value`) and validate a scenario.

    A file's `base: <file>` starts from that file (`base`).

    Raises:
        ScenarioError: naming the file and the field, for a missing file, bad YAML,
            an unknown field, a wrong type, a non-finite number, a negative
            stiffness, an unknown contact name, a bad `base` and other inconsistent
            values.
    """
    label = str(path) if path is not None else "<default scenario>"
    err = _field_error(label)
    if path is None:
        raw = _raw_from_defaults(Scenario())
    else:
        raw = resolved_raw(Path(path), label)
    for item in overrides or []:
        key, value = files.parse_override(item, label, _Loader)
        if key == "base" or key.startswith(("base.", "base[")):
            err(key, "a file's base applies in the scenario file, not with --set")
        try:
            _set_path(raw, key, value)
        except (KeyError, IndexError, TypeError):
            err(key, "no such field to override")
    return finish_raw(raw, label)


def _field_error(label: str):
    """`err(field, msg)`: raises the ScenarioError `<label>: field '<field>': <msg>`."""

    def err(field, msg):
        raise ScenarioError(f"{label}: field '{field}': {msg}" if field else f"{label}: the top level: {msg}")

    return err


def resolved_raw(path: Path, label: str, chain: tuple = ()) -> dict:
    """The raw mapping of the scenario file at `path`, its `base:` applied (`base`)."""
    if not path.is_file():
        raise ScenarioError(f"{label}: file not found")
    raw = files.read_scenario_file(path, label, _Loader)
    _resolve_robot_file(raw, path)
    return base.apply_base(raw, path, label, chain, _load_base)


def _resolve_robot_file(raw, path: Path) -> None:
    """A `robot.file` is relative to the scenario file that names it: made absolute here,
    before a variant's `base:` merges files from other folders."""
    robot = raw.get("robot") if isinstance(raw, dict) else None
    file = robot.get("file") if isinstance(robot, dict) else None
    if isinstance(file, str) and file and not Path(file).is_absolute():
        robot["file"] = str((path.parent / file).resolve())


def _load_base(path: Path, chain: tuple) -> dict:
    """A base file's raw mapping (its own `base:` applied), checked as a scenario by itself."""
    raw = resolved_raw(path, str(path), chain)
    finish_raw(raw, str(path))  # the base is a valid scenario by itself
    return raw


def finish_raw(raw: dict, label: str) -> Scenario:
    """The `Scenario` of a raw mapping: schema check, Drake's typed loader, `validate`."""
    _check(raw, Scenario, "", _field_error(label))
    text = yaml.dump(_untag(raw, Scenario), sort_keys=False)
    try:
        scenario = yaml_load_typed(schema=Scenario, data=text, defaults=Scenario())
    except Exception as e:  # noqa: BLE001 - Drake raises plain RuntimeError/ValueError
        raise ScenarioError(f"{label}: {str(e).splitlines()[0]}") from None
    validate(scenario, label)
    return scenario


def _untag(node, annotation):
    """Turn the checked tree back into YAML that Drake's loader reads.

    A Union member keeps its tag; a block's own type tag (checked by `_check`) is
    dropped, an Optional block's included: Drake's loader reads a tag on a field that is
    not a Union as a field named `_tag`.
    """
    if isinstance(node, dict):
        cls = _node_class(annotation, node)
        hints = typing.get_type_hints(cls) if cls is not None else {}
        data = {k: _untag(v, hints.get(k)) for k, v in node.items()}
        # An Optional (`motion`) is no Union to Drake: its block's own tag is dropped too.
        members = [a for a in typing.get_args(annotation) if a is not type(None)]
        union = typing.get_origin(annotation) in (typing.Union, types.UnionType) and len(members) > 1
        return _Tagged(node.tag, data) if union and isinstance(node, _TaggedMap) else data
    if isinstance(node, list):
        item = typing.get_args(annotation)[0] if typing.get_origin(annotation) is list else None
        return [_untag(v, item) for v in node]
    return node


class _Tagged:
    def __init__(self, tag, value):
        self.tag, self.value = tag, value


def _represent_tagged(dumper, data):
    return dumper.represent_mapping("!" + data.tag, data.value)


yaml.add_representer(_Tagged, _represent_tagged)


def dump_scenario(s: Scenario) -> str:
    """The resolved scenario as YAML (written into every run folder)."""
    return yaml_dump_typed(s)
