"""How many signatures each compiled kernel of the loaded shelterbot modules has, for tests that
check that a warm-up left nothing to compile. A kernel not yet compiled counts 0."""

from __future__ import annotations

import sys


def kernel_signatures(prefixes: tuple[str, ...], leave_out: tuple[str, ...] = ()) -> dict[str, int]:
    """`module.kernel` -> compiled signatures, over the loaded modules whose names start with
    `prefixes`, but for the modules named in `leave_out`."""
    found: dict[str, int] = {}
    for name, module in list(sys.modules.items()):
        if not name.startswith(prefixes) or name in leave_out:
            continue
        for attr, value in list(vars(module).items()):
            if type(value).__name__ == "LazyKernel":
                found[f"{name}.{attr}"] = 0
            elif hasattr(value, "signatures") and hasattr(value, "py_func"):
                found[f"{name}.{attr}"] = len(value.signatures)
    segments = sys.modules.get("shelterbot.maps.segments")
    if segments is not None and segments.__name__.startswith(prefixes) and segments.__name__ not in leave_out:
        kernel = segments._segment_cast()  # compiled from a closure, so not one of the module's names
        found["shelterbot.maps.segments._segment_cast"] = len(kernel.signatures) if kernel is not None else 0
    return found


def compiled_since(before: dict[str, int], prefixes: tuple[str, ...], leave_out: tuple[str, ...] = ()) -> list[str]:
    """The kernels that gained a signature since `before` (a `kernel_signatures` of the same modules)."""
    return sorted(k for k, n in kernel_signatures(prefixes, leave_out).items() if n > before.get(k, 0))


ROUND = """
import sys
sys.path.insert(0, {here!r})
from kernel_census import compiled_since, kernel_signatures
from shelterbot.maps.io import bundled_arena_path
from shelterbot.tools.batch import Job, run_job
{setup}
before = kernel_signatures({prefixes!r}, {leave_out!r})
row = run_job(Job("primary", 1, map_file=str(bundled_arena_path()), duration={duration}))
assert row["error"] == "none" and row["blocks_collected"] >= {blocks}, row
print(compiled_since(before, {prefixes!r}, {leave_out!r}))
"""


def compiled_in_a_round(
    setup: str, prefixes: tuple[str, ...], leave_out: tuple[str, ...] = (), duration: float = 60, blocks: int = 0
) -> list[str]:
    """In a fresh interpreter, run `setup` (Python), then a round of the primary on the bundled arena
    (at least `blocks` collected): the kernels of those modules that the round compiled."""
    import ast
    import subprocess
    from pathlib import Path

    here = str(Path(__file__).parent)
    script = ROUND.format(
        here=here, setup=setup, prefixes=prefixes, leave_out=leave_out, duration=duration, blocks=blocks
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    return ast.literal_eval(done.stdout.strip().splitlines()[-1])  # the list the script printed
