#!/usr/bin/env python3
"""The Drake framework's own cost per control tick around Python LeafSystems
(docs/results/performance.md, "The Pinocchio model as the default"): N chained systems, each with a
vector input and a cached vector output computed in Python (a copy of its input), sampled
every control period by a discrete-state system at the end, as the controller stack is.
Prints the best of three 3000-tick runs for N = 0, 1, 7 and 14.

    python tools/bench_framework_floor.py
"""

import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource


class Block(LeafSystem):
    def __init__(self, n):
        super().__init__()
        self.u = self.DeclareVectorInputPort("u", n)
        self.DeclareVectorOutputPort("y", n, self._calc)

    def _calc(self, context, out):
        out.SetFromVector(self.u.Eval(context))


class Sink(LeafSystem):
    def __init__(self, n, period):
        super().__init__()
        self.u = self.DeclareVectorInputPort("u", n)
        self.DeclareDiscreteState(n)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def _update(self, context, state):
        state.set_value(self.u.Eval(context))


def per_tick(nblocks, n=32, period=1e-3, ticks=3000):
    b = DiagramBuilder()
    prev = b.AddSystem(ConstantVectorSource(np.ones(n))).get_output_port()
    for _ in range(nblocks):
        block = b.AddSystem(Block(n))
        b.Connect(prev, block.get_input_port())
        prev = block.get_output_port()
    sink = b.AddSystem(Sink(n, period))
    b.Connect(prev, sink.get_input_port())
    sim = Simulator(b.Build())
    sim.Initialize()
    t = time.perf_counter()
    sim.AdvanceTo(ticks * period)
    return (time.perf_counter() - t) / ticks


if __name__ == "__main__":
    for k in (0, 1, 7, 14):
        print(k, "blocks:", f"{1e6*min(per_tick(k) for _ in range(3)):.1f} us per tick")
