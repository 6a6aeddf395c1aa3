"""`bfc-drake compare`: the BFC, the constrained BFC and/or the feet-damping baseline on
one scenario (`bfc_drake.experiments.compare`)."""

import sys
from pathlib import Path

from bfc_drake.cli.common import (
    EXIT_INTERNAL,
    EXIT_OK,
    interrupted,
    load_scenario_arg,
    one_line,
    prepare_out_dir,
    refuse_record_twice,
    verdict,
)


def cmd_compare(args) -> int:
    from bfc_drake.config.command_line import RUN_FOLDER_ENTRIES
    from bfc_drake.config.errors import ScenarioError
    from bfc_drake.experiments.compare import (
        CONTROLLERS,
        LABELS,
        MotionControllerError,
        compare,
        controller_variants,
    )

    controllers = None
    if args.controllers is not None:
        controllers = tuple(c.strip() for c in args.controllers.split(","))
        bad = [c for c in controllers if c not in CONTROLLERS]
        if bad or len(set(controllers)) != len(controllers):
            raise ScenarioError(f"{args.label}: field '--controllers': expected distinct names from "
                                f"{', '.join(CONTROLLERS)}, got {args.controllers!r}")
    scenario = load_scenario_arg(args)
    if controllers is None:  # the paper's pair; with a motion, the scenario's BFC (the baseline's is static)
        controllers = ("bfc",) if scenario.motion is not None else ("bfc", "feet_damping")
    refuse_record_twice(args)
    if args.no_record:
        scenario.record = False
    try:
        controller_variants(scenario, controllers)
    except MotionControllerError as e:
        raise ScenarioError(f"{args.label}: field '--controllers': {e}") from None
    except ValueError as e:  # not a BFC scenario
        raise ScenarioError(f"{args.label}: field 'stabilizer': {e}") from None
    out = prepare_out_dir(args, Path("runs") / f"compare_{scenario.name}", subfolders=controllers,
                          below=[*(f"{c}/{e}" for c in controllers for e in RUN_FOLDER_ENTRIES),
                                 "comparison.json"])
    result = compare(scenario, out, controllers=controllers)
    for key, r in result["runs"].items():
        print(f"{LABELS[key]}: " + verdict(r.metrics, out / key), flush=True)
    code = interrupted("the run folders hold the runs up to then; no comparison written")
    if code is not None:
        return code
    print(f"comparison: {out / 'comparison.md'}", flush=True)
    failed = [k for k, r in result["runs"].items() if r.metrics.get("error")]
    for k in failed:
        print(f"error: {LABELS[k]}: {one_line(result['runs'][k].metrics['error'])}", file=sys.stderr)
    return EXIT_INTERNAL if failed else EXIT_OK
