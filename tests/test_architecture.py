"""The layers join only where they should: leaves reach the blackboard through their declared ports
and devices through the typed run context, and no lower layer imports a higher one."""

import ast
from pathlib import Path

import pytest

from shelterbot.engine.context import Devices, RunContext, need
from shelterbot.engine.registry import leaves

ROOT = Path(__file__).parent.parent
# top to bottom: a layer may import those below it, never those above (TYPE_CHECKING imports are
# annotations only). The HAL's backends build on the engine's traces and on the simulator; its
# interfaces, profiles and clocks sit below both.
HAL_BACKENDS = {"sim", "board_emulator", "recording", "replay", "serial_backend", "cameras", "ros2_backend", "ros2_sim"}
LAYERS = ["tools", "behaviours", "hal backends", "engine", "sim", "hal", "maps", "common"]


def _layer(module: str) -> str:
    """The layer of a dotted module path relative to the package (`hal.sim`, `engine.trace`)."""
    folder, _, name = module.partition(".")
    return "hal backends" if folder == "hal" and name.split(".")[0] in HAL_BACKENDS else folder


def _modules(layer: str) -> list[Path]:
    folder = "hal" if layer == "hal backends" else layer
    return [p for p in sorted((ROOT / folder).rglob("*.py")) if _layer(f"{folder}.{p.stem}") == layer]


def _runtime_imports(tree: ast.Module) -> list[tuple[int, str]]:
    """(line, module) of every relative `from ..X import` outside `if TYPE_CHECKING:` blocks."""
    skipped: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING":
            skipped |= {id(n) for n in ast.walk(node)}
    return [
        (n.lineno, n.module or "")
        for n in ast.walk(tree)
        if isinstance(n, ast.ImportFrom) and n.level >= 2 and id(n) not in skipped
    ]


@pytest.mark.parametrize("layer", LAYERS)
def test_no_module_imports_a_layer_above_its_own(layer):
    above = set(LAYERS[: LAYERS.index(layer)])
    found = []
    for path in _modules(layer):
        for line, module in _runtime_imports(ast.parse(path.read_text())):
            if _layer(module) in above:
                found.append(f"{path.relative_to(ROOT)}:{line} imports {module}")
    assert found == []


def test_no_leaf_module_reaches_the_raw_blackboard_or_a_device_by_name():
    found = []
    for path in _modules("behaviours"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Attribute) and node.attr in ("blackboard", "_values", "services", "hal"):
                found.append(f"{path.relative_to(ROOT)}:{node.lineno} uses .{node.attr}")
            if isinstance(node, ast.Subscript) and isinstance(node.value, ast.Attribute):
                if node.value.attr == "devices":
                    found.append(f"{path.relative_to(ROOT)}:{node.lineno} indexes devices by name")
    assert found == []


def test_every_port_a_leaf_reads_is_declared_and_optional_ports_read_none_when_unbound(tmp_path):
    from helpers import run_text

    for kind, cls in leaves().items():
        overlap = set(cls.optional_reads) & set(cls.reads)
        assert not overlap, f"{kind}: ports both required and optional: {overlap}"
    # DetectCollision reads the pose only if the mission declares it: without, a bump is still a collision
    mission = """
mission: bare
robot: rss2015
blackboard:
  collision: {type: bool, default: false}
tree:
  DetectCollision: {}
"""
    _, engine = run_text(tmp_path, mission, trace=False, duration_s=0.5)
    leaf = engine.built.nodes[0]
    assert leaf.kind == "DetectCollision" and "pose" not in leaf.keys
    assert leaf.read("pose") is None


def test_devices_are_typed_roles_and_a_missing_one_is_a_clear_error():
    assert Devices.of({"drive": object()}).arm is None
    with pytest.raises(ValueError, match="no role"):
        Devices.of({"warp_drive": object()})
    with pytest.raises(RuntimeError, match="the HAL has no 'arm' device"):
        need(Devices().arm, "arm")
    assert not hasattr(RunContext, "services")


def test_no_code_module_is_over_500_lines():
    folders = ("common", "engine", "behaviours", "hal", "sim", "maps", "tools")
    long = [f"{p.relative_to(ROOT)}: {n}" for f in folders for p in (ROOT / f).rglob("*.py")
            if (n := len(p.read_text().splitlines())) > 500]  # fmt: skip
    assert long == []


def test_a_leaf_that_exposes_a_skill_takes_its_arguments_from_the_skill_model():
    from pydantic import ValidationError

    from shelterbot.behaviours.skills.control import FollowerParams
    from shelterbot.behaviours.skills.localization import LocalizationParams
    from shelterbot.behaviours.skills.planning import PlannerConfig

    found = {kind: cls.Args.skill_model for kind, cls in leaves().items() if cls.Args.skill_model is not None}
    assert found == {"Localize": LocalizationParams, "PlanPath": PlannerConfig, "FollowPath": FollowerParams}
    args = leaves()["PlanPath"].Args(planner="bfs", time_budget=0.2)
    assert args.skill_params() == PlannerConfig(algorithm="bfs", time_budget_s=0.2)
    with pytest.raises(ValidationError):  # the skill's own limit
        leaves()["Localize"].Args(particles=5)


def test_on_a_wall_clock_every_leaf_of_a_tick_gets_the_same_camera_frame():
    """Time moves during a tick on a real robot: the tick, not the time, keys the shared reading (the
    localization read the frame first and the block detector, a moment later, got none)."""
    import time

    from shelterbot.engine.blackboard import Blackboard
    from shelterbot.hal.clock import WallClock

    class Camera:  # a real camera's read: the newest frame once, then None until the next one
        reads = 0

        def read(self):
            self.reads += 1
            return "frame" if self.reads == 1 else None

    camera = Camera()
    ctx = RunContext(Blackboard([]), WallClock(), devices=Devices(camera=camera), tick=7)
    first = ctx.read("camera")
    time.sleep(0.01)
    assert ctx.read("camera") == first == "frame" and camera.reads == 1
    ctx.tick = 8
    assert ctx.read("camera") is None and camera.reads == 2


def test_checking_a_mission_imports_no_compiler_and_no_scientific_stack():
    """`validate` loads every leaf module: none may import numpy, OpenCV, numba, scipy, filterpy,
    OMPL, matplotlib, shapely or foxglove at import time (the numeric skills, kernels, solvers and
    trace types load on first use), so the command starts fast."""
    import subprocess
    import sys

    heavy = ("numpy", "cv2", "numba", "scipy", "filterpy", "ompl", "matplotlib", "shapely", "foxglove")
    code = (
        "import sys; from shelterbot.engine.loader import load_mission; "
        f"load_mission({str(ROOT / 'missions' / 'primary.yaml')!r}); "
        f"print(','.join(m for m in {heavy!r} if m in sys.modules))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == ""
