"""Turn a checked `Mission` tree into py_trees behaviours bound to one run's context."""

from __future__ import annotations

from dataclasses import dataclass

import py_trees

from .builtins import Condition, Guard, Rate, SetKeys, Timeout
from .loader import NodeSpec
from .registry import RunContext

_ONE_SHOT = {
    "on_success": py_trees.common.OneShotPolicy.ON_SUCCESSFUL_COMPLETION,
    "on_completion": py_trees.common.OneShotPolicy.ON_COMPLETION,
}


@dataclass
class BuiltTree:
    """The py_trees root plus, in pre-order, every behaviour and the spec it came from.

    A node's index in `nodes` is its id in traces and the viewer."""

    root: py_trees.behaviour.Behaviour
    nodes: list[py_trees.behaviour.Behaviour]
    specs: list[NodeSpec]
    parents: list[int]

    def tick(self, record: bool = True) -> set[int]:
        """Tick the tree once; return the ids of the nodes that were ticked (py_trees yields each),
        or, without `record`, an empty set (nothing is kept: an untraced run needs none). A tick that
        visits the same nodes as the last returns the same set object; do not change it."""
        if not record:
            for _ in self.root.tick():
                pass
            return set()
        visited = frozenset(map(id, self.root.tick()))
        last = getattr(self, "_last_visit", None)
        if last is not None and last[0] == visited:  # most ticks visit the nodes the last one did
            return last[1]
        find = self._index().get
        ticked = {find(key) for key in visited}
        ticked.discard(None)  # a node py_trees made itself (none today) has no id here
        self._last_visit = (visited, ticked)
        return ticked

    def _index(self) -> dict[int, int]:
        cached = getattr(self, "_ids", None)
        if cached is None:
            cached = self._ids = {id(node): i for i, node in enumerate(self.nodes)}
        return cached

    def describe(self) -> list[dict]:
        """The tree's shape as plain data (for the trace)."""
        return [
            {
                "id": i,
                "parent": self.parents[i],
                "name": node.name,
                "kind": spec.kind,
                "file": spec.loc.file,
                "line": spec.loc.line,
            }
            for i, (node, spec) in enumerate(zip(self.nodes, self.specs, strict=True))
        ]


def build_tree(spec: NodeSpec, ctx: RunContext) -> BuiltTree:
    nodes: list[py_trees.behaviour.Behaviour] = []
    specs: list[NodeSpec] = []
    parents: list[int] = []

    def build(s: NodeSpec, parent: int) -> py_trees.behaviour.Behaviour:
        index = len(nodes)
        nodes.append(None)  # type: ignore[arg-type]  # placeholder keeps pre-order ids
        specs.append(s)
        parents.append(parent)
        children = [build(c, index) for c in s.children]
        behaviour = _make(s, children, ctx)
        nodes[index] = behaviour
        return behaviour

    root = build(spec, -1)
    return BuiltTree(root, nodes, specs, parents)


def _make(s: NodeSpec, children: list, ctx: RunContext) -> py_trees.behaviour.Behaviour:
    f = s.fields
    kind = s.kind
    if s.leaf is not None:
        return s.leaf(s.name, f, ctx, s.keys)
    if kind == "sequence":
        return py_trees.composites.Sequence(s.name, memory=f.memory, children=children)
    if kind == "selector":
        return py_trees.composites.Selector(s.name, memory=f.memory, children=children)
    if kind == "parallel":
        if f.policy == "all":
            policy = py_trees.common.ParallelPolicy.SuccessOnAll(synchronise=f.synchronise)
        elif f.policy == "one":
            policy = py_trees.common.ParallelPolicy.SuccessOnOne()
        else:
            chosen = [c for c in children if c.name in set(f.selected)]
            policy = py_trees.common.ParallelPolicy.SuccessOnSelected(chosen, synchronise=f.synchronise)
        return py_trees.composites.Parallel(s.name, policy=policy, children=children)
    if kind == "condition":
        return Condition(s.name, s.expression, ctx)
    if kind == "set":
        return SetKeys(s.name, s.assignments, ctx)
    child = children[0]
    if kind == "subtree":
        return py_trees.decorators.PassThrough(s.name, child)
    if kind == "timeout":
        return Timeout(s.name, child, f.seconds, ctx.clock)
    if kind == "retry":
        return py_trees.decorators.Retry(s.name, child, num_failures=f.attempts)
    if kind == "repeat":
        return py_trees.decorators.Repeat(s.name, child, num_success=f.times)
    if kind == "inverter":
        return py_trees.decorators.Inverter(s.name, child)
    if kind == "one_shot":
        return py_trees.decorators.OneShot(s.name, child, policy=_ONE_SHOT[f.policy])
    if kind == "guard":
        return Guard(s.name, child, s.expression, ctx)
    if kind == "rate":
        return Rate(s.name, child, f.hz, ctx.clock)
    raise ValueError(f"no builder for node kind {kind!r}")  # the loader admits no other kinds
