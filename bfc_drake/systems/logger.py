"""`RunLogger`: samples named vector ports at the control ticks.

Drake's `VectorLogSink` publishes before the plant's sampled output ports (reaction
forces, contact results) are updated at a tick, so every controller output it logs
is evaluated once more per tick than the control needs. This logger samples in a
periodic unrestricted-update event, the phase of the plant's own step, so it reads
exactly the values the plant step used, from the same cache.

The samples are kept in the Context, as `VectorLogSink` keeps its log
(`context_memo.ContextMemo`, read once a tick): each context has its own, and a second
Simulator on the same diagram starts empty. A tick appends each port's value as
`Eval` returns it (its own copy) to that signal's list: the cheapest per-tick record
(a row copied into a preallocated array costs more than the append), stacked into an
array when read (`data`).
"""

import numpy as np
from pydrake.systems.framework import LeafSystem

from bfc_drake.systems.context_memo import ContextMemo


class _Samples:
    """One run's sample times and, per signal, its sampled values (`columns`: the same
    lists in the order of the logger's ports)."""

    def __init__(self, names):
        self.times: list[float] = []
        self.values: dict[str, list] = {name: [] for name in names}
        self.columns = list(self.values.values())  # a copy (`copy.deepcopy`) keeps them shared


class RunLogger(LeafSystem):
    """One vector input per logged signal; `data(context, name)` returns its samples."""

    def __init__(self, sizes: dict[str, int], period: float):
        super().__init__()
        self._ports = {name: self.DeclareVectorInputPort(name, size) for name, size in sizes.items()}
        self._port_list = list(self._ports.values())
        self._samples = ContextMemo(self, "samples", _Samples(sizes))
        # Unrestricted, as the plant's own step: it runs in the same phase, from the
        # same context, so the outputs it reads are the ones the plant step used.
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, lambda context, state: self._sample(context))

    @property
    def names(self) -> tuple[str, ...]:
        """The logged signals, in the order of the `sizes` given."""
        return tuple(self._ports)

    def _sample(self, context):
        s = self._samples.get(context)
        s.times.append(context.get_time())
        for port, values in zip(self._port_list, s.columns, strict=True):
            # A vector input port's Eval returns a fresh array (its own copy of the
            # value): it is kept as it is, not copied a second time.
            values.append(port.Eval(context))

    def sample_final(self, context) -> bool:
        """Log the state at the end of a run (`context`: this system's context).

        The periodic sample at the final time is never taken: the simulator stops
        before handling the events at that time. This takes it, with the values that
        sample would have read; nothing is logged twice.
        """
        s = self._samples.get(context)
        t = context.get_time()
        if s.times and t <= s.times[-1] + 1e-12:
            return False
        values = {name: np.array(port.Eval(context), copy=True) for name, port in self._ports.items()}
        s.times.append(t)  # all or nothing: a failed evaluation above logs nothing
        for name, value in values.items():
            s.values[name].append(value)
        return True

    def clear(self, context) -> None:
        """Forget `context`'s samples."""
        s = self._samples.get(context)
        s.times.clear()
        for v in s.values.values():
            v.clear()

    def times(self, context) -> np.ndarray:
        """The sample times in `context` (this system's)."""
        return np.asarray(self._samples.get(context).times)

    def data(self, context, name: str) -> np.ndarray:
        """(num_samples, size) array of one signal in `context` (this system's)."""
        s = self._samples.get(context).values[name]
        size = self._ports[name].size()
        return np.asarray(s) if s else np.zeros((0, size))
