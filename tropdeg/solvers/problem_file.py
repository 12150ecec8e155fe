"""A problem file's cut of L: ``"datum"``, ``"constraints"``, ``"data"`` (docs/problems.md).

The part of a problem file read so far (issue 22, phase 2)::

    {"datum": ["ul", "vl", "ur", "vr"],
     "constraints": [{"x11": "ul*ur", "x13": "ul", "x13*l": "ul*(ur^2+vr^2)", ...}],
     "data": 8}

``datum`` names one datum's entries; each constraint maps a coordinate of X_[u] (a label as
:meth:`~tropdeg.models.config.Configuration.distorted_names` writes it) to its coefficient,
a polynomial in the entries read by the strict parser :mod:`tropdeg.backends.polytext`
(never evaluated as code); coordinates left out have the coefficient 0; ``data`` is the
number of data, and ``data × len(constraints)`` must be dim X_[u].  Everything else is a
one-line :class:`~tropdeg.errors.SolverError` naming the problem and the fix, before any
work.  The file's other keys (``configuration``, ``nonzero``, ``read``, ``scenes``) are a
design and are refused until they are read.

:func:`check_cut` then evaluates the cut at random rational data: C must have rank
dim X_[u], and so must C restricted to X_[u] (its points from the model's
``"parametrization"``, when it declares one): a constraint that is a combination of the
others, or one that vanishes on X_[u], cuts no finite X_[u] ∩ L.
"""

from __future__ import annotations

import math
import random
import re
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

from tropdeg.errors import SolverError
from tropdeg.solvers.cut import problem_labels
from tropdeg.solvers.problem import CutPoly, DataCut, Problem, Reads

__all__ = [
    "CUT_KEYS",
    "MAX_CUT_TERMS",
    "MAX_ENTRIES",
    "MAX_PROBLEM_BYTES",
    "PROBLEM_KEYS",
    "ProblemSpec",
    "SceneSpec",
    "check_cut",
    "cut_to_json",
    "load_cut",
    "load_problem",
    "mismatch",
    "parse_cut",
    "parse_problem",
    "placement",
]

CUT_KEYS = ("datum", "constraints", "data")
"""The keys of a problem file that declare its cut."""
PROBLEM_KEYS = ("name", "description", "configuration", *CUT_KEYS, "nonzero", "read", "scenes")
"""Every key of a problem file (:func:`parse_problem`); any other is refused."""
MAX_PROBLEM_BYTES = 16 * 2**20
"""The largest problem file read (16 MiB)."""
MAX_ENTRIES = 100
"""The most entries of one datum."""
MAX_CUT_TERMS = 200_000
"""The most terms of all the coefficients of a cut together."""

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_EXAMPLE = '{"datum": ["ul", "vl", "ur", "vr"], "constraints": [{"x13": "ul", ...}], "data": 8}'


def _shown(value: object, limit: int = 40) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _brief(names: Sequence[str], limit: int = 8) -> str:
    if len(names) <= limit:
        return ", ".join(names)
    return ", ".join([*names[: limit - 2], "...", names[-1]])


def parse_cut(
    data: object,
    labels: Sequence[str],
    dim: int,
    name: str,
    keys: Sequence[str] = CUT_KEYS,
) -> DataCut:
    """The :class:`~tropdeg.solvers.problem.DataCut` a problem file declares, for X_[u]
    with the coordinates ``labels`` and dimension ``dim``; ``name`` (the problem's) heads
    every error.  ``keys``: the keys the file may have (a whole problem file's, for
    :func:`parse_problem`)."""
    where = f"problem {name!r}"
    if not isinstance(data, dict):
        raise SolverError(f"{where}: a problem file holds a JSON object like {_EXAMPLE}")
    for key in data:
        if key not in keys:
            raise SolverError(
                f"{where}: unknown key {_shown(key)} in the problem file; the keys read are "
                f"{', '.join(keys)}"
            )
    missing = [k for k in CUT_KEYS if k not in data]
    if missing:
        raise SolverError(f"{where}: the problem file gives no {', '.join(map(repr, missing))}")
    entries = _entries(data["datum"], where)
    count = data["data"]
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise SolverError(f'{where}: "data" must be the number of data, an integer ≥ 1')
    constraints = data["constraints"]
    if not isinstance(constraints, list) or not constraints:
        raise SolverError(
            f'{where}: "constraints" must be a list of objects, coordinate → coefficient'
        )
    n_rows = count * len(constraints)
    if n_rows < dim:
        raise SolverError(
            f"{where}: {count} data × {len(constraints)} constraints = {n_rows}, but dim X_[u] "
            f"= {dim}; give as many data as make data × constraints = {dim}"
        )
    if n_rows >= len(labels):
        raise SolverError(
            f"{where}: {count} data × {len(constraints)} constraints = {n_rows} on "
            f"P^{len(labels) - 1} leave no point; give as many data as make data × "
            f"constraints = dim X_[u] = {dim} (more, below {len(labels)}, for an "
            "overdetermined cut)"
        )
    index = {label: j for j, label in enumerate(labels)}
    rows = []
    terms = 0
    for k, constraint in enumerate(constraints, start=1):
        row, size = _constraint(constraint, k, entries, index, labels, where)
        terms += size
        if terms > MAX_CUT_TERMS:
            raise SolverError(
                f"{where}: the coefficients have more than {MAX_CUT_TERMS} terms together; "
                "a cut that large is not supported"
            )
        rows.append(row)
    return DataCut(entries, tuple(rows), count, len(labels))


def _entries(value: object, where: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not value or len(value) > MAX_ENTRIES:
        raise SolverError(
            f'{where}: "datum" must be a list of 1 to {MAX_ENTRIES} names, the entries of '
            'one datum, like ["ul", "vl", "ur", "vr"]'
        )
    for e in value:
        if not isinstance(e, str) or len(e) > 200 or not _IDENT.fullmatch(e):
            raise SolverError(
                f'{where}: a "datum" entry must be a name of letters, digits and _, not {_shown(e)}'
            )
    if len(set(value)) != len(value):
        twice = next(e for e in value if value.count(e) > 1)
        raise SolverError(f'{where}: "datum" names {twice!r} twice; name each entry once')
    return tuple(value)


def _constraint(
    value: object,
    k: int,
    entries: tuple[str, ...],
    index: dict[str, int],
    labels: Sequence[str],
    where: str,
) -> tuple[tuple[tuple[int, CutPoly], ...], int]:
    from tropdeg.backends import polytext

    if not isinstance(value, dict) or not value:
        raise SolverError(
            f"{where}: constraint {k} must be an object from coordinates of X_[u] to "
            'coefficients, like {"x13": "ul"}'
        )
    row: list[tuple[int, CutPoly]] = []
    size = 0
    for label, text in value.items():
        if label not in index:
            raise SolverError(
                f"{where}: constraint {k} names {_shown(label)}, which is not a coordinate of "
                f"X_[u]; its coordinates are {_brief(list(labels))}"
            )
        if not isinstance(text, str):
            raise SolverError(
                f"{where}: constraint {k}, coordinate {label!r}: the coefficient must be a "
                f"polynomial in the datum's entries written as a string, not {_shown(text)}"
            )
        try:
            terms = polytext.parse(text, entries)
        except polytext.PolynomialError as exc:
            raise SolverError(
                f"{where}: constraint {k}, coordinate {label!r}: the coefficient {exc}; write "
                f"a polynomial in the datum's entries {_brief(list(entries))}"
            ) from None
        poly = tuple(sorted((tuple(m), Fraction(c)) for m, c in terms.items() if c))
        if poly:
            row.append((index[label], poly))
            size += len(poly)
    if not row:
        raise SolverError(f"{where}: constraint {k} has only zero coefficients; remove it")
    return tuple(sorted(row)), size


def load_cut(path: str | Path, problem: Problem, variables: Sequence[str] | None = None) -> DataCut:
    """The cut of the problem file ``path`` for ``problem`` (X_[u] with the configuration in
    the model's ``variables``; default x11 ... x33), read by tropdeg's bounded reader."""
    from tropdeg.jsonio import read_json

    data = read_json(path, "problem file", SolverError, limit=MAX_PROBLEM_BYTES)
    return parse_cut(data, problem_labels(problem, variables), problem.n_pairs, problem.name)


def _text(poly: CutPoly, entries: Sequence[str]) -> str:
    parts: list[str] = []
    for m, c in poly:
        mono = "*".join(n if a == 1 else f"{n}^{a}" for n, a in zip(entries, m, strict=True) if a)
        mag = abs(c)
        body = mono if mono and mag == 1 else f"{mag}*{mono}" if mono else str(mag)
        parts.append(("- " if c < 0 else "+ " if parts else "") + body)
    return " ".join(parts)


def cut_to_json(cut: DataCut, labels: Sequence[str]) -> dict[str, Any]:
    """The ``datum``/``constraints``/``data`` of a problem file for ``cut``, in the labels of
    X_[u]'s coordinates: what :func:`parse_cut` reads back to the same cut."""
    return {
        "datum": list(cut.entries),
        "constraints": [
            {labels[j]: _text(poly, cut.entries) for j, poly in row} for row in cut.constraints
        ],
        "data": cut.n_data,
    }


# --------------------------------------------------------------------------------------------
# the check at random points
# --------------------------------------------------------------------------------------------


def _rank(rows: Sequence[Sequence[Fraction]]) -> int:
    import flint

    m = flint.fmpq_mat(
        len(rows),
        len(rows[0]),
        [flint.fmpq(v.numerator, v.denominator) for row in rows for v in row],
    )
    return int(m.rank())


def _value(terms: dict[tuple[int, ...], Any], point: Sequence[Fraction]) -> Fraction:
    total = Fraction(0)
    for m, c in terms.items():
        value = Fraction(c)
        for x, a in zip(point, m, strict=True):
            if a:
                value *= x**a
        total += value
    return total


def _rational(rng: random.Random) -> Fraction:
    """A random rational a/b, |a| ≤ 10^4, 1 ≤ b ≤ 10^4."""
    return Fraction(rng.randint(-(10**4), 10**4), rng.randint(1, 10**4))


def _draw(rng: random.Random, n: int, e: int) -> list[list[Fraction]]:
    return [[_rational(rng) for _ in range(e)] for _ in range(n)]


def placement(problem: Problem, model: Any) -> tuple[tuple[int, tuple[int, ...]], ...]:
    """For each coordinate x·λ^α of X_[u]: the index of its variable x in the model and α,
    by the model's matrix (its entry (i, j) is the coordinate's)."""
    entries = model.entries(two_view=problem.two_view is not None)
    var_at = {ij: model.variables.index(v) for v, ij in entries.items()}
    return tuple((var_at[(c.row, c.col)], c.alpha) for c in problem.coordinates)


def _lift(
    x: Sequence[Fraction], lam: Sequence[Fraction], placed: Sequence[tuple[int, tuple[int, ...]]]
) -> list[Fraction]:
    """The point m of X_[u] over x ∈ X and the parameters λ: m_j = x_{v(j)}·λ^{α_j}."""
    out = []
    for var, alpha in placed:
        value = x[var]
        for lk, a in zip(lam, alpha, strict=True):
            value *= lk**a
        out.append(value)
    return out


def _points_of_x_u(
    problem: Problem, model: Any, count: int, rng: random.Random
) -> list[list[Fraction]]:
    """``count`` points m of X_[u] over Q: x from the model's parametrisation at random
    rational parameters, λ random, m_j = x_{v(j)}·λ^{α_j} for the coordinate x_{v(j)}·λ^{α_j}."""
    placed = placement(problem, model)
    nums, dens = model.parametrization.terms()
    k = len(model.parametrization.parameters)
    out: list[list[Fraction]] = []
    for _ in range(50 * count):
        if len(out) == count:
            break
        t = [_rational(rng) for _ in range(k)]
        x = []
        for num, den in zip(nums, dens, strict=True):
            d = Fraction(1) if den is None else _value(den, t)
            if d == 0:
                break
            x.append(_value(num, t) / d)
        else:
            lam = [_rational(rng) or Fraction(1) for _ in problem.parameters]
            out.append(_lift(x, lam, placed))
    if len(out) < count:
        raise SolverError(
            f"problem {problem.name!r}: the model's parametrization has a zero denominator at "
            "every random point tried; check its denominators"
        )
    return out


def check_cut(cut: DataCut, problem: Problem, model: Any = None, seed: int = 0) -> str:
    """Check ``cut`` at random rational data (one-line :class:`SolverError` if it fails).

    C must have rank n·c = dim X_[u]; with the model's ``"parametrization"`` (``model``, a
    :class:`~tropdeg.models.model.Model`), so must C·M, M the matrix of N + 3 random points
    of X_[u] (they span its linear span): the data cut dim X_[u] independent conditions on
    X_[u], a necessary condition for a finite X_[u] ∩ L.  Returns what was checked.
    """
    where = f"problem {problem.name!r}"
    if not problem.n_pairs <= cut.n_rows < len(problem.variables) or cut.n_coordinates != len(
        problem.variables
    ):
        raise SolverError(
            f"{where}: the cut gives {cut.n_rows} constraints on {cut.n_coordinates} "
            f"coordinates; X_[u] has dimension {problem.n_pairs} in P^{len(problem.variables) - 1}"
        )
    rng = random.Random(seed)
    # a rank below n·c at one draw may be bad luck (a nonzero minor vanishing at the draw,
    # which random rationals of this size make very unlikely): a second draw decides
    for _ in range(2):
        c = cut.evaluate_exact(_draw(rng, cut.n_data, len(cut.entries)))
        rank = _rank(c)
        if rank == cut.n_rows:
            break
    else:
        raise SolverError(
            f"{where}: at random data the {cut.n_rows} constraints have rank {rank}: some are "
            "combinations of the others; declare independent constraints"
        )
    if model is None or model.parametrization is None:
        return (
            f"C has rank {cut.n_rows} at random data; the check on X_[u] is skipped (the "
            'model declares no "parametrization")'
        )
    for _ in range(2):
        c = cut.evaluate_exact(_draw(rng, cut.n_data, len(cut.entries)))
        points = _points_of_x_u(problem, model, len(problem.variables) + 2, rng)
        cm = [
            [sum((a * b for a, b in zip(row, m, strict=True)), Fraction(0)) for m in points]
            for row in c
        ]
        rank = _rank(cm)
        if rank == cut.n_rows:
            break
    else:
        raise SolverError(
            f"{where}: on X_[u] (points from the model's parametrization) the constraints of "
            f"random data have rank {rank} < {cut.n_rows}: some constraint "
            "vanishes on X_[u] or is a combination of the others there; the data cut no "
            "finite X_[u] ∩ L"
        )
    return f"C has rank {cut.n_rows} at random data, on P^N and on X_[u]"


# --------------------------------------------------------------------------------------------
# a whole problem file: configuration, cut, nonzero forms, reads and scenes
# --------------------------------------------------------------------------------------------

Terms = dict[tuple[int, ...], Fraction]
Quotient = tuple[Terms, Terms | None]
"""A numerator and a denominator (None: 1), polynomials in some named variables."""


@dataclass(frozen=True)
class SceneSpec:
    """How a problem file draws test scenes (``"scenes"``), parsed.

    ``parameters``: the model parametrisation's parameters, then the configuration's
    distortion parameters, each with a real range; ``free``: per datum, names with ranges;
    ``entries``: each entry of a datum as a quotient of polynomials in ``parameters`` and
    ``free`` (in that order).  The truth m is the parametrisation at the parameters, each
    coordinate x·λ^α multiplied by the λ's (:func:`tropdeg.solvers.declared.draw_scenes`).
    """

    parameters: tuple[str, ...]
    ranges: tuple[tuple[float, float], ...]
    free: tuple[str, ...]
    free_ranges: tuple[tuple[float, float], ...]
    entries: tuple[Quotient, ...]
    coordinates: tuple[Quotient, ...]
    """The model's parametrisation: each variable of X as a quotient in ``parameters``."""
    where: tuple[tuple[int, tuple[int, ...]], ...]
    """For each coordinate of X_[u]: (index of its variable of X, exponent α of the λ's)."""


@dataclass(frozen=True)
class ProblemSpec:
    """A problem file, parsed once at the boundary: the :class:`Problem` (its cut, nonzero
    forms and reads) and how to draw its scenes (None: the file declares none)."""

    problem: Problem
    scenes: SceneSpec | None


def _poly(text: object, names: Sequence[str], what: str, where: str) -> Terms:
    from tropdeg.backends import polytext

    if not isinstance(text, str):
        raise SolverError(f"{where}: {what} must be a polynomial written as a string")
    try:
        terms = polytext.parse(text, names)
    except polytext.PolynomialError as exc:
        raise SolverError(
            f"{where}: {what} {exc}; write a polynomial in {_brief(list(names))}"
        ) from None
    return {tuple(m): Fraction(c) for m, c in terms.items() if c}


def _quotient(value: object, names: Sequence[str], what: str, where: str) -> Quotient:
    if isinstance(value, list):
        if len(value) != 2:
            raise SolverError(f"{where}: {what} must be a polynomial or [numerator, denominator]")
        den = _poly(value[1], names, f"{what}'s denominator", where)
        if not den:
            raise SolverError(f"{where}: {what} has the denominator 0")
        return _poly(value[0], names, what, where), den
    return _poly(value, names, what, where), None


def _range(value: object, what: str, where: str) -> tuple[float, float]:
    ok = (
        isinstance(value, list)
        and len(value) == 2
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        and all(math.isfinite(v) for v in value)
        and value[0] <= value[1]
    )
    if not ok or not isinstance(value, list):
        raise SolverError(f"{where}: the range of {what} must be [low, high], two finite numbers")
    return float(value[0]), float(value[1])


def _names_with_ranges(value: object, what: str, where: str) -> tuple[tuple[str, ...], tuple]:
    if not isinstance(value, dict) or len(value) > MAX_ENTRIES:
        raise SolverError(f'{where}: "scenes" {what} must be an object, name → [low, high]')
    for name in value:
        if not _IDENT.fullmatch(name):
            raise SolverError(f"{where}: {_shown(name)} is not a name of letters, digits and _")
    return tuple(value), tuple(_range(v, repr(k), where) for k, v in value.items())


def _sparse(terms: Terms) -> tuple[tuple[Fraction, tuple[int, ...]], ...]:
    return tuple((c, m) for m, c in sorted(terms.items(), reverse=True))


def _reads(value: object, problem: Problem, labels: Sequence[str], where: str) -> Reads:
    example = '{"P": [["p11", "p12"], ["p21", "p22"]], "f": ["p11^2", "p31^2"]}'
    if not isinstance(value, dict) or len(value) > MAX_ENTRIES:
        raise SolverError(f'{where}: "read" must be an object like {example}')
    index = {label: j for j, label in enumerate(labels)}
    matrices, roots = [], []
    for name, spec in value.items():
        if not _IDENT.fullmatch(name) or name in problem.parameters:
            raise SolverError(
                f'{where}: "read" names {_shown(name)}; use a new name of letters, digits and _ '
                "(the distortion parameters are read by their own names)"
            )
        if isinstance(spec, list) and spec and all(isinstance(r, list) for r in spec):
            rows = []
            for r in spec:
                if not r or len(r) != len(spec[0]) or any(e not in index for e in r):
                    raise SolverError(
                        f'{where}: "read" {name!r} must be rows of equal length of coordinates '
                        f"of X_[u]; its coordinates are {_brief(list(labels))}"
                    )
                rows.append(tuple(index[e] for e in r))
            matrices.append((name, tuple(rows)))
        else:
            num, den = _quotient(spec, problem.variables, f'"read" {name!r}', where)
            if den is None or {sum(m) for m in (*num, *den)} != {sum(next(iter(num)))}:
                raise SolverError(
                    f'{where}: "read" {name!r} must be [numerator, denominator] of one degree '
                    "in the coordinates (a function on P^N), whose square root is reported"
                )
            roots.append((name, _sparse(num), _sparse(den)))
    return Reads(tuple(matrices), tuple(roots))


def _scenes(value: object, model: Any, problem: Problem, entries: Sequence[str], where: str):
    if model.parametrization is None:
        raise SolverError(
            f'{where}: "scenes" draw the truth from the model\'s "parametrization", which the '
            'model file does not declare; add it, or remove "scenes"'
        )
    keys = ("parameters", "free", "datum")
    if not isinstance(value, dict) or set(value) != set(keys):
        raise SolverError(f'{where}: "scenes" must be an object with the keys {", ".join(keys)}')
    params, ranges = _names_with_ranges(value["parameters"], "parameters", where)
    wanted = (*model.parametrization.parameters, *problem.parameters)
    if set(params) != set(wanted) or len(params) != len(wanted):
        raise SolverError(
            f'{where}: "scenes" "parameters" must give a range to each of {", ".join(wanted)} '
            "(the parametrization's and the distortion parameters), and to nothing else"
        )
    order = [params.index(p) for p in wanted]
    params, ranges = tuple(params[k] for k in order), tuple(ranges[k] for k in order)
    free, free_ranges = _names_with_ranges(value["free"], "free", where)
    if set(free) & set(params):
        raise SolverError(f'{where}: a "scenes" free name is also a parameter')
    datum = value["datum"]
    if not isinstance(datum, dict) or set(datum) != set(entries):
        raise SolverError(
            f'{where}: "scenes" "datum" must give each entry of the datum '
            f"({', '.join(entries)}) as a polynomial or [numerator, denominator]"
        )
    names = (*params, *free)
    quotients = tuple(_quotient(datum[e], names, f"the scene entry {e!r}", where) for e in entries)
    nums, dens = model.parametrization.terms()
    coordinates = tuple(
        (
            {m: Fraction(c) for m, c in n.items()},
            None if d is None else {m: Fraction(c) for m, c in d.items()},
        )
        for n, d in zip(nums, dens, strict=True)
    )
    return SceneSpec(
        params, ranges, free, free_ranges, quotients, coordinates, placement(problem, model)
    )


def parse_problem(data: object, model: Any, name: str = "") -> ProblemSpec:
    """A whole problem file for ``model`` (a :class:`~tropdeg.models.model.Model`), parsed
    and checked: the configuration u, the cut (:func:`parse_cut`), the ``nonzero`` forms
    (per datum, coordinate → polynomial in the entries, as a constraint), the ``read``
    outputs and the ``scenes``; the degree and dimension of X_[u] are tropdeg's
    (:func:`~tropdeg.solvers.from_model.problem_from_model`, the dimension from trop(X)
    when the model declares none).  Then :func:`check_cut`, and, with ``scenes``, the
    exact check that at a rational truth and data drawn from it every constraint vanishes
    and no nonzero form does (:func:`check_scenes`).  Every failure is one line.
    """
    from dataclasses import replace

    from tropdeg.models.config import parse_configuration
    from tropdeg.solvers.from_model import problem_from_model

    if not isinstance(data, dict):
        raise SolverError(f"problem {name!r}: a problem file holds a JSON object like {_EXAMPLE}")
    title = data.get("name", name or "problem")
    if not isinstance(title, str) or not title or len(title) > 200:
        raise SolverError('a problem file\'s "name" must be a string of 1 to 200 characters')
    where = f"problem {title!r}"
    for key in data:
        if key not in PROBLEM_KEYS:
            raise SolverError(
                f"{where}: unknown key {_shown(key)} in the problem file; the keys read are "
                f"{', '.join(PROBLEM_KEYS)}"
            )
    if "configuration" not in data:
        raise SolverError(f'{where}: the problem file gives no "configuration" (u); add it')
    try:
        config = parse_configuration(data["configuration"], model.variables)
    except Exception as exc:  # a ConfigError: one line, named
        raise SolverError(f"{where}: configuration: {exc}") from None
    problem = problem_from_model(title, model, config, None, str(data.get("description", "")))
    labels = config.distorted_names() if config.r else tuple(model.variables)
    cut = parse_cut(data, labels, problem.n_pairs, title, keys=PROBLEM_KEYS)
    nonzero = None
    if "nonzero" in data:
        forms = data["nonzero"]
        if not isinstance(forms, list) or not forms:
            raise SolverError(
                f'{where}: "nonzero" must be a list of forms, coordinate → coefficient, that '
                "vanish at no true solution (one per datum, as a constraint)"
            )
        index = {label: j for j, label in enumerate(labels)}
        rows = tuple(
            _constraint(form, k, cut.entries, index, labels, f"{where} nonzero")[0]
            for k, form in enumerate(forms, start=1)
        )
        nonzero = DataCut(cut.entries, rows, cut.n_data, len(labels))
    reads = _reads(data["read"], problem, labels, where) if "read" in data else None
    problem = replace(problem, cut=cut, nonzero=nonzero, reads=reads)
    check_cut(cut, problem, model)
    scenes = None
    if "scenes" in data:
        scenes = _scenes(data["scenes"], model, problem, cut.entries, where)
        check_scenes(problem, scenes)
    return ProblemSpec(problem, scenes)


def mismatch(problem: Problem, spec: ProblemSpec) -> str:
    """How a template's declared ``problem`` differs from the one its files give ("" if
    not): the ideal, the cut, the nonzero forms, the reads or the degree.  An overdetermined
    cut's ``count`` is the template's own (the files do not give it; Macaulay2 found it when
    the template was built), and loading checks it (:func:`~tropdeg.solvers.checks.self_check`)."""
    other = spec.problem
    for key in ("variables", "coordinates", "parameters", "generators", "n_pairs", "degree"):
        if getattr(problem, key) != getattr(other, key):
            return f"its {key.replace('_', ' ')} differ from the files'"
    for key in ("cut", "nonzero", "reads"):
        if getattr(problem, key) != getattr(other, key):
            return f"its {key} differs from the problem file's"
    return ""


def load_problem(path: str | Path, model: Any) -> ProblemSpec:
    """:func:`parse_problem` of the file ``path``, read by tropdeg's bounded reader."""
    from tropdeg.jsonio import read_json

    data = read_json(path, "problem file", SolverError, limit=MAX_PROBLEM_BYTES)
    return parse_problem(data, model, Path(path).stem)


def _quotient_value(q: Quotient, point: Sequence[Fraction]) -> Fraction | None:
    num, den = q
    d = Fraction(1) if den is None else _value(den, point)
    return None if d == 0 else _value(num, point) / d


def check_scenes(problem: Problem, spec: SceneSpec, seed: int = 0) -> None:
    """At a random rational truth and data drawn from it by ``spec``, every constraint of
    the cut vanishes exactly and, for each datum, its nonzero forms do not: the file's cut,
    its scenes and its nonzero forms agree.  A one-line :class:`SolverError` otherwise."""
    rng = random.Random(seed)
    where = f"problem {problem.name!r}"
    cut = problem.cut
    assert cut is not None
    for _ in range(20):
        params = [_rational(rng) for _ in spec.parameters]
        base = params[: len(params) - len(problem.parameters)]
        x = [_quotient_value(q, base) for q in spec.coordinates]
        # each datum has its own free values: draw them once per datum
        drawn = []
        for _d in range(cut.n_data):
            free = [_rational(rng) for _ in spec.free]
            drawn.append([_quotient_value(q, [*params, *free]) for q in spec.entries])
        if any(v is None for v in x) or any(v is None for row in drawn for v in row):
            continue
        xs = [v for v in x if v is not None]
        data = [[v for v in row if v is not None] for row in drawn]
        m = _lift(xs, params[len(params) - len(problem.parameters) :], spec.where)
        break
    else:
        raise SolverError(f"{where}: the scenes' denominators vanish at every random point tried")
    c = cut.evaluate_exact(data)
    bad = [
        k
        for k, row in enumerate(c)
        if sum((a * b for a, b in zip(row, m, strict=True)), Fraction(0))
    ]
    if bad:
        d, k = divmod(bad[0], cut.n_constraints)
        raise SolverError(
            f'{where}: at a truth drawn by "scenes", constraint {k + 1} of datum {d + 1} does '
            "not vanish: the scenes, the parametrization and the constraints disagree"
        )
    if problem.nonzero is not None:
        values = problem.nonzero.evaluate_exact(data)
        if any(
            sum((a * b for a, b in zip(row, m, strict=True)), Fraction(0)) == 0 for row in values
        ):
            raise SolverError(
                f'{where}: a "nonzero" form vanishes at a truth drawn by "scenes"; it would '
                "discard the true solution"
            )
