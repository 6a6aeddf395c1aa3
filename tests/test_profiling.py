"""CallbackTimer: each system's own callback time, per plant step (bfc_drake.experiments.profiling).

A fake clock advances only inside the systems' callbacks, so the attribution is
checked exactly, without timing anything.
"""

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus, LeafSystem

from bfc_drake.experiments import profiling


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


class Source(LeafSystem):
    """An output whose calculation costs 2 (fake seconds)."""

    def __init__(self, clock):
        super().__init__()
        self.DeclareVectorOutputPort("y", 1, self._calc, prerequisites_of_calc={self.time_ticket()})
        self._clock = clock

    def _calc(self, context, output):
        self._clock.now += 2.0
        output.SetFromVector([context.get_time()])


class Reader(LeafSystem):
    """A periodic update at 1 ms that costs 1 and evaluates the source (nested)."""

    def __init__(self, clock):
        super().__init__()
        self._in = self.DeclareVectorInputPort("u", 1)
        self.DeclareDiscreteState(1)
        self.DeclarePeriodicUnrestrictedUpdateEvent(1e-3, 0.0, self._update)
        self._clock = clock

    def _update(self, context, state):
        self._clock.now += 0.5
        self._in.Eval(context)
        self._clock.now += 0.5


def test_exclusive_callback_time_per_step(monkeypatch):
    clock = Clock()
    monkeypatch.setattr(profiling.time, "perf_counter", clock)
    timer = profiling.CallbackTimer()
    builder = DiagramBuilder()
    with timer.install():
        source = builder.AddNamedSystem("source", Source(clock))
        reader = builder.AddNamedSystem("reader", Reader(clock))
    builder.Connect(source.get_output_port(0), reader.get_input_port(0))
    diagram = builder.Build()

    def monitor(context):
        clock.now += 0.25
        return EventStatus.Succeeded()

    sim = Simulator(diagram)
    sim.set_monitor(timer.monitor(monitor))
    sim.Initialize()
    timer.reset()
    sim.AdvanceTo(5e-3)
    wall, parts = timer.per_step()
    assert len(wall) == 5
    np.testing.assert_array_equal(parts["source"], 2.0)
    np.testing.assert_array_equal(parts["reader"], 1.0)  # its own time, not the source's
    np.testing.assert_array_equal(parts[profiling.MONITOR], 0.25)
    np.testing.assert_array_equal(wall, 3.25)  # nothing outside the callbacks advances the clock
    # Leaving the context restores LeafSystem: a system built later is not timed.
    assert LeafSystem.DeclareVectorOutputPort.__name__ == "DeclareVectorOutputPort"
    stats = profiling.stats_ms(parts["source"])
    assert stats == {"median": 2000.0, "p99": 2000.0, "mean": 2000.0}


class SlowReader(LeafSystem):
    """An update every 2 ms (every other plant step) that costs 3, and an output that costs 1."""

    def __init__(self, clock):
        super().__init__()
        self.DeclareDiscreteState(1)
        self.DeclarePeriodicUnrestrictedUpdateEvent(2e-3, 0.0, self._replan)
        self.DeclareVectorOutputPort("y", 1, self._calc, prerequisites_of_calc={self.time_ticket()})
        self._clock = clock

    def _replan(self, context, state):
        self._clock.now += 3.0

    def _calc(self, context, output):
        self._clock.now += 1.0
        output.SetFromVector([context.get_time()])


class Sink(LeafSystem):
    """Evaluates its input once a plant step (a 1 ms publish), at no cost of its own."""

    def __init__(self):
        super().__init__()
        self._in = self.DeclareVectorInputPort("u", 1)
        self.DeclarePeriodicPublishEvent(1e-3, 0.0, self._publish)

    def _publish(self, context):
        self._in.Eval(context)


def test_event_calls_one_by_one(monkeypatch):
    """An update's calls are recorded one by one, in the step each fell in, beside its
    system's time per step (which includes them)."""
    clock = Clock()
    monkeypatch.setattr(profiling.time, "perf_counter", clock)
    timer = profiling.CallbackTimer()
    builder = DiagramBuilder()
    with timer.install():
        slow = builder.AddNamedSystem("slow", SlowReader(clock))
        sink = builder.AddNamedSystem("sink", Sink())
    builder.Connect(slow.get_output_port(0), sink.get_input_port(0))
    sim = Simulator(builder.Build())
    sim.set_monitor(timer.monitor(lambda context: EventStatus.Succeeded()))
    sim.Initialize()
    timer.reset()
    sim.AdvanceTo(6e-3)
    wall, parts = timer.per_step()
    assert len(wall) == 6
    calls = timer.event_calls(slow)
    assert [(c.system, c.callback) for c in calls] == [("slow", "_replan")]
    replan = calls[0]
    np.testing.assert_array_equal(replan.steps, [0, 2, 4])  # t = 0, 2, 4 ms
    np.testing.assert_array_equal(replan.seconds, 3.0)
    np.testing.assert_array_equal(replan.per_step(len(wall)), [3, 0, 3, 0, 3, 0])
    np.testing.assert_array_equal(parts["slow"], [4, 1, 4, 1, 4, 1])  # the update and the output
    np.testing.assert_array_equal(parts["slow"] - replan.per_step(len(wall)), 1.0)
    # Every event callback is recorded: the sink's publish too (at no cost of its own).
    everything = {(c.system, c.callback): c for c in timer.event_calls()}
    assert set(everything) == {("slow", "_replan"), ("sink", "_publish")}
    np.testing.assert_array_equal(everything[("sink", "_publish")].seconds, 0.0)
    assert len(everything[("sink", "_publish")].steps) == 6
    # reset() forgets them with the steps.
    timer.reset()
    assert timer.event_calls() == []


def test_steps_alone_without_callback_timers():
    """`time_callbacks=False` wraps nothing; the monitor still marks every step, with the
    process's CPU time over them."""
    clock = Clock()
    timer = profiling.CallbackTimer(time_callbacks=False)
    builder = DiagramBuilder()
    with timer.install():
        builder.AddNamedSystem("slow", SlowReader(clock))
    sim = Simulator(builder.Build())
    sim.set_monitor(timer.monitor(lambda context: EventStatus.Succeeded()))
    assert timer.cpu_time_s() is None
    sim.Initialize()
    timer.reset()
    sim.AdvanceTo(4e-3)
    wall, parts = timer.per_step()
    assert len(wall) == 2 and set(parts) == {profiling.MONITOR}  # steps between the 2 ms events
    assert timer.event_calls() == [] and timer.calls == 0
    assert clock.now == 2 * 3.0  # the updates ran (t = 0, 2 ms), untimed
    assert timer.cpu_time_s() >= 0.0
