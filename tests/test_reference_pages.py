"""The generated reference pages of the documentation site (`bfc_drake.cli.reference_pages`):
the committed pages are a fresh generation's, and they name every command-line option of
every subcommand and every field of every dataclass a scenario holds. No pydrake, no run."""

import argparse
import dataclasses as dc
import re
import typing
from pathlib import Path

import pytest

from bfc_drake.cli import reference_pages as rp
from bfc_drake.cli.parser import make_parser
from bfc_drake.config.schema import Scenario

DOCS = Path(__file__).resolve().parents[1] / "docs"


def committed(rel: str) -> str:
    path = DOCS / rel
    assert path.is_file(), f"docs/{rel} is missing: python -m bfc_drake.cli.reference_pages writes it"
    return path.read_text(encoding="utf-8")


@pytest.mark.parametrize("rel", sorted(rp.pages()))
def test_committed_page_is_up_to_date(rel):
    assert committed(rel) == rp.pages()[rel], (
        f"docs/{rel} is out of date: run `python -m bfc_drake.cli.reference_pages` and commit it")


def test_check_mode_reports_a_stale_page(tmp_path):
    assert rp.main(["--docs", str(tmp_path)]) == 0 and rp.main(["--docs", str(tmp_path), "--check"]) == 0
    (tmp_path / rp.CLI_PAGE).write_text("# stale\n", encoding="utf-8")
    assert rp.main(["--docs", str(tmp_path), "--check"]) == 1


def test_cli_page_has_every_option_of_every_subcommand():
    page = committed(rp.CLI_PAGE)
    sections = re.split(r"^## ", page, flags=re.M)
    by_command = {s.split("`")[1].removeprefix("bfc-drake "): s for s in sections[1:]}
    parser = make_parser()
    subs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
    assert set(by_command) == set(subs)
    missing = []
    for name, sub in subs.items():
        for action in sub._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            names = action.option_strings or [action.metavar or action.dest.upper()]
            missing += [f"{name} {n}" for n in names if f"`{n}`" not in by_command[name]]
    assert not missing, f"docs/{rp.CLI_PAGE} misses {missing}"


def _dataclasses():
    """Every dataclass a scenario holds, walked here apart from the generator's own walk."""
    seen, todo = [], [Scenario]
    while todo:
        cls = todo.pop()
        if cls in seen:
            continue
        seen.append(cls)
        for f in dc.fields(cls):
            stack = [typing.get_type_hints(cls)[f.name]]
            while stack:
                t = stack.pop()
                if isinstance(t, type) and dc.is_dataclass(t):
                    todo.append(t)
                stack += list(typing.get_args(t))
    return seen


def test_scenario_page_has_every_field_of_every_dataclass():
    page = committed(rp.SCENARIO_PAGE)
    sections = {s.split("\n", 1)[0].strip(): s for s in re.split(r"^## ", page, flags=re.M)[1:]}
    classes = _dataclasses()
    assert len(classes) >= 20
    missing = []
    for cls in classes:
        section = sections.get(cls.__name__)
        if section is None:
            missing.append(cls.__name__)
            continue
        missing += [f"{cls.__name__}.{f.name}" for f in dc.fields(cls) if f"| `{f.name}` |" not in section]
    assert not missing, f"docs/{rp.SCENARIO_PAGE} misses {missing}"


def test_bounds_are_read_from_the_checks():
    """A few bounds as the checks state them, one per kind of check the generator reads."""
    page = committed(rp.SCENARIO_PAGE)

    def row(cls, field):
        section = re.split(r"^## ", page, flags=re.M)
        text = next(s for s in section if s.startswith(cls + "\n"))
        return next(line for line in text.splitlines() if line.startswith(f"| `{field}` |"))

    assert "> 0" in row("ContactConfig", "stiffness")                  # positive(...)
    assert "each in \\[-360, 360\\]" in row("ContactConfig", "rpy_deg")  # _each(...)
    assert "must lie in \\[0, 1)" in row("FeetDampingConfig", "vel_filter_gain")  # err(f"{prefix}...")
    assert "must lie in \\[3, 64\\]" in row("HorizonBalanceForceConfig", "friction_facets")
    assert "must lie in \\[0.2, 60.0\\]" in row("ContactEventConfig", "ramp")     # a table of bounds
    assert "≥ 0" in row("HoldConfig", "kp")                                 # a loop over dc.fields
    assert "must lie in (0, 1)" in row("LoadWeighting", "floor")           # a class's problems()
