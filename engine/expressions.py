"""Blackboard conditions such as ``blocks_stored >= params.blocks_per_tower and not lost``.

The text is parsed with Python's own parser and then checked against a short whitelist:
comparisons, and/or/not, arithmetic, literals and key names. Calls, attribute access (other than
``params.NAME`` and ``args.NAME``, which are replaced by their values when the mission loads),
indexing and dunder names are refused, so a mission file can never run code. The checked tree is
compiled once into a plain function of the blackboard's values.
"""

from __future__ import annotations

import ast
import operator
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

_LITERAL_NAMES = {"true": True, "false": False, "True": True, "False": False, "null": None, "None": None}
_BOOL_OPS = (ast.And, ast.Or)
_UNARY_OPS = (ast.Not, ast.USub, ast.UAdd)
_BIN_OPS = (ast.Add, ast.Sub, ast.Mult, ast.Div, ast.FloorDiv, ast.Mod)
_CMP_OPS = (ast.Eq, ast.NotEq, ast.Lt, ast.LtE, ast.Gt, ast.GtE)
MAX_EXPRESSION_CHARS = 2000
MAX_EXPRESSION_DEPTH = 60  # operators nested in one another (`not not ...`, `a + a + ...`)
MAX_VALUE_ITEMS = 10_000  # the longest string or list an expression may make
MAX_INT_BITS = 256  # the largest integer an expression may make (about 77 digits)


class ExpressionError(Exception):
    """A bad expression; `offset` is the 0-based character where the problem starts."""

    def __init__(self, message: str, offset: int = 0, hint: str = ""):
        super().__init__(message)
        self.message = message
        self.offset = offset
        self.hint = hint


@dataclass(frozen=True)
class Expression:
    """A checked, compiled condition: call it with the blackboard's values dict."""

    text: str
    keys: frozenset[str]
    function: Callable[[dict[str, Any]], Any]

    def __call__(self, values: dict[str, Any]) -> Any:
        return self.function(values)


class ValueTooLarge(ValueError):
    """An expression would make a value past MAX_VALUE_ITEMS or MAX_INT_BITS."""


def _sized(value: Any) -> Any:
    if isinstance(value, str | list | tuple) and len(value) > MAX_VALUE_ITEMS:
        raise ValueTooLarge(
            f"the expression makes a value of {len(value)} items; at most {MAX_VALUE_ITEMS} are allowed"
        )
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > MAX_INT_BITS:
        raise ValueTooLarge(f"the expression makes an integer of over {MAX_INT_BITS} bits")
    return value


def _add(a: Any, b: Any) -> Any:
    return _sized(a + b)


def _mul(a: Any, b: Any) -> Any:
    if isinstance(a, int) and isinstance(b, int):
        if a.bit_length() + b.bit_length() > MAX_INT_BITS + 1:
            raise ValueTooLarge(f"the expression makes an integer of over {MAX_INT_BITS} bits")
    else:
        sequence, count = (a, b) if isinstance(a, str | list | tuple) else (b, a)
        size = len(sequence) * count if isinstance(sequence, str | list | tuple) and isinstance(count, int) else 0
        if size > MAX_VALUE_ITEMS:
            raise ValueTooLarge(
                f"the expression repeats a value to {size} items; at most {MAX_VALUE_ITEMS} are allowed"
            )
    return a * b


def _mod(a: Any, b: Any) -> Any:
    if isinstance(a, str | bytes):
        raise ValueError("% on a string (formatting) is not allowed in a condition")
    return a % b


_BOUNDED = {ast.Add: _add, ast.Mult: _mul, ast.Mod: _mod}  # operators whose results are checked at run time
_FOLDED = {**_BOUNDED, ast.Sub: operator.sub, ast.Div: operator.truediv, ast.FloorDiv: operator.floordiv}


Resolver = Callable[[str, str | None], Any]
"""Called as resolve(name, namespace): namespace is None for a plain key, or 'params' / 'args'.
Returns ('key', actual_key) or ('const', value), or raises ExpressionError."""


def _dotted(node: ast.expr) -> tuple[str, str] | None:
    if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
        return node.value.id, node.attr
    return None


_ALLOWED_HINT = "use comparisons, and/or/not, + - * / // %, literals and key names"


class _Checker(ast.NodeTransformer):
    def __init__(self, resolve: Resolver, source: str):
        self.resolve = resolve
        self.source = source.encode("utf-8")  # ast columns count UTF-8 bytes
        self.keys: set[str] = set()

    def refuse(self, node: ast.AST, what: str, hint: str = "") -> None:
        raise ExpressionError(f"{what} is not allowed in a condition", getattr(node, "col_offset", 0), hint)

    def _resolve(self, node: ast.AST, name: str, namespace: str | None) -> tuple[str, Any]:
        try:
            return self.resolve(name, namespace)
        except ExpressionError as exc:
            raise ExpressionError(exc.message, node.col_offset, exc.hint) from None

    def generic_visit(self, node: ast.AST) -> ast.AST:
        allowed = (
            ast.Expression,
            ast.BoolOp,
            ast.UnaryOp,
            ast.BinOp,
            ast.Compare,
            ast.Constant,
            ast.Name,
            ast.Attribute,
            ast.Load,
            *_BOOL_OPS,
            *_UNARY_OPS,
            *_BIN_OPS,
            *_CMP_OPS,
        )
        if not isinstance(node, allowed):
            names = {
                ast.Call: "a function call",
                ast.Subscript: "indexing",
                ast.Lambda: "a lambda",
                ast.IfExp: "an if-expression",
                ast.Pow: "the ** operator",
            }
            what = names.get(type(node), f"'{type(node).__name__}'")
            self.refuse(node, what, _ALLOWED_HINT)
        return super().generic_visit(node)

    def visit_Constant(self, node: ast.Constant) -> ast.AST:
        if not isinstance(node.value, bool | int | float | str | type(None)):
            self.refuse(node, "this literal")
        try:
            _sized(node.value)
        except ValueTooLarge as exc:
            raise ExpressionError(str(exc).replace("the expression makes", "the literal is"), node.col_offset) from None
        return node

    def visit_BinOp(self, node: ast.BinOp) -> ast.AST:
        """Check the operands, fold constant ones within the size bounds, and bound the rest at run time."""
        if not isinstance(node.op, _BIN_OPS):  # located at the operator itself, not at the left operand
            after_left = self.source[node.left.end_col_offset :]
            at = node.left.end_col_offset + len(after_left) - len(after_left.lstrip(b" )"))
            what = "the ** operator" if isinstance(node.op, ast.Pow) else f"the operator '{type(node.op).__name__}'"
            raise ExpressionError(f"{what} is not allowed in a condition", at, _ALLOWED_HINT)
        self.generic_visit(node)
        if isinstance(node.op, ast.Mod) and isinstance(node.left, ast.Constant) and isinstance(node.left.value, str):
            raise ExpressionError("% on a string (formatting) is not allowed in a condition", node.col_offset)
        if isinstance(node.left, ast.Constant) and isinstance(node.right, ast.Constant):
            try:
                value = _FOLDED[type(node.op)](node.left.value, node.right.value)
            except ValueTooLarge as exc:
                raise ExpressionError(str(exc), node.col_offset, "use smaller constants") from None
            except Exception:
                value = _NOT_FOLDED
            if value is not _NOT_FOLDED and isinstance(value, bool | int | float | str):
                return ast.copy_location(ast.Constant(value), node)
        if type(node.op) in _BOUNDED:
            call = ast.Call(ast.Name(_BOUNDED[type(node.op)].__name__, ast.Load()), [node.left, node.right], [])
            return ast.copy_location(call, node)
        return node

    def visit_Attribute(self, node: ast.Attribute) -> ast.AST:
        dotted = _dotted(node)
        if dotted is None or dotted[0] not in ("params", "args") or dotted[1].startswith("_") or "__" in dotted[1]:
            self.refuse(node, "attribute access", "only params.NAME and args.NAME may use a dot")
        _kind, value = self._resolve(node, dotted[1], dotted[0])
        return ast.copy_location(ast.Constant(value), node)

    def visit_Name(self, node: ast.Name) -> ast.AST:
        if "__" in node.id:  # a double underscore anywhere: no name in a mission needs one
            self.refuse(node, f"the name '{node.id}'")
        if node.id in _LITERAL_NAMES:
            return ast.copy_location(ast.Constant(_LITERAL_NAMES[node.id]), node)
        kind, value = self._resolve(node, node.id, None)
        if kind == "const":
            return ast.copy_location(ast.Constant(value), node)
        self.keys.add(value)
        lookup = ast.Subscript(value=ast.Name("_v", ast.Load()), slice=ast.Constant(value), ctx=ast.Load())
        return ast.copy_location(lookup, node)


def _char_offset(source: str, offset: int) -> int:
    """An ast column (UTF-8 bytes) as a character offset into `source`."""
    return len(source.encode("utf-8")[:offset].decode("utf-8", "ignore"))


def _check_depth(tree: ast.AST) -> None:
    """Refuse a tree nested past MAX_EXPRESSION_DEPTH, found without recursion, at its deepest node."""
    stack = [(tree, 0)]
    while stack:
        node, depth = stack.pop()
        if depth > MAX_EXPRESSION_DEPTH:
            raise ExpressionError(
                f"the condition nests operators more than {MAX_EXPRESSION_DEPTH} deep",
                getattr(node, "col_offset", 0),
                "split it into simpler conditions, or use and/or on a flat list",
            )
        stack.extend((child, depth + 1) for child in ast.iter_child_nodes(node))


_NOT_FOLDED = object()


def compile_expression(text: str, resolve: Resolver) -> Expression:
    """Check and compile `text`; raises ExpressionError with the offending offset."""
    if not isinstance(text, str) or not text.strip():
        raise ExpressionError("a condition must be a non-empty expression")
    if len(text) > MAX_EXPRESSION_CHARS:
        raise ExpressionError(f"the condition is longer than {MAX_EXPRESSION_CHARS} characters")
    # A condition is one expression: line breaks (from a block or multi-line scalar) are spaces, and
    # leading blanks are skipped; both keep every character where it was, so offsets still point right.
    one_line = text.replace("\r", " ").replace("\n", " ")
    indent = len(one_line) - len(one_line.lstrip())
    source = one_line[indent:]
    try:
        with warnings.catch_warnings():  # Python's own warnings ("invalid decimal literal") are no help here
            warnings.simplefilter("ignore", SyntaxWarning)
            tree = ast.parse(source, mode="eval")
    except SyntaxError as exc:
        offset = exc.offset - 1 if exc.offset else len(source.rstrip())  # characters; 0: the text ended too soon
        raise ExpressionError(f"syntax error in condition: {exc.msg}", indent + offset) from None
    except (RecursionError, MemoryError):
        raise ExpressionError("the condition is nested too deep to read", indent) from None
    try:
        _check_depth(tree)
        checker = _Checker(resolve, source)
        body = checker.visit(tree).body
    except ExpressionError as exc:
        exc.offset = indent + _char_offset(source, exc.offset)
        raise
    lam = ast.Expression(
        ast.Lambda(
            args=ast.arguments(posonlyargs=[], args=[ast.arg("_v")], kwonlyargs=[], kw_defaults=[], defaults=[]),
            body=body,
        )
    )
    ast.fix_missing_locations(lam)
    function = eval(
        compile(lam, "<condition>", "eval"), {"__builtins__": {}, **{f.__name__: f for f in _BOUNDED.values()}}
    )  # checked tree
    return Expression(text, frozenset(checker.keys), function)
