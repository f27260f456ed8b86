"""The order of the standard calls in a macro step, derived from the declared dependencies.

An output has *direct feedthrough* when the model description lists inputs
among its dependencies (``<Outputs><Unknown dependencies=...>``; absent means
"depends on every input", FMI 2.0 section 2.2.8); a component with at least one
such output is a feedthrough component (our observers and controllers). By the
standard, ``fmi2GetReal`` of such an output after ``fmi2SetReal`` of its inputs
returns the value computed from them at the current time, without advancing
the component; ``fmi2DoStep(t, h)`` then advances every component to
``t + h``. The dependencies mean nothing more here.

Gauss-Seidel macro step ``t_k -> t_k + h``:

1. the feedthrough components, in topological order of the connections from
   their feedthrough outputs (observer before controller): set inputs, get
   outputs -- so the controller acts on the measurement at ``t_k`` and the
   estimate made from it;
2. the others (plant, scenario) get their inputs at ``t_k``;
3. ``fmi2DoStep(t_k, h)`` of every component, then the outputs of the
   components without feedthrough, which now belong to ``t_k + h``.

Feedthrough components whose connections close a cycle form an algebraic loop
(an FMU without a ``dependencies`` attribute next to our controller, say): in
step 1 the master solves it by fixed-point iteration (:mod:`.loops`).

Jacobi: every component's inputs are set from the outputs at ``t_k``, all
step, then every output is read; this adds one step of delay on every
feedthrough path (what libcosim and ``fmpy.ssp`` do).
"""
from __future__ import annotations

from .loops import sampler_order


def feedthrough_outputs(md) -> frozenset:
    """Names of the outputs of the model description that depend on an input (or whose dependencies are undeclared)."""
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    if not inputs:
        return frozenset()
    return frozenset(unknown.variable.name for unknown in md.outputs
                     if unknown.dependencies is None or any(d.name in inputs for d in unknown.dependencies))


def has_feedthrough(md) -> bool:
    """True if any output of the model description depends on an input (or the dependency is undeclared)."""
    return bool(feedthrough_outputs(md))


def gauss_seidel_order(components, links, feedthrough: dict) -> tuple:
    """Return ``(samplers, others, loops)``: feedthrough components in dependency order, the rest in SSD order,
    and the algebraic loops among the samplers (:mod:`.loops`; each loop's members are next to each other in
    ``samplers``, in the order the master iterates them).

    ``feedthrough[c]`` is the set of ``c``'s outputs that depend on an input
    (:func:`feedthrough_outputs`). A connection orders its two components when
    both have feedthrough and its source is one of those outputs; a cycle of
    such connections is a loop, solved by fixed-point iteration at every step.
    """
    samplers = [c for c in components if feedthrough[c]]
    feeds = {c: set() for c in samplers}
    for link in links:
        if link.src in feeds and link.dst in feeds and link.src_var.name in feedthrough[link.src]:
            feeds[link.src].add(link.dst)
    # SSD order among independent samplers, for reproducibility
    rank = {c: i for i, c in enumerate(components)}
    order, loops = sampler_order(samplers, feeds, rank)
    others = [c for c in components if not feedthrough[c]]
    return order, tuple(others), loops
