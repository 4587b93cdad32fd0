"""The one formula evaluator of warpcat: safe arithmetic expressions from input files (never ``eval``).

Used for the derived parameters of sweeps (:mod:`warpcat.sweep.axes`, evaluated per variant in
:mod:`warpcat.sweep.design`) and for the target mean force of the criteria file
(:mod:`warpcat.analysis.criteria`, a formula of ``v_kmh``).

A formula is a Python *expression* parsed with :mod:`ast` and run by a small interpreter that knows
only:

* numbers (``70``, ``9.7e-4``), converted to float (no unbounded integer arithmetic);
* parameter names: dotted paths such as ``scenario.speed_kmh`` or
  ``catenary.contact_wire.tension_N``, optionally indexed, ``pantograph.masses_kg[0]``
  (an ``a.b.c`` chain is looked up as the string ``"a.b.c"``; no attribute is ever accessed);
* ``+ - * / // % **``, unary ``+ -``, comparisons, ``and or not`` and ``x if c else y``;
* the math functions and constants of :data:`FUNCTIONS` / :data:`CONSTANTS` (``sqrt``, ``exp``,
  ``log``, ``sin``, ..., ``min``, ``max``, ``abs``; ``pi``, ``e``), called with positional arguments.

A :class:`Grammar` narrows this set for one kind of formula (the criteria file allows only
numbers, the name ``v_kmh`` and ``+ - * / **``); :data:`FULL` is all of it. Everything else (other
names, attribute access on values, calls of anything else, keyword arguments, lambdas,
comprehensions, strings, subscripts other than a constant integer index of a parameter) is refused
when the formula is compiled, with a :class:`FormulaError` that says what is allowed.

:meth:`Formula.evaluate` is strict (a math error, a too large exponent or a result that is not
finite raises FormulaError); :meth:`Formula.evaluate_ieee` uses IEEE float64 arithmetic, where an
overflow gives ``inf`` and ``0/0`` gives ``nan``.
"""
from __future__ import annotations

import ast
import math
import operator
from dataclasses import dataclass
from typing import Any, Mapping, Optional

import numpy as np

__all__ = ["FormulaError", "Formula", "Grammar", "FULL", "compile_formula", "FUNCTIONS", "CONSTANTS",
           "MAX_FORMULA_CHARS"]

MAX_FORMULA_CHARS = 500
_MAX_DEPTH = 60
_MAX_POWER_EXPONENT = 1.0e4

FUNCTIONS = {
    "sqrt": math.sqrt, "exp": math.exp, "log": math.log, "log10": math.log10, "log2": math.log2,
    "sin": math.sin, "cos": math.cos, "tan": math.tan, "asin": math.asin, "acos": math.acos,
    "atan": math.atan, "atan2": math.atan2, "sinh": math.sinh, "cosh": math.cosh, "tanh": math.tanh,
    "hypot": math.hypot, "floor": math.floor, "ceil": math.ceil, "abs": abs, "min": min, "max": max,
    "round": round, "degrees": math.degrees, "radians": math.radians,
}
"""Functions a formula may call (positional arguments only)."""

CONSTANTS = {"pi": math.pi, "e": math.e, "tau": math.tau}
"""Named constants a formula may use."""

_BINOPS = {
    ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
    ast.FloorDiv: operator.floordiv, ast.Mod: operator.mod, ast.Pow: operator.pow,
}
_BINOP_TEXT = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.FloorDiv: "//", ast.Mod: "%",
               ast.Pow: "**"}
_UNARYOPS = {ast.UAdd: operator.pos, ast.USub: operator.neg, ast.Not: operator.not_}
_COMPARE = {
    ast.Lt: operator.lt, ast.LtE: operator.le, ast.Gt: operator.gt, ast.GtE: operator.ge,
    ast.Eq: operator.eq, ast.NotEq: operator.ne,
}


class FormulaError(ValueError):
    """A formula that cannot be compiled or evaluated; ``str()`` says why and what is allowed."""


@dataclass(frozen=True)
class Grammar:
    """What one kind of formula may use: a subset of the operations of this module.

    binops: the binary operators (ast classes of ``+ - * / // % **``); unary: ``+ -`` and, with
    ``logic``, ``not``; comparisons, logic (``and or not``), conditional (``x if c else y``),
    functions and constants: whether they are allowed; names: the allowed parameter names (None:
    any dotted parameter path); max_chars: the longest formula text.
    """

    binops: tuple = tuple(_BINOPS)
    comparisons: bool = True
    logic: bool = True
    conditional: bool = True
    functions: bool = True
    constants: bool = True
    names: Optional[tuple[str, ...]] = None
    max_chars: int = MAX_FORMULA_CHARS

    def allows_unary(self, op: type) -> bool:
        return op in (ast.UAdd, ast.USub) or (op is ast.Not and self.logic)

    def describe(self) -> str:
        """What a formula of this grammar may contain, for messages."""
        if self.names is None:
            names = "parameter names by dotted path (e.g. scenario.speed_kmh, pantograph.masses_kg[0])"
        else:
            names = f"the name{'s' if len(self.names) > 1 else ''} {', '.join(self.names)}"
        items = ["numbers", names, " ".join(_BINOP_TEXT[op] for op in self.binops)]
        if self.comparisons:
            items.append("comparisons")
        if self.logic:
            items.append("and/or/not")
        if self.conditional:
            items.append("'x if c else y'")
        tail = []
        if self.constants:
            tail.append(f"the constants {', '.join(CONSTANTS)}")
        if self.functions:
            tail.append(f"the functions {', '.join(FUNCTIONS)}")
        if not tail:
            return ", ".join(items) + " and parentheses"
        return ", ".join(items) + ", " + " and ".join(tail)


FULL = Grammar()
"""Everything this module knows (the formulas of derived sweep parameters)."""


def _dotted(node: ast.AST) -> str | None:
    """``a.b.c`` (Name and Attribute chain) or ``a.b[0]`` as a string, else None."""
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        base = _dotted(node.value)
        return None if base is None or "[" in base else f"{base}.{node.attr}"
    if isinstance(node, ast.Subscript):
        base = _dotted(node.value)
        idx = node.slice
        if (base is not None and "[" not in base and isinstance(idx, ast.Constant)
                and type(idx.value) is int and idx.value >= 0):
            return f"{base}[{idx.value}]"
    return None


@dataclass(frozen=True)
class Formula:
    """A compiled formula: its text, the tree and the parameter names it reads (dotted paths)."""

    text: str
    tree: ast.Expression
    names: tuple[str, ...]

    def evaluate(self, values: Mapping[str, Any]) -> float:
        """The formula's value for the parameter ``values`` (dotted path -> number) as a float.

        Raises FormulaError for a missing name, a math error (domain, division by zero, overflow),
        an exponent above 1e4 or a result that is not a finite number.
        """
        out = self._run(values, ieee=False)
        if not math.isfinite(out):
            raise FormulaError(f"formula {self.text!r}: the value is {out} (not a finite number)")
        return out

    def evaluate_ieee(self, values: Mapping[str, Any]) -> float:
        """The formula's value in IEEE float64 arithmetic: an overflow gives ``inf``, ``0/0`` gives
        ``nan`` (no exponent limit: a float power cannot hang). Raises FormulaError for a missing
        name or a math function's domain error."""
        with np.errstate(all="ignore"):
            return float(self._run(values, ieee=True))

    def _run(self, values: Mapping[str, Any], ieee: bool):
        number = np.float64 if ieee else float

        def num(x, what):
            try:
                return number(x)  # bool, int, float, numpy scalars
            except (TypeError, ValueError):
                raise FormulaError(f"{what} = {x!r} is not a number") from None

        def ev(node):
            if isinstance(node, ast.Expression):
                return ev(node.body)
            if isinstance(node, ast.Constant):
                return number(node.value)
            name = _dotted(node)
            if name is not None:
                if name in CONSTANTS:
                    return number(CONSTANTS[name])
                if name not in values:
                    raise FormulaError(f"no value for {name!r}")
                return num(values[name], name)
            if isinstance(node, ast.BinOp):
                a, b = ev(node.left), ev(node.right)
                if not ieee and isinstance(node.op, ast.Pow) and abs(b) > _MAX_POWER_EXPONENT:
                    raise FormulaError(f"exponent {b:g} too large (at most {_MAX_POWER_EXPONENT:g})")
                return number(_BINOPS[type(node.op)](a, b))
            if isinstance(node, ast.UnaryOp):
                return number(_UNARYOPS[type(node.op)](ev(node.operand)))
            if isinstance(node, ast.BoolOp):
                if isinstance(node.op, ast.And):
                    out = number(1.0)
                    for v in node.values:
                        out = ev(v)
                        if not out:
                            return out
                    return out
                out = number(0.0)
                for v in node.values:
                    out = ev(v)
                    if out:
                        return out
                return out
            if isinstance(node, ast.Compare):
                left = ev(node.left)
                for op, comp in zip(node.ops, node.comparators):
                    right = ev(comp)
                    if not _COMPARE[type(op)](left, right):
                        return number(0.0)
                    left = right
                return number(1.0)
            if isinstance(node, ast.IfExp):
                return ev(node.body) if ev(node.test) else ev(node.orelse)
            if isinstance(node, ast.Call):
                return num(FUNCTIONS[node.func.id](*[ev(a) for a in node.args]), node.func.id)
            raise FormulaError(f"{type(node).__name__} not allowed")  # pragma: no cover (compile refuses)

        try:
            return ev(self.tree)
        except FormulaError as exc:
            raise FormulaError(f"formula {self.text!r}: {exc}") from None
        except (ArithmeticError, ValueError, TypeError) as exc:
            raise FormulaError(f"formula {self.text!r}: {type(exc).__name__}: {exc}") from None


def compile_formula(text: Any, grammar: Grammar = FULL) -> Formula:
    """Parse and check a formula against ``grammar`` (default: all of it, see the module docstring).

    Raises FormulaError (a ValueError) with the offending piece and the allowed constructs.
    """
    if not isinstance(text, str):
        raise FormulaError(f"expected a string formula, got {type(text).__name__}")
    if not text.strip():
        raise FormulaError("empty formula")
    if len(text) > grammar.max_chars:
        raise FormulaError(f"longer than {grammar.max_chars} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise FormulaError(f"syntax error ({exc.msg})") from None
    names: list[str] = []
    allowed = grammar.describe()

    def bad(node, why=""):
        piece = ast.unparse(node)
        raise FormulaError(f"{piece!r} not allowed{why}; allowed: {allowed}")

    def check(node, depth=0):
        if depth > _MAX_DEPTH:
            raise FormulaError(f"nested deeper than {_MAX_DEPTH} levels")
        if isinstance(node, ast.Expression):
            return check(node.body, depth + 1)
        if isinstance(node, ast.Constant):
            if type(node.value) not in (int, float):
                bad(node, " (only numbers are allowed as literals)")
            return
        if isinstance(node, (ast.Name, ast.Attribute, ast.Subscript)):
            name = _dotted(node)
            if name is None:
                bad(node, " (names are parameter paths like scenario.speed_kmh, indexed only by a constant "
                          "integer like pantograph.masses_kg[0])")
            if any(part.startswith("_") for part in name.replace("[", ".").split(".")):
                bad(node, " (no name may start with an underscore)")
            if grammar.functions and name in FUNCTIONS:
                bad(node, f" ({name} is a function: call it, {name}(...))")
            if grammar.constants and name in CONSTANTS:
                return
            if grammar.names is not None and name not in grammar.names:
                bad(node, f" (unknown name; the names are {', '.join(grammar.names)})")
            if name not in names:
                names.append(name)
            return
        if isinstance(node, ast.BinOp) and type(node.op) in grammar.binops:
            check(node.left, depth + 1)
            check(node.right, depth + 1)
            return
        if isinstance(node, ast.UnaryOp) and grammar.allows_unary(type(node.op)):
            return check(node.operand, depth + 1)
        if isinstance(node, ast.BoolOp) and grammar.logic:
            for v in node.values:
                check(v, depth + 1)
            return
        if isinstance(node, ast.Compare) and grammar.comparisons and all(type(op) in _COMPARE for op in node.ops):
            check(node.left, depth + 1)
            for c in node.comparators:
                check(c, depth + 1)
            return
        if isinstance(node, ast.IfExp) and grammar.conditional:
            for v in (node.test, node.body, node.orelse):
                check(v, depth + 1)
            return
        if isinstance(node, ast.Call) and grammar.functions:
            if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS:
                bad(node, " (only the listed math functions may be called)")
            if node.keywords:
                bad(node, " (keyword arguments are not allowed)")
            for a in node.args:
                if isinstance(a, ast.Starred):
                    bad(node, " (no *arguments)")
                check(a, depth + 1)
            return
        bad(node)

    check(tree)
    return Formula(text=text, tree=tree, names=tuple(names))
