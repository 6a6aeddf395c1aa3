"""Command line: `bfc-drake run | compare | tune | bench | batch | reproduce | atlas`.

    bfc-drake run [SCENARIO] [--out DIR] [--set key.path=value ...] [--no-record]
                  [--camera three_quarter|side|front] [--live [--port N]]
    bfc-drake compare [SCENARIO] [--out DIR] [--set ...] [--no-record] [--controllers LIST]
    bfc-drake tune [SCENARIO] [--out DIR] [--set ...]
    bfc-drake bench [SCENARIO | --all] [--controllers LIST] [--duration S] [--set ...] [--compare-layout]
    bfc-drake batch SCENARIO [SCENARIO ...] [--out DIR] [--set ...] [--bench]
    bfc-drake reproduce [--out DIR] [--quick] [--set ...] [--controllers LIST]
    bfc-drake atlas [SCENARIO] [--controllers ...] [--directions 8] [--stiffness-errors ...]
        [--resolution 10] [--resume]
    bfc-drake atlas --render ATLAS_JSON [--out DIR]
    (batch, reproduce, atlas, bench --batch: [--workers N] [--scheduler ADDR [--connect-timeout S]]
        [--timeout S])

Exit codes (docs/command_line.md, "Exit codes"): 0 when the run completed, whether or not the
robot fell; 2 for bad input (one line `error: <file>: field '<field>': ...`, no
traceback, before any work); 1 for an internal error or a failure to write the run
folder, after writing what could be written; 130 / 143 after SIGINT / SIGTERM, once
the interrupted run's folder is written.

One module per command (`run`, `compare`, `tune`, `bench`, `batch`, `reproduce`,
`atlas`: its `cmd_*`), `common` (the scenario argument, the output folder, the verdict
line, the exit codes), `parser` (the arguments) and `main` (the entry point: errors and
exit codes). Heavy modules (pydrake, the simulation, Dask) are imported inside the
functions that need them, after the signal handlers are in (`bfc_drake.loop.interrupt`):
a SIGINT during those imports exits cleanly, and `--help` imports none of them.
"""

import sys

from bfc_drake.loop import interrupt

# The console script imports this package first; `python -m bfc_drake.cli` imports it
# while sys.argv[0] is still "-m" (Python's -m). As early as possible: a signal from
# here on is handled.
if sys.argv[0].endswith("bfc-drake") or sys.argv[0] == "-m":
    interrupt.install()

from bfc_drake.cli.main import main  # noqa: E402


def entry() -> int:
    """The console script: `main()`, then the exit with its code. The work is done and the
    code decided: a further SIGINT or SIGTERM during the interpreter's teardown (pydrake's and
    numba's, about 0.4 s) is ignored, where Python's own handler, back by then, would end the
    process with -2 instead of 130."""
    import signal

    code = main()
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, signal.SIG_IGN)
    return code


__all__ = ["main", "entry"]
