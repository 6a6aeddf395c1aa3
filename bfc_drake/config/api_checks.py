"""The checks of a `Scenario` built in Python: the same as a scenario file's (`validate_scenario`).

A script that builds or edits a `Scenario` object skips the file's checks
(`loading.load_scenario`); a wrong type then surfaces deep in the build, as a pybind
"incompatible function arguments" or an `AttributeError`, or only after the diagram is
built. `validate_scenario(scenario)` runs the file's checks on the object instead, and
raises one `ScenarioError` (a `ValueError`) whose one-line message names the field as
the command line does: `Scenario 'a_two_feet_push': field 'time_step': expected a
number, got '0.001'`. `build_diagram`, `add_station`, `add_controller` and `run` call it
before any work.

It takes three steps, none of which touches the caller's object:

1. `_raw`: walk the object against the schema's annotations, strictly, into the raw
   tree a file would give (Union members tagged): a block holds an instance of its
   class (a Union field one of its members'; a dict in a block's place is refused,
   naming the class); a number is an int, a float or a NumPy number, never a bool or a
   string; a list is a list, a tuple or a 1-D NumPy array; an attribute that is no
   field of its block (a misspelt `scenario.time_stpe = ...`) is refused.
2. The file's schema check on that tree (`loading._check`: finiteness, the tags).
3. `validation.validate` on a typed copy of the tree (`_typed`): the values checks.

Step 3's copy stands in for Drake's `yaml_load_typed`, which the file's path runs
between 2 and 3 (`loading.finish_raw`): on a tree that passed 1 and 2 that loader
refuses nothing and only converts (ints to floats, blocks to dataclasses), but dumping
and re-parsing the tree as YAML text in Python costs 10 to 20 ms, where `_typed` takes
0.1 ms; the whole check costs about 1 ms plus `validate`'s own time (0.2 ms, 4 ms with a
`motion`). The tests check that both copies are the same scenario, of the same types.
"""

import dataclasses as dc
import functools
import numbers
import types
import typing

import numpy as np

from bfc_drake.config.errors import one_line
from bfc_drake.config.loading import _check, _field_error
from bfc_drake.config.schema import Scenario
from bfc_drake.config.tags import _node_class, _TaggedMap
from bfc_drake.config.validation import validate

_SHOWN_CHARS = 60  # a value in a message is cut to this many characters


def validate_scenario(scenario, label: str | None = None) -> None:
    """Check a `Scenario` built in Python as a scenario file is checked (module docstring).

    `label` starts the message (a file's path in the command line's); None:
    `Scenario '<name>'`. The scenario is not modified.

    Raises:
        ScenarioError: one line, `<label>: field '<field>': <what>`, for the first field
            that is of the wrong type or whose value a file would be refused for.
    """
    label = _default_label(scenario) if label is None else label
    err = _field_error(label)
    if not isinstance(scenario, Scenario):
        err("", f"expected a Scenario, got {_a_type(scenario)}")
    raw = _raw(scenario, Scenario, "", err)
    _check(raw, Scenario, "", err)
    validate(_typed(raw, Scenario), label)


def normalized(scenario: Scenario) -> Scenario:
    """A typed copy of a checked `scenario`, as a file loads it (tuples and arrays as lists,
    NumPy numbers and ints in float fields as floats). Raises as `validate_scenario` does
    for a field of the wrong type, without the values checks."""
    err = _field_error(_default_label(scenario))
    raw = _raw(scenario, Scenario, "", err)
    _check(raw, Scenario, "", err)
    return _typed(raw, Scenario)


def _default_label(scenario) -> str:
    """`Scenario '<name>'`, the name cut to 40 characters (on one line: `repr`)."""
    name = getattr(scenario, "name", None)
    if not isinstance(name, str):
        return "Scenario"
    shown = name if len(name) <= 40 else name[:40] + "..."
    return f"Scenario {shown!r}"


# ---------------------------------------------------------------------------
# Step 1: the strict walk from the typed object to the raw tree.


@functools.cache
def _hints(cls) -> dict:
    """A dataclass's field annotations (`typing.get_type_hints` is slow: once per class)."""
    return typing.get_type_hints(cls)


def _raw(value, annotation, path: str, err):
    """The raw YAML tree of `value`, checked strictly against `annotation`; `err` raises."""
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        return _raw_union(value, typing.get_args(annotation), path, err)
    if dc.is_dataclass(annotation):
        if not isinstance(value, annotation):
            err(path, f"expected {_a(annotation.__name__)}, got {_a_type(value)}")
        return _raw_fields(value, annotation, path, err)
    if origin is list:
        item = typing.get_args(annotation)[0]
        return [_raw(x, item, f"{path}[{i}]", err) for i, x in enumerate(_items(value, path, err))]
    scalar = _SCALARS.get(annotation)
    if scalar is None:
        err(path, f"unsupported type {annotation}")
    return scalar(value, path, err)


def _raw_union(value, members, path: str, err):
    """A Union field: None where the Union allows it, else one of its dataclasses (tagged, as
    `loading._to_raw` tags them) or its first member."""
    if value is None and type(None) in members:
        return None
    members = [m for m in members if m is not type(None)]
    classes = [m for m in members if dc.is_dataclass(m)]
    if not classes:
        return _raw(value, members[0], path, err)
    cls = type(value) if type(value) in classes else next((m for m in classes if isinstance(value, m)), None)
    if cls is None:
        expected = _a(classes[0].__name__) if len(classes) == 1 else \
            "one of " + ", ".join(m.__name__ for m in classes)
        err(path, f"expected {expected}, got {_a_type(value)}")
    return _TaggedMap(cls.__name__, _raw_fields(value, cls, path, err))


def _raw_fields(value, cls, path: str, err) -> dict:
    """The fields of the dataclass `cls` read from `value` (an instance of it), each checked;
    an attribute that is no field of `cls` is refused as a file's unknown key is."""
    hints = _hints(cls)
    for name in getattr(value, "__dict__", {}):
        if name not in hints and not name.startswith("_"):
            err(_join(path, name), f"unknown field of {cls.__name__} (allowed: {sorted(hints)})")
    out = {}
    for name, annotation in hints.items():
        if not hasattr(value, name):
            err(_join(path, name), f"missing (a field of {cls.__name__})")
        out[name] = _raw(getattr(value, name), annotation, _join(path, name), err)
    return out


def _items(value, path: str, err):
    """The items of a list field: a list, a tuple or a 1-D NumPy array."""
    if isinstance(value, list | tuple):
        return value
    if isinstance(value, np.ndarray):
        if value.ndim != 1:
            err(path, f"expected a list (or a 1-D array), got a {value.ndim}-D array of shape "
                f"{value.shape}")
        return value
    err(path, f"expected a list, got {_shown(value)}")


def _is_bool(value) -> bool:
    return isinstance(value, bool | np.bool_)


def _float(value, path: str, err) -> float:
    """A number: an int, a float or a NumPy number (not a bool), as a Python float."""
    if _is_bool(value) or not isinstance(value, numbers.Real):
        err(path, f"expected a number, got {_shown(value)}")
    try:
        return float(value)
    except OverflowError:  # an int beyond the floats
        err(path, f"must be finite, got {_shown(value)}")


def _int(value, path: str, err) -> int:
    if _is_bool(value) or not isinstance(value, numbers.Integral):
        err(path, f"expected an integer, got {_shown(value)}")
    return int(value)


def _bool(value, path: str, err) -> bool:
    if not _is_bool(value):
        err(path, f"expected true or false, got {_shown(value)}")
    return bool(value)


def _str(value, path: str, err) -> str:
    if not isinstance(value, str):
        err(path, f"expected a string, got {_shown(value)}")
    return str(value)


_SCALARS = {float: _float, int: _int, bool: _bool, str: _str}


# ---------------------------------------------------------------------------
# Step 3: the typed copy of a checked raw tree (what Drake's typed loader makes of it).


def _typed(node, annotation):
    """The dataclasses of a raw tree that passed `_raw` and `loading._check`."""
    if isinstance(node, dict):
        cls = _node_class(annotation, node)
        hints = _hints(cls)
        return cls(**{name: _typed(value, hints[name]) for name, value in node.items()})
    if isinstance(node, list):
        item = typing.get_args(annotation)[0]
        return [_typed(x, item) for x in node]
    return node  # a scalar, already of its field's Python type (`_raw`)


# ---------------------------------------------------------------------------
# Messages.


def _join(path: str, name: str) -> str:
    return f"{path}.{name}" if path else name


def _a(name: str) -> str:
    return f"{'an' if name[:1].lower() in 'aeiou' else 'a'} {name}"


def _a_type(value) -> str:
    """`a dict`, `an object`, `None`: what was found in a block's place."""
    return "None" if value is None else _a(type(value).__name__)


def _shown(value) -> str:
    """`repr(value)` on one line, cut to `_SHOWN_CHARS`."""
    text = one_line(repr(value))
    return text if len(text) <= _SHOWN_CHARS else text[:_SHOWN_CHARS] + "..."
