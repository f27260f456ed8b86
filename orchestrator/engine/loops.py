"""Algebraic loops: feedthrough components whose outputs depend, through each other, on themselves.

FMI 2.0 lets an FMU leave out ``dependencies`` (then every output depends on every
input), and a tool's export may declare more feedthrough than its model has. The
connections among feedthrough components then close a cycle, and no order of
set/get computes them all from current values. The master solves each such loop
(a strongly connected component of the feedthrough graph) at every step by
fixed-point iteration: set inputs and get outputs of every member in turn, at the
same time instant (which the standard allows; the FMU must not advance), until no
exchanged output of a member changes by more than ``tol * (1 + |value|)``.

The first pass reads the members' outputs of the previous step where the cycle
closes, so a loop takes at least two passes: the second confirms the first. An
FMU whose outputs in fact follow only its ``fmi2DoStep`` (a plant exported without
``dependencies``) converges in exactly two, on the same values as without the
loop. One that declares feedthrough but also computes its outputs only in
``fmi2DoStep`` converges at once on values one step old, and no iteration can
tell (docs/reference/contract.md).
"""
from __future__ import annotations

from ..errors import LoopNotConverged


def strongly_connected(nodes, edges: dict) -> list:
    """Tarjan's strongly connected components of ``edges`` (node -> successors), each a list, in reverse
    topological order of the condensation (a component before the components that feed it)."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            scc = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                scc.append(w)
                if w == v:
                    break
            out.append(scc)

    for v in nodes:
        if v not in index:
            visit(v)
    return out


def sampler_order(samplers, feeds: dict, rank: dict) -> tuple:
    """``(order, loops)``: the feedthrough components with every loop's members next to each other, loops and
    single components in dependency order (ties in SSD ``rank``), and the loops as tuples of members.

    ``feeds[a]`` holds the components ``a``'s feedthrough outputs are connected to (``a`` itself for a
    self-loop). Inside a loop the members follow the connections from the member first in the SSD,
    which is where the previous step's values enter.
    """
    sccs = strongly_connected(sorted(samplers, key=rank.__getitem__), feeds)
    which = {c: i for i, scc in enumerate(sccs) for c in scc}
    preds = {i: set() for i in range(len(sccs))}
    for a, targets in feeds.items():
        for b in targets:
            if which[a] != which[b]:
                preds[which[b]].add(which[a])
    order, loops, done = [], [], set()
    while len(done) < len(sccs):  # Kahn's algorithm, each round's ready components in SSD order
        ready = sorted((i for i in preds if i not in done and preds[i] <= done),
                       key=lambda j: min(rank[c] for c in sccs[j]))
        for i in ready:
            members = _loop_order(sccs[i], feeds, rank)
            if len(members) > 1 or members[0] in feeds.get(members[0], ()):
                loops.append(tuple(members))
            order.extend(members)
        done.update(ready)
    return tuple(order), loops


def _loop_order(members, feeds: dict, rank: dict) -> list:
    """The members of one loop: from the SSD-first member, each next the earliest whose loop inputs are all
    computed in this pass (else the SSD-first of the rest)."""
    left = sorted(members, key=rank.__getitem__)
    inside = set(members)
    into = {c: {a for a in inside if c in feeds.get(a, ()) and a != c} for c in inside}
    out = [left.pop(0)]
    while left:
        known = set(out)
        nxt = next((c for c in left if into[c] <= known), left[0])
        left.remove(nxt)
        out.append(nxt)
    return out


class LoopSolver:
    """Fixed-point iteration of one loop at one time instant; counts the passes of every step it solves.

    From the second pass on, a member whose inputs have the values it was last given at this instant is
    not called: by the standard its outputs are a function of those inputs there, so it would return what
    the buffer holds (a plant without ``dependencies`` is set and read once more, the observer and the
    controller are not evaluated twice).
    """

    def __init__(self, members, calls, slots, names, tolerance: float, max_iterations: int, inputs=None) -> None:
        self.members = tuple(members)
        self.calls = [(calls[c][0], calls[c][-1]) for c in members]  # (set_inputs, get_outputs)
        #: per member, the getters of its input values from the buffer (None: always called)
        self.inputs = [inputs[c] if inputs else None for c in members]
        self.slots = list(slots)  # buffer indices of the members' outputs read inside the loop
        self.names = names  # buffer index -> (component, signal)
        self.tolerance = tolerance
        self.max_iterations = max_iterations
        self.steps = 0
        self.passes = 0
        self.most = 0

    def __call__(self, buf, t) -> None:
        calls, slots, tol, inputs = self.calls, self.slots, self.tolerance, self.inputs
        given = [None] * len(calls)
        for j, (set_inputs, get_outputs) in enumerate(calls):
            if inputs[j] is not None:
                given[j] = [g(buf) for g in inputs[j]]
            set_inputs(buf, t)
            get_outputs(buf, t)
        previous = [buf[i] for i in slots]
        for n in range(2, self.max_iterations + 1):
            for j, (set_inputs, get_outputs) in enumerate(calls):
                if inputs[j] is not None:
                    now = [g(buf) for g in inputs[j]]
                    if now == given[j]:
                        continue  # the same inputs at the same instant: the same outputs
                    given[j] = now
                set_inputs(buf, t)
                get_outputs(buf, t)
            worst = 0.0
            for i, old in zip(slots, previous):
                x = buf[i]
                change = abs(x - old) / (1.0 + abs(x))
                if change > worst:
                    worst, where = change, i
            if worst <= tol:
                self.steps += 1
                self.passes += n
                if n > self.most:
                    self.most = n
                return
            previous = [buf[i] for i in slots]
        self._fail(t, worst, where, buf)

    def _fail(self, t, residual, where, buf):
        component, signal = self.names[where]
        raise LoopNotConverged(
            f"algebraic loop {' -> '.join(self.members)} -> {self.members[0]} did not converge at t = {t:.6g} s: "
            f"after {self.max_iterations} iterations the largest change in the last one was {residual:.3g} "
            f"(relative, of {component}.{signal} = {buf[where]:.6g}), above loop_tolerance = {self.tolerance:g}; raise "
            "[experiment] loop_max_iterations or loop_tolerance, break the loop with a component without "
            "feedthrough ([feedthrough] component = false for an FMU that declares more than it has), or run with "
            "algorithm = \"jacobi\" (one step of delay on every feedthrough path; results up to then are on disk)",
            time=t, component=component, signal=signal)

    def summary(self) -> dict:
        return {"loop": list(self.members), "steps": self.steps, "mean": self.passes / self.steps if self.steps else 0.0,
                "max": self.most}


def already_solved(buf, t) -> None:
    """The get of a solved loop: its members' outputs are in the buffer already."""


def loop_solvers(master, ports, calls) -> dict:
    """``{first member: LoopSolver}`` for every loop of ``master``, over the per-step ``calls`` of its members."""
    sc = master.scenario
    solvers = {}
    for members in master.loops:
        inside = set(members)
        slots, names = [], {}
        for l in master.links:
            if l.src in inside and l.dst in inside:
                i = ports[l.src].slots[l.src_var.name]
                if i not in names:
                    slots.append(i)
                    names[i] = (l.src, l.src_var.name)
        inputs = {c: [getter for _, getter in ports[c].inputs] for c in members}
        solvers[members[0]] = LoopSolver(members, calls, slots, names, sc.loop_tolerance, sc.loop_max_iterations,
                                         inputs)
    return solvers


def sampler_stages(samplers, calls, solvers: dict) -> list:
    """The per-step calls ``(set_inputs, do_step, get_outputs)`` of the samplers in order, each loop replaced by
    one stage whose ``set_inputs`` is its solver (``do_step`` None: the members step with every component)."""
    members = {c for solver in solvers.values() for c in solver.members}
    stages = []
    for c in samplers:
        if c in solvers:
            stages.append((solvers[c], None, already_solved))
        elif c not in members:
            stages.append(calls[c])
    return stages


def iteration_summary(solvers) -> dict | None:
    """``summary.json`` ``loop_iterations``: passes per step, mean and max over every loop, and per loop."""
    solvers = list(solvers)
    if not solvers:
        return None
    steps = sum(s.steps for s in solvers)
    return {"mean": sum(s.passes for s in solvers) / steps if steps else 0.0, "max": max(s.most for s in solvers),
            "loops": [s.summary() for s in solvers]}
