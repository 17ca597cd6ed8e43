"""Draw a mission tree: unicode text for terminals, DOT / SVG / PNG through py_trees and Graphviz."""

from __future__ import annotations

import shutil
import struct
import zlib
from pathlib import Path

from ..common.errors import UserError
from ..engine.expressions import Expression
from ..engine.loader import Mission, NodeSpec

_DETAIL = {
    "timeout": lambda f: f"{f.seconds:g} s",
    "retry": lambda f: f"{f.attempts} attempts",
    "repeat": lambda f: "for ever" if f.times < 0 else f"{f.times} times",
    "rate": lambda f: f"{f.hz:g} Hz",
    "guard": lambda f: f"while {f.condition}",
    "one_shot": lambda f: f.policy,
    "parallel": lambda f: f"policy {f.policy}",
    "sequence": lambda f: "memory" if f.memory else "reactive",
    "selector": lambda f: "memory" if f.memory else "reactive",
}


def label(spec: NodeSpec) -> str:
    """One line describing a node: its kind, its name when it has its own, its key settings."""
    parts = [spec.kind]
    if spec.name not in (spec.kind, getattr(spec.expression, "text", None)) and not spec.name.startswith("set "):
        parts.append(f'"{spec.name}"')
    if spec.kind in _DETAIL and spec.fields is not None:
        parts.append(f"({_DETAIL[spec.kind](spec.fields)})")
    elif spec.kind == "condition" and spec.expression is not None:
        parts.append(spec.expression.text)
    elif spec.kind == "set":
        parts.append(", ".join(f"{k} = {_value_text(v)}" for k, v in spec.assignments))
    elif spec.leaf is not None and spec.fields is not None:
        given = spec.fields.model_dump(exclude_defaults=True)
        if given:
            parts.append(" ".join(f"{k}={v!r}" for k, v in given.items()))
    return " ".join(parts)


def _value_text(value: object) -> str:
    return value.text if isinstance(value, Expression) else repr(value)


def unicode_tree(spec: NodeSpec, statuses: list[str] | None = None) -> str:
    """The tree as indented unicode text; with `statuses` (by pre-order id) each node shows one."""
    marks = {"success": "✔", "failure": "✘", "running": "⟳", "invalid": "·"}
    lines: list[str] = []
    counter = [0]

    def walk(node: NodeSpec, prefix: str, last: bool, top: bool) -> None:
        index = counter[0]
        counter[0] += 1
        mark = f"{marks.get(statuses[index], '?')} " if statuses and index < len(statuses) else ""
        branch = "" if top else ("└── " if last else "├── ")
        lines.append(f"{prefix}{branch}{mark}{label(node)}")
        child_prefix = prefix if top else prefix + ("    " if last else "│   ")
        for i, child in enumerate(node.children):
            walk(child, child_prefix, i == len(node.children) - 1, False)

    walk(spec, "", True, True)
    return "\n".join(lines)


_SHAPES = {  # py_trees' own look: composites by shape and colour, leaves grey
    "sequence": ("box", "orange"),
    "selector": ("octagon", "cyan"),
    "parallel": ("parallelogram", "gold"),
    "subtree": ("folder", "lightsteelblue"),
}


def dot_graph(mission: Mission):
    """The tree as a pydot graph named after the mission, one node per mission node, labelled as in
    the text render (names as the mission gives them, settings in words)."""
    import pydot

    graph = pydot.Dot(_quoted(mission.name), graph_type="digraph", ordering="out", comment="drawn by shelterbot")
    graph.set_node_defaults(fontname="Helvetica", fontsize="10", style="filled")
    counter = [0]

    def add(spec: NodeSpec, parent: str | None) -> None:
        node_id = f"n{counter[0]}"
        counter[0] += 1
        if spec.children and spec.kind not in _SHAPES:
            shape, colour = "ellipse", "ghostwhite"  # a decorator
        else:
            shape, colour = _SHAPES.get(spec.kind, ("ellipse", "gray85"))
        graph.add_node(pydot.Node(node_id, label=_quoted(label(spec)), shape=shape, fillcolor=colour))
        if parent is not None:
            graph.add_edge(pydot.Edge(parent, node_id))
        for child in spec.children:
            add(child, node_id)

    add(mission.tree, None)
    return graph


def _quoted(text: str) -> str:
    """A DOT string literal."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def render(mission: Mission, out: Path | None) -> str | bytes:
    """The text to print when `out` is None; otherwise the content of `out`, by its extension."""
    if out is None:
        return unicode_tree(mission.tree)
    suffix = out.suffix.lower()
    if suffix in (".txt", ""):
        return f"{mission.name}: drawn by shelterbot render\n" + unicode_tree(mission.tree) + "\n"
    if suffix not in (".dot", ".gv", ".svg", ".png", ".pdf"):
        raise UserError.single(
            str(out), "bad-format", f"cannot render to '{suffix}'", "use .txt, .dot, .svg, .png or .pdf"
        )
    graph = dot_graph(mission)
    if suffix in (".dot", ".gv"):
        return graph.to_string()
    if shutil.which("dot") is None:
        raise UserError.single(
            str(out),
            "graphviz-missing",
            f"writing {suffix} needs Graphviz's `dot` program, which is not installed",
            "install it (Debian: apt-get install graphviz), or write .dot or .txt",
        )
    drawn = graph.create(format=suffix[1:])
    return _png_with_mark(drawn) if suffix == ".png" else drawn


def _png_with_mark(png: bytes) -> bytes:
    """The PNG with a tEXt chunk after its header saying shelterbot drew it (so -o may replace it later)."""
    text = b"Software\x00shelterbot render"
    chunk = struct.pack(">I", len(text)) + b"tEXt" + text + struct.pack(">I", zlib.crc32(b"tEXt" + text))
    header_end = 8 + 4 + 4 + 13 + 4  # signature, then the IHDR chunk: length, type, 13 bytes, CRC
    return png[:header_end] + chunk + png[header_end:]
