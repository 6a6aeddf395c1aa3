"""`ContextMemo`: a Python object kept per Context and read with one call, for the values
a per-tick callback reads on every tick (the logger's samples, the F/T noise's memo).

It is `event_log.ContextStore`'s arrangement (a cache entry with no prerequisites and a
no-op calc, holding an object the callbacks change in place; allocated from a model
with each context, copied with `Context.Clone`), read through the entry's evaluation
instead of its mutable value: `EvalAbstract` marks the entry up to date once (the no-op
calc) and then returns the object, one call where `ContextStore.get` takes two (the
cache entry value, then its mutable value), which is ~2 µs a tick inside the loop.
With the entry up to date, nothing recomputes or replaces the object; with caching
disabled, the no-op calc runs at each read and leaves it as it is. Nothing computed
depends on the entry, so changing the object owes no invalidation.

One entry is read one way: an entry read by `ContextStore.get` refuses the mutable
access once it is up to date, so the two are not mixed on one entry.
"""

from bfc_drake.systems.event_log import ContextStore


class ContextMemo(ContextStore):
    """A mutable value of `system` kept per Context (module docstring): `ContextStore`'s
    entry, read with one call.

    `get(context)` (the system's own context) returns that context's object, to be read
    or changed in place; `model` is the object new contexts copy, to be changed only
    while the system is being built (before any context exists).
    """

    def get(self, context):
        return self._entry.EvalAbstract(context).get_value()
