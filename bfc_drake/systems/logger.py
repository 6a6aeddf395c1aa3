"""`RunLogger`: samples named vector ports at the control ticks.

Drake's `VectorLogSink` publishes before the plant's sampled output ports (reaction
forces, contact results) are updated at a tick, so every controller output it logs
is evaluated once more per tick than the control needs. This logger samples in a
periodic unrestricted-update event, the phase of the plant's own step, so it reads
exactly the values the plant step used, from the same cache.
"""

import numpy as np
from pydrake.systems.framework import LeafSystem


class RunLogger(LeafSystem):
    """One vector input per logged signal; `data(name)` returns (times, samples)."""

    def __init__(self, sizes: dict[str, int], period: float):
        super().__init__()
        self._ports = {name: self.DeclareVectorInputPort(name, size) for name, size in sizes.items()}
        self._times: list[float] = []
        self._samples: dict[str, list] = {name: [] for name in sizes}
        # Unrestricted, as the plant's own step: it runs in the same phase, from the
        # same context, so the outputs it reads are the ones the plant step used.
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            period, 0.0, lambda context, state: self._sample(context, state.get_mutable_discrete_state()))

    def _sample(self, context, discrete_state):
        self._times.append(context.get_time())
        for name, port in self._ports.items():
            # A vector input port's Eval returns a fresh array (its own copy of the
            # value): it is kept as it is, not copied a second time.
            self._samples[name].append(port.Eval(context))

    def sample_final(self, context) -> bool:
        """Log the state at the end of a run (`context`: this system's context).

        The periodic sample at the final time is never taken: the simulator stops
        before handling the events at that time. This takes it, with the values that
        sample would have read; nothing is logged twice.
        """
        t = context.get_time()
        if self._times and t <= self._times[-1] + 1e-12:
            return False
        values = {name: np.array(port.Eval(context), copy=True) for name, port in self._ports.items()}
        self._times.append(t)  # all or nothing: a failed evaluation above logs nothing
        for name, value in values.items():
            self._samples[name].append(value)
        return True

    def clear(self) -> None:
        self._times.clear()
        for v in self._samples.values():
            v.clear()

    def times(self) -> np.ndarray:
        return np.asarray(self._times)

    def data(self, name: str) -> np.ndarray:
        """(num_samples, size) array of one signal."""
        s = self._samples[name]
        size = self._ports[name].size()
        return np.asarray(s) if s else np.zeros((0, size))
