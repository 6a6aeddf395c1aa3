"""`main`: the command line's entry point, its error handling and exit codes (docs/command_line.md,
"Exit codes"; `bfc_drake.cli`)."""

import contextlib
import os
import sys
import traceback

from bfc_drake.cli.common import EXIT_BAD_INPUT, EXIT_INTERNAL, one_line, remove_created
from bfc_drake.cli.parser import make_parser
from bfc_drake.loop import interrupt


def main(argv=None) -> int:
    """The command line. SIGINT/SIGTERM: see `bfc_drake.loop.interrupt` (exit 128 + signal)."""
    restore = interrupt.install()
    state = {}
    try:
        try:
            return _main(argv, state)
        except interrupt.Interrupted as e:
            when = " before a run started" if interrupt.runs_started() == 0 else ""
            print(f"error: interrupted by {interrupt.name(e.signum)}{when}", file=sys.stderr,
                  flush=True)
            if "args" in state and interrupt.runs_started() == 0:
                remove_created(state["args"])
            return interrupt.exit_code(e.signum)
    finally:
        restore()


@contextlib.contextmanager
def _cache_setting(no_cache: bool):
    """`--no-cache`: the design cache off for the command (and the batch workers it starts,
    which inherit the environment), then as it was (`main` also runs in-process)."""
    from bfc_drake import design_cache

    before = os.environ.get(design_cache.ENV_VAR)
    if no_cache:
        design_cache.disable()
    try:
        yield
    finally:
        if before is None:
            os.environ.pop(design_cache.ENV_VAR, None)
        else:
            os.environ[design_cache.ENV_VAR] = before


def _main(argv, state: dict) -> int:
    try:
        args = make_parser().parse_args(argv)
    except SystemExit as e:  # --help (0) or a bad argument (2, one line already printed)
        return e.code if isinstance(e.code, int) else EXIT_BAD_INPUT
    args.label, args.created = f"bfc-drake {args.command}", []  # until a scenario file names it
    state["args"] = args
    from bfc_drake.config.errors import DesignError, ScenarioError

    try:
        with _cache_setting(getattr(args, "no_cache", False)):
            return args.func(args)
    except DesignError as e:
        remove_created(args)
        print(f"error: {one_line(e.with_label(args.label, getattr(e, 'prefix', None)))}",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    except ScenarioError as e:
        remove_created(args)
        print(f"error: {one_line(e)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as e:  # noqa: BLE001 - an internal error: report it, exit 1
        if interrupt.requested() is not None:  # e.g. an import broken by a second signal
            raise interrupt.Interrupted(interrupt.requested()) from None
        traceback.print_exc()
        print(f"error: internal error: {one_line(f'{type(e).__name__}: {e}')}", file=sys.stderr)
        return EXIT_INTERNAL
