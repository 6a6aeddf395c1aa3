#!/usr/bin/env python3
"""Render a scenario's closed-loop Diagram to an image (docs/diagram.png).

`build_diagram(scenario)`'s `GetGraphvizString(max_depth=...)`: at depth 1 the
station is one block with its exported ports (docs/composing.md), at
depth 2 its plant, SceneGraph, F/T sensors and push generator are drawn inside it.
An output ending in `.dot` gets the Graphviz text; any other suffix (png, svg, pdf)
is drawn by Graphviz's `dot`, which must be installed (Debian: `apt-get install
graphviz`).

    python diagrams/render_diagram.py [SCENARIO] [--out docs/diagram.png] [--max-depth 2]

Without SCENARIO: the default scenario (`Scenario()`: hold stabilizer, two feet).
"""

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

from bfc_drake import build_diagram, load_scenario


def graphviz(scenario_path: str | None, max_depth: int) -> str:
    """The Graphviz text of the scenario's closed loop, MultibodyPlant split into its
    inputs and outputs (fewer crossing edges)."""
    handles = build_diagram(load_scenario(scenario_path))
    return handles.diagram.GetGraphvizString(max_depth=max_depth, options={"station/plant/split": "I/O"})


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default=None, help="scenario file (default: Scenario())")
    parser.add_argument("--out", type=Path, default=Path("docs/diagram.png"))
    parser.add_argument("--max-depth", type=int, default=2,
                        help="nesting levels drawn (1: the station as one block)")
    parser.add_argument("--dpi", type=int, default=72, help="resolution of a raster image")
    args = parser.parse_args(argv)
    text = graphviz(args.scenario, args.max_depth)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    if args.out.suffix == ".dot":
        args.out.write_text(text)
    else:
        if shutil.which("dot") is None:
            print("error: render_diagram: Graphviz's `dot` is not installed (write a .dot file instead)",
                  file=sys.stderr)
            return 2
        fmt = args.out.suffix.lstrip(".") or "png"
        subprocess.run(["dot", f"-T{fmt}", f"-Gdpi={args.dpi}", "-o", str(args.out)], input=text,
                       text=True, check=True)
    print(f"render_diagram: {args.out} ({args.out.stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
