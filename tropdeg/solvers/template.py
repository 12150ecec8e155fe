"""The solver template as data: its file format, its limits and its structural check.

A :class:`Template` is frozen data — the problem (I(X_[u]) and the camera), the formulation
(:mod:`tropdeg.solvers.formulation`), the rows μ·f_i, the columns E | R | B and the action —
with provenance and a SHA-256 checksum over its content.  :func:`load_template` reads a file
(untrusted): it refuses one whose checksum does not match, and, since anyone can compute a
checksum, one whose structure the online stage could not trust (:func:`structure_problem`),
each with one line.  The online stage (:mod:`tropdeg.solvers.online`) derives what it needs
from a template and caches it in :attr:`Template.cache`.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
from dataclasses import dataclass, field, replace
from fractions import Fraction
from functools import cached_property
from pathlib import Path
from typing import Any

from tropdeg.errors import SolverError
from tropdeg.solvers.formulation import Formulation, nullspace
from tropdeg.solvers.problem import Camera, Coordinate, DataCut, Problem, Reads

__all__ = ["FORMAT", "FORMAT_VERSION", "Template", "load_template", "structure_problem"]

Mono = tuple[int, ...]

FORMAT = "tropdeg-solver-template"
FORMAT_VERSION = 1


def _int(x: Any) -> int:
    """A JSON integer, strictly: 1.9, true and 1e400 are not integers of a template."""
    if type(x) is not int:
        raise TypeError(f"{x!r} is not an integer")
    return x


def _bool(x: Any) -> bool:
    """A JSON boolean, strictly: "no" and 1 are not booleans of a template."""
    if type(x) is not bool:
        raise TypeError(f"{str(x)[:40]!r} is not true or false")
    return x


def _str(x: Any) -> str:
    """A JSON string of at most 1000 characters."""
    if not isinstance(x, str) or len(x) > 1000:
        raise TypeError(f"{str(x)[:40]!r} is not a string of at most 1000 characters")
    return x


_RATIONAL = re.compile(r"-?[0-9]{1,1000}(/[0-9]{1,1000})?")


def _coefficient(c: Any) -> Fraction:
    """A coefficient as the writer writes it (``str`` of a Fraction: "a" or "a/b", at most
    1000 digits each); no exponents, so that "1e999999999" cannot ask for a billion digits."""
    if not isinstance(c, str) or not _RATIONAL.fullmatch(c):
        raise ValueError(f"the coefficient {str(c)[:40]!r} is not a rational a/b")
    return Fraction(c)


def _cut_to_json(cut: DataCut | None) -> dict[str, Any] | None:
    if cut is None:
        return None
    return {
        "entries": list(cut.entries),
        "n_data": cut.n_data,
        "n_coordinates": cut.n_coordinates,
        "constraints": [
            [[j, [[list(m), str(c)] for m, c in poly]] for j, poly in row]
            for row in cut.constraints
        ],
    }


def _cut_from_json(d: Any) -> DataCut | None:
    if d is None:
        return None
    return DataCut(
        entries=tuple(_str(x) for x in d["entries"]),
        constraints=tuple(
            tuple(
                (_int(j), tuple((tuple(_int(x) for x in m), _coefficient(c)) for m, c in poly))
                for j, poly in row
            )
            for row in d["constraints"]
        ),
        n_data=_int(d["n_data"]),
        n_coordinates=_int(d["n_coordinates"]),
    )


def _sparse_to_json(poly: Any) -> list[Any]:
    return [[str(c), list(e)] for c, e in poly]


def _sparse_from_json(d: Any) -> Any:
    return tuple((_coefficient(c), tuple(_int(x) for x in e)) for c, e in d)


def _reads_to_json(reads: Reads | None) -> dict[str, Any] | None:
    if reads is None:
        return None
    return {
        "matrices": [[name, [list(r) for r in rows]] for name, rows in reads.matrices],
        "roots": [[name, _sparse_to_json(a), _sparse_to_json(b)] for name, a, b in reads.roots],
    }


def _reads_from_json(d: Any) -> Reads | None:
    if d is None:
        return None
    return Reads(
        matrices=tuple(
            (_str(name), tuple(tuple(_int(j) for j in r) for r in rows))
            for name, rows in d["matrices"]
        ),
        roots=tuple(
            (_str(name), _sparse_from_json(a), _sparse_from_json(b)) for name, a, b in d["roots"]
        ),
    )


def _problem_to_json(p: Problem) -> dict[str, Any]:
    out = {
        "name": p.name,
        "model": p.model,
        "config": p.config,
        "parameters": list(p.parameters),
        "variables": list(p.variables),
        "coordinates": [[c.row, c.col, list(c.alpha)] for c in p.coordinates],
        "generators": [[[str(c), list(e)] for c, e in g] for g in p.generators],
        "n_pairs": p.n_pairs,
        "degree": p.degree,
        "camera": None
        if p.two_view is None
        else {
            "left_params": list(p.camera.left_params),
            "right_params": list(p.camera.right_params),
            "focal": p.camera.focal,
            "calibrated": p.camera.calibrated,
        },
        "description": p.description,
    }
    if p.cut is not None:  # a declared problem (two-view templates keep their format)
        out |= {
            "cut": _cut_to_json(p.cut),
            "nonzero": _cut_to_json(p.nonzero),
            "reads": _reads_to_json(p.reads),
        }
    if p.count is not None:  # an overdetermined cut (Problem)
        out["count"] = p.count
    return out


def _formulation_from_json(d: Any) -> Formulation | None:
    if d is None:
        return None
    if not isinstance(d, dict):
        raise TypeError("the formulation is not an object")
    return Formulation(
        kind=_str(d["kind"]),
        unknowns=tuple(_str(x) for x in d["unknowns"]),
        kept=tuple(_int(x) for x in d["kept"]),
        eliminated=tuple(_int(x) for x in d["eliminated"]),
        exponents=tuple(tuple(_int(x) for x in b) for b in d["exponents"]),
    )


def _problem_from_json(d: dict[str, Any]) -> Problem:
    cam = d["camera"]
    return Problem(
        name=_str(d["name"]),
        model=_str(d["model"]),
        config=d["config"],
        parameters=tuple(_str(x) for x in d["parameters"]),
        variables=tuple(_str(x) for x in d["variables"]),
        coordinates=tuple(
            Coordinate(_int(a), _int(b), tuple(_int(x) for x in c)) for a, b, c in d["coordinates"]
        ),
        generators=tuple(_sparse_from_json(g) for g in d["generators"]),
        n_pairs=_int(d["n_pairs"]),
        degree=_int(d["degree"]),
        two_view=None
        if cam is None
        else Camera(
            tuple(_int(x) for x in cam["left_params"]),
            tuple(_int(x) for x in cam["right_params"]),
            _str(cam["focal"]),
            _bool(cam["calibrated"]),
        ),
        description=_str(d.get("description", "")),
        cut=_cut_from_json(d.get("cut")),
        nonzero=_cut_from_json(d.get("nonzero")),
        reads=_reads_from_json(d.get("reads")),
        count=None if d.get("count") is None else _int(d["count"]),
    )


@dataclass(frozen=True)
class Template:
    """An elimination template: rows μ·f_i, columns E | R | B, action variable γ_a.

    ``shape`` is s × (s + |B|).  ``checksum`` is the SHA-256 of :meth:`payload` (empty until
    :meth:`sealed`).
    """

    problem: Problem
    action: int
    rows: tuple[tuple[int, Mono], ...]
    excessive: tuple[Mono, ...]
    reducible: tuple[Mono, ...]
    basis: tuple[Mono, ...]
    provenance: dict[str, Any] = field(default_factory=dict, compare=False, hash=False)
    checksum: str = ""
    e_rank: int = -1
    """rank of the E block if below len(excessive) (then E is eliminated by an SVD), else −1."""
    formulation_data: Formulation | None = None
    """How the data give the system (:mod:`tropdeg.solvers.formulation`); None: eq. (26)."""
    sign: int = 1
    """The action is t_a (+1) or 1/t_a (−1)."""
    elimination: str = "lu"
    """How the online stage eliminates: ``"lu"`` (the basis B, LU of [E R]) or ``"colpiv"``
    (a basis chosen per instance among the permissible monomials by QR with column
    pivoting, :mod:`tropdeg.solvers.colpiv`; the rows may then be more than |E| + |R|)."""
    cache: dict[str, Any] = field(default_factory=dict, compare=False, hash=False, repr=False)
    """What the online stage derives from the template, computed once
    (:func:`tropdeg.solvers.online.online`)."""

    @classmethod
    def from_generator(
        cls, problem: Problem, res: dict[str, Any], provenance: dict[str, Any]
    ) -> Template:
        return cls(
            problem=problem,
            action=int(res["action"]),
            rows=tuple((int(i), tuple(mu)) for i, mu in res["rows"]),
            excessive=tuple(tuple(m) for m in res["excessive"]),
            reducible=tuple(tuple(m) for m in res["reducible"]),
            basis=tuple(tuple(m) for m in res["basis"]),
            provenance=dict(provenance),
            e_rank=int(res.get("e_rank", -1)),
            formulation_data=res.get("formulation"),
            sign=int(res.get("sign", 1)),
            elimination=str(res.get("elimination", "lu")),
        )

    # ---- sizes ----------------------------------------------------------------------------

    @cached_property
    def formulation(self) -> Formulation:
        """The formulation (eq. (26) where the file names none)."""
        return self.formulation_data or nullspace(self.problem)

    @property
    def n(self) -> int:
        """The number of unknowns t (the γ of eq. (26), or an elimination's)."""
        return self.formulation.n

    @property
    def redundant(self) -> bool:
        """Whether |B| exceeds deg X_[u] (spurious eigenvectors are dropped by residual)."""
        return len(self.basis) > self.problem.n_solutions

    @property
    def shape(self) -> tuple[int, int]:
        """The template's size s × (s + |B|)."""
        return (len(self.rows), len(self.excessive) + len(self.reducible) + len(self.basis))

    # ---- serialisation --------------------------------------------------------------------

    def payload(self) -> dict[str, Any]:
        out = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "problem": _problem_to_json(self.problem),
            "action": self.action,
            "rows": [[i, list(mu)] for i, mu in self.rows],
            "excessive": [list(m) for m in self.excessive],
            "reducible": [list(m) for m in self.reducible],
            "basis": [list(m) for m in self.basis],
            "provenance": self.provenance,
        }
        if self.e_rank >= 0:
            out["e_rank"] = self.e_rank
        if self.formulation_data is not None:
            out["formulation"] = self.formulation_data.to_json()
        if self.sign != 1:
            out["sign"] = self.sign
        if self.elimination != "lu":
            out["elimination"] = self.elimination
        return out

    @staticmethod
    def _digest(payload: dict[str, Any]) -> str:
        text = json.dumps(payload, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def sealed(self) -> Template:
        """The same template with its checksum set."""
        return replace(self, checksum=self._digest(self.payload()))

    def to_json(self) -> dict[str, Any]:
        out = self.payload()
        out["sha256"] = self.checksum or self._digest(out)
        return out

    def write(self, path: str | Path) -> None:
        """Write the template file by tropdeg's one output policy
        (:func:`tropdeg.jsonio.write_output`: atomic, an existing file intact on failure)."""
        from tropdeg.jsonio import write_output

        write_output(path, json.dumps(self.to_json(), indent=None) + "\n", "template file")

    @classmethod
    def from_json(cls, data: Any, where: str = "template") -> Template:
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise SolverError(f"{where} is not a tropdeg solver template")
        version = data.get("format_version")
        if type(version) is not int or version != FORMAT_VERSION:
            raise SolverError(
                f"{where} has template format {version!r}; this tropdeg "
                f"reads {FORMAT_VERSION}; rebuild it with 'tropdeg solver build'"
            )
        stored = data.get("sha256")
        payload = {k: v for k, v in data.items() if k != "sha256"}
        digest = cls._digest(payload)
        if stored != digest:
            raise SolverError(
                f"{where} fails its checksum (the file was changed after it was built); "
                "rebuild it with 'tropdeg solver build' or scripts/build_solvers.py"
            )
        try:
            tpl = cls(
                problem=_problem_from_json(payload["problem"]),
                action=_int(payload["action"]),
                rows=tuple((_int(i), tuple(_int(x) for x in mu)) for i, mu in payload["rows"]),
                excessive=tuple(tuple(_int(x) for x in m) for m in payload["excessive"]),
                reducible=tuple(tuple(_int(x) for x in m) for m in payload["reducible"]),
                basis=tuple(tuple(_int(x) for x in m) for m in payload["basis"]),
                provenance=dict(payload.get("provenance", {})),
                checksum=digest,
                e_rank=_int(payload.get("e_rank", -1)),
                formulation_data=_formulation_from_json(payload.get("formulation")),
                sign=_int(payload.get("sign", 1)),
                elimination=_str(payload.get("elimination", "lu")),
            )
        except (KeyError, TypeError, ValueError, OverflowError, ZeroDivisionError) as exc:
            raise SolverError(f"{where} is malformed ({type(exc).__name__}: {exc})") from None
        problem = structure_problem(tpl)
        if problem:
            raise SolverError(
                f"{where} is malformed: {problem}; rebuild it with 'tropdeg solver build'"
            )
        return tpl


MAX_DEGREE = 16
"""The largest total degree of a generator or a template row that a template may hold."""

MAX_TEMPLATE_ENTRIES = 4_000_000
"""The largest s × (s + |B|) of a template (32 MB of float64 per instance; its LU takes
seconds)."""

MAX_UNKNOWNS = 20
"""The most unknowns γ a template may have."""

MAX_BASIS = 1000
"""The largest |B| (= deg X_[u]) of a template: its eigenproblem is |B| × |B| per instance."""

MAX_EXPANSION = 500_000
"""The most coefficients the substitution (26) may produce: Σ_i C(n + d_i, d_i) over the
generators g_i of degree d_i in n unknowns (12 unknowns and one generator of degree 16 would
ask for 3·10⁸)."""

MAX_TERMS = 200_000
"""The most terms all generators of a template may have together."""


def _declared_structure(p: Problem) -> str:
    """What is wrong with a declared problem's cut, nonzero forms and reads ("" if nothing)."""
    cut, width = p.cut, len(p.variables)
    assert cut is not None
    if p.two_view is not None:
        return "a declared problem has a cut, not a camera"
    if cut.n_coordinates != width or cut.n_rows < p.n_pairs or cut.n_rows >= width:
        return (
            f"the cut gives {cut.n_rows} constraints on {cut.n_coordinates} coordinates for "
            f"dim X_[u] = {p.n_pairs} on {width}"
        )
    if (p.count is None) == p.overdetermined:
        return (
            "an overdetermined cut needs its count of solutions, and only it has one"
            if p.count is None
            else "a square cut's solutions are deg X_[u]; it has no count"
        )
    if p.count is not None and not 1 <= p.count <= p.degree:
        return f"{p.count} solutions of an overdetermined cut, not 1 to deg X_[u] = {p.degree}"

    if p.nonzero is not None and (
        p.nonzero.n_coordinates != width
        or p.nonzero.n_data != cut.n_data
        or p.nonzero.entries != cut.entries
    ):
        return "the nonzero forms do not fit the cut's data and the coordinates"
    if p.reads is not None:
        for _, rows in p.reads.matrices:
            if not rows or any(not 0 <= j < width for r in rows for j in r):
                return "a read matrix names a coordinate that is not there"
        for _, a, b in p.reads.roots:
            if not a or not b or any(len(e) != width or min(e) < 0 for _, e in (*a, *b)):
                return "a read root is not a quotient of polynomials in the coordinates"
    return ""


def structure_problem(tpl: Template) -> str:
    """What is wrong with a template read from a file, or "" (its structure is sound).

    The checksum only shows that the file is the one that was written; anyone can write a
    file with a valid checksum.  Everything the online stage indexes by is checked here:
    the variables and coordinates, the generators (homogeneous, of positive degree at most
    :data:`MAX_DEGREE`, exponent vectors of the right length), the rows (generator indices,
    multipliers), the columns E | R | B (distinct monomials of the right length), the action
    variable, the shape of the leading block, and that γ_a·b is in B or R for every b in B.
    """
    p = tpl.problem
    width, params = len(p.variables), len(p.parameters)
    if p.n_pairs < 1 or p.n_unknowns < 1:
        return f"{p.n_pairs} point pairs for {width} coordinates leave no unknowns"
    try:
        form = tpl.formulation
        n, k = form.n, form.k
    except (ValueError, TypeError):
        return "the formulation is malformed"
    why = form.check(p)
    if why:
        return why
    if width == 0 or len(set(p.variables)) != width:
        return "the variables are empty or repeated"
    if len(p.coordinates) != width:
        return f"{len(p.coordinates)} coordinates for {width} variables"
    declared = p.cut is not None
    rows_max, cols_max = (100, 100) if declared else (3, 3)
    for c in p.coordinates:
        if not (1 <= c.row <= rows_max and 1 <= c.col <= cols_max) or len(c.alpha) != params:
            return f"coordinate x{c.row}{c.col}·λ^{list(c.alpha)} does not fit"
        if min(c.alpha, default=0) < 0:
            return "a coordinate has a negative exponent"
    if len(set(p.coordinates)) != width:
        return "a coordinate is repeated"
    if declared:
        why = _declared_structure(p)
        if why:
            return why
    else:
        plain = {(c.row, c.col) for c in p.coordinates if not any(c.alpha)}
        if len(plain) != 9:
            return "the coordinates are not x11, ..., x33 and their distinct distorted copies"
        cam = p.two_view
        if cam is None:
            return "a problem without a cut needs a camera"
        if p.count is not None:
            return "a two-view problem's solutions are deg X_[u]; it has no count"
        if cam.focal not in ("", "left", "right", "both"):
            return f"unknown focal-length convention {cam.focal!r}"
        if any(not 0 <= i < params for i in (*cam.left_params, *cam.right_params)):
            return "a camera refers to a parameter that is not there"
    if n > MAX_UNKNOWNS:
        return f"{n} unknowns, more than {MAX_UNKNOWNS}"
    if not 1 <= p.degree <= MAX_BASIS:
        return f"degree {p.degree}: a template solves problems of degree 1 to {MAX_BASIS}"
    if not p.generators or any(not g for g in p.generators):
        return "a generator is empty"
    if sum(len(g) for g in p.generators) > MAX_TERMS:
        return f"the generators have more than {MAX_TERMS} terms"
    for g in p.generators:
        degrees = set()
        for _, e in g:
            if len(e) != width or min(e) < 0:
                return "a generator's exponent vector does not fit the variables"
            degrees.add(sum(e))
        if len(degrees) != 1 or not 1 <= degrees.pop() <= MAX_DEGREE:
            return f"a generator is not homogeneous of degree 1 to {MAX_DEGREE}"
    expansion = sum(math.comb(k - 1 + sum(g[0][1]), k - 1) for g in p.generators)
    if expansion > MAX_EXPANSION:
        return (
            f"the substitution (26) would produce {expansion} coefficients, more than "
            f"{MAX_EXPANSION} (too many unknowns for the generators' degrees)"
        )
    if not 0 <= tpl.action < n:
        return f"the action variable {tpl.action} is not one of the {n} unknowns"
    columns = (*tpl.excessive, *tpl.reducible, *tpl.basis)
    if any(len(m) != n or min(m, default=0) < 0 for m in columns):
        return "a column monomial does not fit the unknowns"
    if len(set(columns)) != len(columns):
        return "a column monomial is repeated"
    if tpl.sign not in (1, -1):
        return f"the action's sign is {tpl.sign}, not 1 or -1"
    if tpl.elimination not in ("lu", "colpiv"):
        return f"unknown elimination {tpl.elimination[:40]!r}, not lu or colpiv"
    if not tpl.reducible or not p.n_solutions <= len(tpl.basis) <= MAX_BASIS:
        return (
            f"|B| = {len(tpl.basis)} and |R| = {len(tpl.reducible)} for {p.n_solutions} solutions"
        )
    if not tpl.rows:
        return "the template has no rows"
    degree = [sum(g[0][1]) for g in p.generators]
    for i, mu in tpl.rows:
        if not 0 <= i < len(p.generators):
            return f"a row multiplies generator {i}, which is not there"
        if len(mu) != n or min(mu, default=0) < 0 or sum(mu) + degree[i] > MAX_DEGREE:
            return "a row's multiplier does not fit"
    s, w = tpl.shape
    if s * w > MAX_TEMPLATE_ENTRIES:
        return f"the template is {s}×{w}, more than {MAX_TEMPLATE_ENTRIES} entries"
    if tpl.elimination == "colpiv":
        from tropdeg.solvers.colpiv import eligible

        why = eligible(tpl)
        return f"column pivoting cannot run on it: {why}" if why else ""
    square = tpl.e_rank if tpl.e_rank >= 0 else len(tpl.excessive)
    if tpl.e_rank > len(tpl.excessive) or s - square < len(tpl.reducible):
        return "the leading block has fewer rows than columns"
    if s - square > len(tpl.reducible) and (tpl.e_rank >= 0 or tpl.formulation.kind == "nullspace"):
        return "the leading block is not square"
    allowed = set(tpl.basis) | set(tpl.reducible)
    for b in tpl.basis:
        if tuple(x + tpl.sign * (i == tpl.action) for i, x in enumerate(b)) not in allowed:
            return "γ_a·b is neither in B nor in R for some b in B"
    return ""


MAX_TEMPLATE_BYTES = 64 * 1024 * 1024


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a number of a template")


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise SolverError(f"the template repeats the key {key!r}")
        out[key] = value
    return out


def load_template(path: str | Path) -> Template:
    """Read a template file, refusing one whose checksum does not match.

    One-line :class:`SolverError` for a missing, oversized, non-UTF-8 or malformed file; a
    folder, a device (``/dev/zero``), a FIFO or a socket is refused before it is read, by
    tropdeg's one bounded reader (:func:`tropdeg.jsonio.read_bytes`).
    """
    from tropdeg.jsonio import read_bytes

    p = Path(path)
    if not os.path.lexists(p):
        raise SolverError(
            f"no solver template {str(p)!r}; give a built-in name (tropdeg solver list) or a "
            "file written by 'tropdeg solver build'"
        )
    raw = read_bytes(p, "solver template", SolverError, limit=MAX_TEMPLATE_BYTES)
    try:
        data = json.loads(
            raw.decode("utf-8"), object_pairs_hook=_unique_keys, parse_constant=_no_constant
        )
    except UnicodeDecodeError:
        raise SolverError(f"template {str(p)!r} is not UTF-8 text") from None
    except (ValueError, RecursionError) as exc:
        raise SolverError(f"template {str(p)!r} is not valid JSON ({str(exc)[:200]})") from None
    return Template.from_json(data, where=str(p))
