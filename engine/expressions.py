"""Blackboard conditions such as ``blocks_stored >= params.blocks_per_tower and not lost``.

The text is parsed with Python's own parser and then checked against a short whitelist:
comparisons, and/or/not, arithmetic, literals and key names. Calls, attribute access (other than
``params.NAME`` and ``args.NAME``, which are replaced by their values when the mission loads),
indexing and dunder names are refused, so a mission file can never run code. The checked tree is
compiled once into a plain function of the blackboard's values.
"""

from __future__ import annotations

import ast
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


Resolver = Callable[[str, str | None], Any]
"""Called as resolve(name, namespace): namespace is None for a plain key, or 'params' / 'args'.
Returns ('key', actual_key) or ('const', value), or raises ExpressionError."""


def _dotted(node: ast.expr) -> tuple[str, str] | None:
    if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
        return node.value.id, node.attr
    return None


class _Checker(ast.NodeTransformer):
    def __init__(self, resolve: Resolver):
        self.resolve = resolve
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
            self.refuse(node, what, "use comparisons, and/or/not, + - * / // %, literals and key names")
        return super().generic_visit(node)

    def visit_Constant(self, node: ast.Constant) -> ast.AST:
        if not isinstance(node.value, bool | int | float | str | type(None)):
            self.refuse(node, "this literal")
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


def compile_expression(text: str, resolve: Resolver) -> Expression:
    """Check and compile `text`; raises ExpressionError with the offending offset."""
    if not isinstance(text, str) or not text.strip():
        raise ExpressionError("a condition must be a non-empty expression")
    if len(text) > MAX_EXPRESSION_CHARS:
        raise ExpressionError(f"the condition is longer than {MAX_EXPRESSION_CHARS} characters")
    try:
        with warnings.catch_warnings():  # Python's own warnings ("invalid decimal literal") are no help here
            warnings.simplefilter("ignore", SyntaxWarning)
            tree = ast.parse(text.strip() if "\n" in text else text, mode="eval")
    except SyntaxError as exc:
        offset = exc.offset - 1 if exc.offset else len(text.rstrip())  # 0: the text ended too soon
        raise ExpressionError(f"syntax error in condition: {exc.msg}", offset) from None
    checker = _Checker(resolve)
    body = checker.visit(tree).body
    lam = ast.Expression(
        ast.Lambda(
            args=ast.arguments(posonlyargs=[], args=[ast.arg("_v")], kwonlyargs=[], kw_defaults=[], defaults=[]),
            body=body,
        )
    )
    ast.fix_missing_locations(lam)
    function = eval(compile(lam, "<condition>", "eval"), {"__builtins__": {}})  # checked tree only
    return Expression(text, frozenset(checker.keys), function)
