"""Before a run starts: every leaf of a mission (and of its fallbacks) finds the HAL devices its
capabilities need, or the run is refused with the leaf's location."""

from __future__ import annotations

from collections.abc import Iterator, Set

from ..common.errors import UserError
from ..hal.profiles import DEVICE_OF_CAPABILITY
from .load.specs import Mission, NodeSpec


def check_devices(mission: Mission, roles: Set[str], backend: str) -> None:
    """Raise one UserError, at the first leaf that needs a device missing from `roles`, naming every
    missing device and the kinds of leaf that need them."""
    missing: dict[str, None] = {}
    kinds: dict[str, None] = {}
    first: NodeSpec | None = None
    for node in _leaves(mission):
        lacking = sorted({DEVICE_OF_CAPABILITY[c] for c in node.leaf.capabilities} - set(roles))
        if lacking:
            first = first or node
            missing.update(dict.fromkeys(lacking))
            kinds[node.kind] = None
    if first is None:
        return
    names = sorted(missing)
    shown = ", ".join(f"'{k}'" for k in list(kinds)[:4]) + (f" and {len(kinds) - 4} more" if len(kinds) > 4 else "")
    raise UserError.single(
        first.loc.file,
        "missing-device",
        f"the mission needs the {', '.join(names)} device{'s' if len(names) > 1 else ''} (for {shown}),"
        f" which --hal {backend} does not have",
        _hint(names, backend),
        first.loc.line,
        first.loc.col,
    )


def _hint(roles: list[str], backend: str) -> str:
    if backend.startswith("serial") and roles == ["camera"]:
        return "give the board's camera with --camera (opencv:INDEX, opencv:FILE, openni2, trace:RUN.mcap)"
    if backend == "clock":
        return "--hal clock runs only missions of built-in leaves: use --hal sim, serial:PORT or ros2"
    return "run on a backend that has them, or drop the leaves that need them"


def _leaves(mission: Mission) -> Iterator[NodeSpec]:
    chain: Mission | None = mission
    while chain is not None:
        stack = [chain.tree]
        while stack:
            node = stack.pop()
            if node.leaf is not None:
                yield node
            stack.extend(reversed(node.children))
        chain = chain.fallback.mission if chain.fallback is not None else None
