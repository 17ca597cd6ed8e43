"""Fuzzed input: the mission loader, the YAML arena format, both legacy map parsers and the
condition-expression parser take random and mutated text, and either load it or reject it with a
located message. Nothing else may come out of them (an uncaught exception is a failure here).
The board-protocol decoder is fuzzed in test_board.py."""

import ast
import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from shelterbot.common.errors import UserError
from shelterbot.engine.expressions import (
    MAX_EXPRESSION_CHARS,
    MAX_INT_BITS,
    MAX_VALUE_ITEMS,
    ExpressionError,
    compile_expression,
)
from shelterbot.engine.loader import load_mission
from shelterbot.maps.io import load_map
from shelterbot.maps.legacy import load_challenge_map, load_maze_map

ROOT = Path(__file__).parent.parent
LEGACY = ROOT.parent / "shared" / "reference" / "legacy-maps"
if not LEGACY.exists():
    LEGACY = Path("/tmp/shared/reference/legacy-maps")
FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

MISSION = (ROOT / "tests" / "missions" / "good").glob("*.yaml")
SEEDS = {
    "mission": (ROOT / "missions" / "examples" / "patrol.yaml").read_text(),
    "arena": (ROOT / "maps" / "arenas" / "default.yaml").read_text(),
}

# text that looks like the formats: their own lines shuffled, cut and mixed with noise
yaml_noise = st.sampled_from(
    [
        "",
        ":",
        "- ",
        "{",
        "}",
        "[",
        "]",
        "  ",
        "\n",
        "!!python/object:os.system",
        "&a",
        "*a",
        "<<: *a",
        "'",
        '"',
        "#",
        "1e999",
        "-.inf",
        "~",
        "? ",
        "|",
        ">",
        "\t",
        "\x00",
        "é",
        "kind:",
        "sequence:",
        "children:",
        "when:",
        "x: 1",
    ]
)


def _mutations(seed_text: str):
    lines = seed_text.splitlines()
    return st.builds(
        lambda picks, noise, cut: "\n".join(lines[i % len(lines)] + n for i, n in zip(picks, noise, strict=False))[
            : max(cut, 1)
        ],
        st.lists(st.integers(0, 10_000), min_size=1, max_size=60),
        st.lists(yaml_noise, min_size=1, max_size=60),
        st.integers(0, 6000),
    )


def _must_load_or_be_located(call, path: Path) -> None:
    try:
        call(path)
    except UserError as exc:
        assert exc.diagnostics, "a rejection names at least one problem"
        for d in exc.diagnostics:
            assert d.location.line >= 1 and d.location.col >= 1 and d.message


@FUZZ
@given(text=st.one_of(_mutations(SEEDS["mission"]), st.text(max_size=400)))
def test_the_mission_loader_loads_or_rejects_with_a_location(tmp_path, text):
    path = tmp_path / "fuzzed.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    _must_load_or_be_located(load_mission, path)


@FUZZ
@given(text=st.one_of(_mutations(SEEDS["arena"]), st.text(max_size=400)))
def test_the_yaml_arena_loader_loads_or_rejects_with_a_location(tmp_path, text):
    path = tmp_path / "fuzzed.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    _must_load_or_be_located(lambda p: load_map(p), path)


def _legacy(kind: str) -> str:
    names = {"maze": "practice-maze-01.map", "challenge": "challenge_2012.txt"}
    path = LEGACY / names[kind]
    if not path.exists():
        pytest.skip("the legacy maps are in the project's shared folder")
    return path.read_text()


number_noise = st.sampled_from(["", " ", "1", "-", ".", "1e9", "nan", "inf", "(", ")", ",", "#", "\n", "x", "0.5 0.5"])


@pytest.mark.parametrize("kind", ["maze", "challenge"])
@FUZZ
@given(picks=st.lists(st.integers(0, 10_000), min_size=1, max_size=40), noise=st.lists(number_noise, max_size=40))
def test_both_legacy_parsers_load_or_reject_with_a_location(tmp_path, kind, picks, noise):
    lines = _legacy(kind).splitlines()
    text = "\n".join(lines[i % len(lines)] + (noise[j] if j < len(noise) else "") for j, i in enumerate(picks))
    path = tmp_path / ("fuzzed.map" if kind == "maze" else "fuzzed.txt")
    path.write_text(text)
    _must_load_or_be_located(load_maze_map if kind == "maze" else load_challenge_map, path)


def _resolve(name, namespace):
    if namespace == "params":
        return ("const", 3)
    if namespace is not None:
        raise ExpressionError(f"unknown namespace {namespace}")
    if name in ("a", "b", "lost", "blocks_stored"):
        return ("key", name)
    raise ExpressionError(f"unknown key {name}")


expression_parts = st.sampled_from(
    [
        "a",
        "b",
        "lost",
        "blocks_stored",
        "params.x",
        "1",
        "2.5",
        "'s'",
        " and ",
        " or ",
        "not ",
        " < ",
        " >= ",
        " == ",
        " + ",
        " * ",
        " / ",
        "(",
        ")",
        "[",
        "]",
        ".",
        "__class__",
        "__import__('os')",
        "open(",
        "lambda: 0",
        "x if y else z",
        " ",
        ",",
        "**",
        ":=",
        "f'{a}'",
        "a.b",
        "a[0]",
        "{}",
        "...",
    ]
)


@settings(max_examples=500, deadline=None)
@given(parts=st.lists(expression_parts, min_size=1, max_size=12))
def test_the_expression_parser_compiles_or_refuses_with_an_offset(parts):
    text = "".join(parts)
    try:
        expression = compile_expression(text, _resolve)
    except ExpressionError as exc:
        assert exc.message and 0 <= exc.offset <= len(text)
        return
    # what compiles can only name the resolved keys: no call, attribute or dunder survives
    tree = ast.parse(text.strip(), mode="eval")
    assert not any(isinstance(n, ast.Call | ast.Attribute) and not _is_params(n) for n in ast.walk(tree))
    assert "__" not in text
    try:
        expression({"a": 1, "b": 2.0, "lost": False, "blocks_stored": 4})
    except (TypeError, ZeroDivisionError, ValueError, KeyError, OverflowError):
        pass  # a wrong-typed or failing condition is the engine's to log at run time, not a crash here


def _is_params(node) -> bool:
    return isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "params"


@pytest.mark.parametrize(
    "text",
    [
        "__import__('os').system('true')",
        "a.__class__",
        "open('/etc/passwd')",
        "(lambda: 1)()",
        "a.real",
        "[x for x in a]",
    ],
)
def test_calls_attributes_and_dunders_are_refused(text):
    with pytest.raises(ExpressionError):
        compile_expression(text, _resolve)


@pytest.fixture(scope="module")
def a_trace(tmp_path_factory) -> bytes:
    from shelterbot.engine.runner import Engine
    from shelterbot.engine.trace import Trace
    from shelterbot.hal.base import Hal
    from shelterbot.hal.clock import SimClock

    folder = tmp_path_factory.mktemp("trace")
    mission = load_mission(ROOT / "tests" / "missions" / "good" / "primary.yaml")
    Engine(mission, Hal(SimClock()), Trace(folder / "run.mcap")).run()
    return (folder / "run.mcap").read_bytes()


@FUZZ
@given(cut=st.integers(0, 10_000_000), flips=st.lists(st.tuples(st.integers(0, 10_000_000), st.integers(1, 255))))
def test_a_torn_or_corrupt_trace_reads_as_far_as_it_goes(tmp_path, a_trace, cut, flips):
    """What a killed run or a bad disk leaves: reading never raises, and says the file is not whole."""
    from shelterbot.engine.trace import read_trace

    data = bytearray(a_trace[: cut % (len(a_trace) + 1)])
    for at, bits in flips:
        if data:
            data[at % len(data)] ^= bits
    path = tmp_path / "torn.mcap"
    path.write_bytes(bytes(data))
    trace = read_trace(path)
    if bytes(data) != a_trace:
        assert not trace.complete or flips  # a cut file is never taken for a whole one


@settings(max_examples=300, deadline=None)
@given(
    parts=st.lists(
        st.tuples(
            st.sampled_from(["not ", "-", "+", "(", ")", "a + ", "a * ", "'ab' * ", "9" * 40, " * 10"]),
            st.integers(0, 700),
        ),
        min_size=1,
        max_size=4,
    )
)
def test_deep_or_huge_expressions_are_refused_or_stay_bounded(parts):
    text = ("".join(piece * count for piece, count in parts) + " a")[:MAX_EXPRESSION_CHARS]
    try:
        expression = compile_expression(text, _resolve)
    except ExpressionError as exc:
        assert exc.message and 0 <= exc.offset <= len(text)
        return
    try:
        value = expression({"a": 1, "b": 2.0, "lost": False, "blocks_stored": 4})
    except (TypeError, ZeroDivisionError, ValueError, OverflowError):
        return
    assert not isinstance(value, str) or len(value) <= MAX_VALUE_ITEMS
    assert not isinstance(value, int) or value.bit_length() <= MAX_INT_BITS


HOSTILE_NUMBERS = ["nan", ".nan", ".inf", "-.inf", "1e400", "-0", "1e-320", "9" * 5000, "0x1p3", "1_000", "-5"]


@settings(max_examples=120, deadline=None)
@given(field=st.sampled_from(["duration_s", "deploy_before_end_s"]), number=st.sampled_from(HOSTILE_NUMBERS))
def test_hostile_numbers_in_a_mission_load_finite_or_are_refused_with_a_location(tmp_path_factory, field, number):
    text = SEEDS["mission"].replace(
        "duration_s: 120", "duration_s: 120" if field != "duration_s" else f"duration_s: {number}"
    )
    text = text.replace(
        "deploy_before_end_s: 20",
        f"deploy_before_end_s: {number}" if field != "duration_s" else "deploy_before_end_s: 20",
    )
    path = tmp_path_factory.mktemp("numbers") / "m.yaml"
    path.write_text(text)
    try:
        mission = load_mission(path)
    except UserError as exc:
        assert all(d.location.line >= 1 for d in exc.diagnostics)
        return
    assert math.isfinite(mission.round.duration_s) and math.isfinite(mission.round.deploy_before_end_s)
