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

Jacobi: every component's inputs are set from the outputs at ``t_k``, all
step, then every output is read; this adds one step of delay on every
feedthrough path (what libcosim and ``fmpy.ssp`` do).
"""
from __future__ import annotations

from graphlib import CycleError, TopologicalSorter

from ..errors import WiringError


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


def gauss_seidel_order(components, links, feedthrough: dict, system_path) -> tuple:
    """Return ``(samplers, others)``: feedthrough components in dependency order, then the rest in SSD order.

    ``feedthrough[c]`` is the set of ``c``'s outputs that depend on an input
    (:func:`feedthrough_outputs`). A connection orders its two components when
    both have feedthrough and its source is one of those outputs.
    """
    samplers = [c for c in components if feedthrough[c]]
    graph = {c: set() for c in samplers}
    for link in links:
        if link.src in graph and link.dst in graph and link.src != link.dst and link.src_var.name in feedthrough[link.src]:
            graph[link.dst].add(link.src)
    # keep SSD order among independent samplers for reproducibility
    order = _stable_topological(graph, {c: i for i, c in enumerate(components)}, system_path)
    others = [c for c in components if not feedthrough[c]]
    return tuple(order), tuple(others)


def _stable_topological(graph: dict, rank: dict, system_path) -> list:
    """The nodes of ``graph`` (node -> its predecessors) in dependency order, ties by ``rank``; a cycle is a WiringError."""
    ts = TopologicalSorter(graph)
    try:
        ts.prepare()
    except CycleError as exc:
        cycle = " -> ".join(exc.args[1])
        raise WiringError(
            f"{system_path}: components {cycle} form an algebraic loop (each output on the way depends on an input "
            "of its component, by the dependencies its model description declares); break it with a component "
            "without feedthrough or run with algorithm = \"jacobi\""
        ) from None
    out = []
    while ts.is_active():
        ready = sorted(ts.get_ready(), key=rank.__getitem__)
        for node in ready:
            out.append(node)
            ts.done(node)
    return out
