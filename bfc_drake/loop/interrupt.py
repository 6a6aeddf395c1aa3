"""SIGINT and SIGTERM: stop a run at the next step and keep everything it did.

`install()` (the command line does it first thing) replaces both handlers. A first
signal is only recorded: the command line checks `requested()` once its imports
are done and between runs (`check()`), and during a run the simulator's monitor sees
it at the next step and ends the run, which then writes its folder as interrupted.
Raising from the handler instead would surface inside whatever runs at that moment
(the pydrake import turns it into an ImportError with a traceback). A second signal
raises `Interrupted` at once, except inside a `protected()` block (a run, which the
first signal already stops). The exit code is 128 + the signal number (130 for
SIGINT, 143 for SIGTERM), the shell's convention.

A run's build (the initial posture's IK, the designs, a moving reference's tables, the
MPC's phases: up to a minute) is pure Python between short library calls and has no
step at which a monitor could look, so within an `interruptible()` block every signal
raises `Interrupted` at once, even inside a `protected()` one: the run catches it
and writes its folder as interrupted. Should the exception be lost on its way (raised
inside a `__del__`, or caught by a library), the block raises it when it ends. Python
runs the handlers in the main thread, so the block has this effect there only: a batch
worker's task thread builds on, and its run stops at its first step.
"""

import contextlib
import signal
import threading

_received: int | None = None
_count = 0
_depth = 0
_runs = 0  # protected blocks entered since install()
_immediate = 0  # interruptible() blocks entered and not left


class Interrupted(BaseException):
    """A signal outside a protected block (a BaseException, like KeyboardInterrupt)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _handler(signum, frame):
    global _received, _count
    _count += 1
    if _received is None:
        _received = signum
    if _immediate or (_count > 1 and _depth == 0):
        raise Interrupted(_received)


def install():
    """Install the handlers; returns a function that restores the previous ones.

    Installed already (the command line's module does it at import): a signal
    received since then is kept.
    """
    global _received, _count, _runs
    if signal.getsignal(signal.SIGINT) is not _handler:
        _received, _count, _runs = None, 0, 0
    previous = {s: signal.signal(s, _handler) for s in (signal.SIGINT, signal.SIGTERM)}

    def restore():
        global _received, _count, _runs
        for s, h in previous.items():
            signal.signal(s, h)
        if previous[signal.SIGINT] is not _handler:  # the outermost install: forget the signal
            _received, _count, _runs = None, 0, 0

    return restore


def runs_started() -> int:
    """How many runs (`protected()` blocks) have started since `install()`."""
    return _runs


def requested() -> int | None:
    """The signal received since `install()`, if any."""
    return _received


def check() -> None:
    """Raise `Interrupted` if a signal was received."""
    if _received is not None:
        raise Interrupted(_received)


def name(signum: int | None) -> str:
    return signal.Signals(signum).name if signum else "signal"


def exit_code(signum: int) -> int:
    return 128 + int(signum)


@contextlib.contextmanager
def protected():
    """Within this block a signal is only recorded (see the module docstring)."""
    global _runs
    _runs += 1
    with deferred():
        yield


@contextlib.contextmanager
def deferred():
    """Within this block a signal is only recorded, as within a run, without counting one:
    what reports a finished run (its verdict line, the interruption's message) is not cut
    short by a second signal."""
    global _depth
    _depth += 1
    try:
        yield
    finally:
        _depth -= 1


@contextlib.contextmanager
def interruptible():
    """Within this block every signal raises `Interrupted` at once (see the module
    docstring); a signal received before it, or whose exception was lost inside it,
    raises at its end."""
    global _immediate
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    check()
    _immediate += 1
    try:
        yield
    finally:
        _immediate -= 1
    check()
