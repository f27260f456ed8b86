"""The order in which components are stepped, derived from the connection graph.

A component has *direct feedthrough* when its model description says an
output depends on an input (``<Outputs><Unknown dependencies=...>`` non-empty,
or absent, which FMI 2.0 reads as "depends on all inputs"). Our observer and
controller are such samplers: ``doStep(t, h)`` reads the inputs at ``t`` and
the outputs it leaves are valid from ``t``. Plants and the scenario have none:
after ``doStep(t, h)`` their outputs belong to ``t + h``.

Gauss-Seidel macro step ``t_k -> t_k + h``:

1. the feedthrough components, in topological order of the connections
   among them (observer before controller), each: set inputs, ``doStep``, get
   outputs -- so the controller acts on the current measurement and estimate;
2. the others (plant, scenario), which see the values at ``t_k``: set all their
   inputs first, then ``doStep`` and get outputs.

Jacobi: every component's inputs are set from the outputs at ``t_k``, then all
step; this adds one step of delay on every feedthrough path (what libcosim
and ``fmpy.ssp`` do).
"""
from __future__ import annotations

from graphlib import CycleError, TopologicalSorter

from ..errors import WiringError


def has_feedthrough(md) -> bool:
    """True if any output of the model description depends on an input (or the dependency is undeclared)."""
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    if not inputs:
        return False
    for unknown in md.outputs:
        deps = unknown.dependencies
        if deps is None:
            return True
        if any(d.name in inputs for d in deps):
            return True
    return False


def gauss_seidel_order(components, links, feedthrough: dict, system_path) -> tuple:
    """Return ``(samplers, others)``: feedthrough components in dependency order, then the rest in SSD order."""
    samplers = [c for c in components if feedthrough[c]]
    graph = {c: set() for c in samplers}
    for link in links:
        if link.src in graph and link.dst in graph and link.src != link.dst:
            graph[link.dst].add(link.src)
    try:
        order = list(TopologicalSorter(graph).static_order())
    except CycleError as exc:
        cycle = " -> ".join(exc.args[1])
        raise WiringError(
            f"{system_path}: components {cycle} form an algebraic loop (each has direct feedthrough); "
            "break it with a component without feedthrough or run with algorithm = \"jacobi\""
        ) from None
    # keep SSD order among independent samplers for reproducibility
    rank = {c: i for i, c in enumerate(components)}
    order = _stable_topological(graph, rank)
    others = [c for c in components if not feedthrough[c]]
    return tuple(order), tuple(others)


def _stable_topological(graph: dict, rank: dict) -> list:
    ts = TopologicalSorter(graph)
    ts.prepare()
    out = []
    while ts.is_active():
        ready = sorted(ts.get_ready(), key=rank.__getitem__)
        for node in ready:
            out.append(node)
            ts.done(node)
    return out
