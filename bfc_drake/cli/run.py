"""`bfc-drake run`: simulate a scenario and write its run folder (with `--live`, Meshcat
served until Ctrl-C)."""

import sys
import time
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
from bfc_drake.loop import interrupt

CAMERA_VIEWS = ("three_quarter", "side", "front")  # = replay_markers.CAMERA_VIEWS (no pydrake here)
DEFAULT_CAMERA = "three_quarter"


def cmd_run(args) -> int:
    from bfc_drake.config.command_line import RUN_FOLDER_ENTRIES, check_cli_number, check_port_free
    from bfc_drake.config.errors import ScenarioError
    from bfc_drake.loop import simulate

    if args.port is not None:
        if not args.live:
            raise ScenarioError(f"{args.label}: field '--port': applies with --live only")
        check_cli_number(args.label, "--port", args.port, minimum=0, integer=True, maximum=65535)
    scenario = load_scenario_arg(args)
    refuse_record_twice(args)
    record = False if args.no_record else None
    if args.camera is not None and not args.live and not (scenario.record if record is None else record):
        why = "--no-record" if args.no_record else "the scenario's record: false"
        raise ScenarioError(f"{args.label}: field '--camera': sets the recording's camera, and this run "
                            f"records nothing ({why}; no --live)")
    if args.live and args.port is not None:
        check_port_free(args.label, args.port)
    out = prepare_out_dir(args, Path("runs") / scenario.name, below=RUN_FOLDER_ENTRIES)
    # A second signal between the run's end and its report is recorded, not raised: the report
    # says what the folder holds (the build's own signals still raise at once).
    with interrupt.deferred():
        try:
            result = simulate.run(scenario, out, record=record, camera=args.camera or DEFAULT_CAMERA,
                                  live=args.live, port=args.port)
        except simulate.MeshcatPortError as e:  # taken since the check, or none free from 7000
            where = f"port {e.port}" if e.port is not None else "any port from 7000 (the default)"
            raise ScenarioError(f"{args.label}: field '--port': Meshcat cannot serve on {where} of "
                                f"localhost ({e}); give another, or --port 0 for any free one") from None
        print(verdict(result.metrics, out), flush=True)
        code = interrupted()
    if code is not None:
        return code
    status = EXIT_OK
    if result.metrics.get("error"):
        print(f"error: {one_line(result.metrics['error'])}", file=sys.stderr)
        status = EXIT_INTERNAL
    if args.live and result.handles is not None and result.handles.meshcat is not None:
        wait_for_interrupt(result.handles.meshcat)
    return status


def wait_for_interrupt(meshcat) -> None:
    """Keep `meshcat` served (the run's files are written) until Ctrl-C."""
    print(f"Meshcat: {meshcat.web_url()} (the run is over and its files are written; "
          "the recording plays in the browser; Ctrl-C to quit)", file=sys.stderr, flush=True)
    # The command line's handlers (bfc_drake.loop.interrupt) record the first SIGINT/SIGTERM.
    while interrupt.requested() is None:
        time.sleep(0.2)
    print("", file=sys.stderr)
