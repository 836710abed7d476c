"""The runs of a sweep: its design's points and each run's overrides.

* ``grid``: the Cartesian product of the parameters' lists, in the order the keys are written,
  the last key fastest (as :func:`itertools.product`).
* ``random``, ``latin-hypercube``, ``sobol``: ``samples`` points in the unit cube (numpy's
  ``default_rng(seed)``, scipy.stats.qmc's LatinHypercube or scrambled Sobol with the same
  seed), each coordinate mapped through its parameter's inverse distribution function: normal
  ``[mean, sd]``, uniform ``[low, high]``, loguniform ``[low, high]`` (uniform in log), or a list
  (each value with the same probability).

[derived] expressions are arithmetic on the sweep variables: numbers, names, ``+ - * / **`` and
parentheses, parsed once with :mod:`ast` (no ``eval``).
"""

from __future__ import annotations

import ast
import itertools
import math
import operator
import warnings

import numpy as np

_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
        ast.Div: operator.truediv, ast.Pow: operator.pow, ast.USub: operator.neg,
        ast.UAdd: operator.pos}
#: a unit sample of exactly 0 or 1 would map to an infinite normal value
_U_EDGE = 2.0**-53


def parse_expression(text: str, names) -> tuple[ast.AST | None, str | None]:
    """(the parsed expression, None) or (None, why it is not one over ``names``)."""
    try:
        tree = ast.parse(text, mode="eval").body
    except SyntaxError as exc:
        return None, f"{text!r} is not an expression ({exc.msg})"
    for node in ast.walk(tree):
        if isinstance(node, ast.Name) and node.id not in names:
            known = ", ".join(names) or "none"
            return None, f"{text!r} uses {node.id!r}, which is not a sweep variable (sweep variables: {known})"
        allowed = (ast.BinOp, ast.UnaryOp, ast.Name, ast.Load, *_OPS)
        if not (isinstance(node, allowed) or (isinstance(node, ast.Constant) and is_number(node.value))):
            return None, (f"{text!r}: only numbers, sweep variables, + - * / ** and parentheses "
                          f"are allowed (not {type(node).__name__})")
    return tree, None


def is_number(value) -> bool:
    """A TOML number (an int or a float, not a boolean)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def evaluate(tree: ast.AST, values: dict):
    """The value of a parsed expression at these sweep-variable values."""
    if isinstance(tree, ast.Constant):
        return tree.value
    if isinstance(tree, ast.Name):
        return values[tree.id]
    if isinstance(tree, ast.UnaryOp):
        return _OPS[type(tree.op)](evaluate(tree.operand, values))
    return _OPS[type(tree.op)](evaluate(tree.left, values), evaluate(tree.right, values))


def points(sweep) -> list[dict]:
    """Every run's parameter values, key -> value, in design order."""
    keys = [p.key for p in sweep.parameters]
    if sweep.design == "grid":
        return [dict(zip(keys, combo)) for combo in itertools.product(*(p.values for p in sweep.parameters))]
    u = unit_samples(sweep.design, sweep.samples, len(keys), sweep.seed)
    columns = [inverse_cdf(p, u[:, j]) for j, p in enumerate(sweep.parameters)]
    return [dict(zip(keys, row)) for row in zip(*columns)]


def unit_samples(kind: str, n: int, d: int, seed: int) -> np.ndarray:
    """(n, d) points in the open unit cube from the design ``kind``."""
    from scipy.stats import qmc

    rng = np.random.default_rng(seed)
    if kind == "random":
        u = rng.random((n, d))
    elif kind == "latin-hypercube":
        u = qmc.LatinHypercube(d, rng=rng).random(n)
    else:
        with warnings.catch_warnings():  # any n is allowed; powers of 2 keep Sobol's balance
            warnings.simplefilter("ignore", UserWarning)
            u = qmc.Sobol(d, scramble=True, rng=rng).random(n)
    return np.clip(u, _U_EDGE, 1.0 - _U_EDGE)


def inverse_cdf(p, u: np.ndarray) -> list:
    """Parameter p's values at the unit samples u, as Python numbers (or the list's items)."""
    if p.distribution is None:
        n = len(p.values)
        return [p.values[min(int(x * n), n - 1)] for x in u]
    a, b = p.args
    if p.distribution == "normal":
        from scipy.stats import norm

        x = a + b * norm.ppf(u)
    elif p.distribution == "uniform":
        x = a + (b - a) * u
    else:
        x = np.exp(math.log(a) + (math.log(b) - math.log(a)) * u)
    return [float(v) for v in x]


def run_overrides(sweep, values: dict) -> dict:
    """The overrides of the run with these parameter values: [set], the scenario-key
    parameters, then the derived keys."""
    out = dict(sweep.set)
    out.update({k: v for k, v in values.items() if "." in k})
    out.update(derived_values(sweep, values))
    return out


def derived_values(sweep, values: dict) -> dict:
    """key -> value of every [derived] key at these parameter values."""
    return {key: evaluate(tree, values) for key, (_, tree) in sweep.derived.items()}
