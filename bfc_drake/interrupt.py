"""SIGINT and SIGTERM: stop a run at the next step and keep everything it did.

`install()` (the command line does it first thing) replaces both handlers. Outside a
`protected()` block a signal raises `Interrupted` at once (e.g. during the pydrake
import, or between runs); inside one (a run: build, simulation, writing its folder)
it is only recorded: the simulator's monitor sees `requested()` at the next step and
ends the run, which then writes its folder as interrupted. The exit code is
128 + the signal number (130 for SIGINT, 143 for SIGTERM), the shell's convention.
"""

import contextlib
import signal

_received: int | None = None
_depth = 0


class Interrupted(BaseException):
    """A signal outside a protected block (a BaseException, like KeyboardInterrupt)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _handler(signum, frame):
    global _received
    if _received is None:
        _received = signum
    if _depth == 0:
        raise Interrupted(signum)


def install():
    """Install the handlers; returns a function that restores the previous ones."""
    global _received
    _received = None
    previous = {s: signal.signal(s, _handler) for s in (signal.SIGINT, signal.SIGTERM)}

    def restore():
        for s, h in previous.items():
            signal.signal(s, h)

    return restore


def requested() -> int | None:
    """The signal received since `install()`, if any."""
    return _received


def name(signum: int | None) -> str:
    return signal.Signals(signum).name if signum else "signal"


def exit_code(signum: int) -> int:
    return 128 + int(signum)


@contextlib.contextmanager
def protected():
    """Within this block a signal is only recorded (see the module docstring)."""
    global _depth
    _depth += 1
    try:
        yield
    finally:
        _depth -= 1
