"""Runner for polymake (Gawrilow–Joswig) and its bundled a-tint (Hampe) intersection theory.

Every call has one shape: the caller serializes its input into a self-contained polymake/perl
script that prints its answer on a *marked* line (``<MARKER> key=value key=value ...``);
:func:`run_script` writes it to a temporary file, runs ``polymake --script FILE`` and
:func:`parse_marked` reads the line back.  The binary is located once (:func:`find_polymake`):
the environment variable ``TROPDEG_POLYMAKE`` first, then ``polymake`` on ``PATH``.

Failures raise :class:`~tropdeg.errors.ToolError` with a one-line message: a missing binary
names the install route, a failed script shows the command and polymake's first ``ERROR:``
line (polymake exits with code 1 on ``die``, syntax errors and failed rules), a timeout names
the limit.  On a timeout or a KeyboardInterrupt the whole process group of polymake is killed
before the error propagates.

Notes on polymake 4.6 (Debian bookworm): a script must start with
``use application "tropical";`` or the template syntax ``Cycle<Min>`` does not parse; the
first use of a template instance compiles a C++ wrapper into ``~/.polymake`` (or
``$POLYMAKE_USER_DIR``), which needs a C++ compiler and takes a few seconds once.

**Coordinates in a-tint** (``apps/tropical/rules/cycle.rules``): a :class:`Cycle` is a
weighted polyhedral complex in the tropical projective torus R^n / R·1, written in
homogeneous coordinates with an extra *leading* coordinate: a row ``(1, x)`` of
``PROJECTIVE_VERTICES`` is a point x, a row ``(0, v)`` a ray direction v, and rows of
``LINEALITY_SPACE`` start with 0.  Vectors are taken modulo the all-ones vector (a-tint
normalises x_0 to 0), and the lattice is Z^n / Z·1.  A fan is the complex with the single
vertex ``(1, 0, ..., 0)`` in every maximal cell.

The degree of a cycle is the total weight of its intersection product with the uniform
tropical linear space of complementary dimension in the same convention
(``intersection.rules``, ``degree``); for ``Min`` that is the standard linear space whose
minimum is attained at least codim + 1 times, the space used by :mod:`tropdeg.engine.problem`.
a-tint's ``DEGREE`` computes it as a power of the divisor of min/max(x_0, ..., x_{n-1}) − x_0;
:func:`cycle_degree` by default forms the intersection product ``intersect(C, L)`` instead
(its cost grows with the number of cones of L, binomial(n, dim C)).  polymake 4.6's a-tint
has no pushforward
along a linear map, so callers build image fans themselves.

Serialisation (the policy of :mod:`tropdeg.backends`): the script is built only from integers,
each checked to be an ``int`` (rays, lineality, cells, weights), and from two keywords checked
against fixed lists (``min``/``max``, ``intersect``/``divisor``); the script's file name is
tropdeg's own.  No string from a user reaches polymake.
"""

from __future__ import annotations

from collections.abc import Sequence

from tropdeg import lattice
from tropdeg.backends import process
from tropdeg.errors import FanError, ToolError

__all__ = [
    "INSTALL_HINT",
    "PolymakeRun",
    "clear_cache",
    "cycle_degree",
    "cycle_script",
    "find_polymake",
    "parse_marked",
    "run_script",
    "version",
]

INSTALL_HINT = (
    "install it with 'apt-get install polymake' (Debian/Ubuntu; see polymake.org for other "
    "systems), or set TROPDEG_POLYMAKE to the polymake binary"
)

MARKER = "TROPDEG_ATINT"
METHODS = ("intersect", "divisor")

_TOOL = process.Tool("polymake", "TROPDEG_POLYMAKE", "polymake", INSTALL_HINT)
_version: str | None = None


def find_polymake(refresh: bool = False) -> str:
    """Path of the ``polymake`` binary (cached); raises :class:`ToolError` with the hint."""
    return _TOOL.path(refresh)


def clear_cache() -> None:
    """Forget the located binary and its version (after changing TROPDEG_POLYMAKE or PATH)."""
    global _version
    _TOOL.clear()
    _version = None


PolymakeRun = process.Completed
"""One polymake run: command, script, stdout, stderr and wall-clock seconds."""


def run_script(script: str, timeout: float | None = None, name: str = "tropdeg") -> PolymakeRun:
    """Run ``polymake --script FILE`` on ``script`` (written to a temporary file).

    Raises a one-line :class:`ToolError` on a nonzero exit (with the command and polymake's
    first error line) or after ``timeout`` seconds.  A KeyboardInterrupt kills polymake and
    propagates.
    """
    return process.run_script(
        _TOOL,
        script,
        name=name,
        suffix=".pl",
        timeout=timeout,
        error_line=process.first_line_with("ERROR:"),
    )


def parse_marked(run: PolymakeRun, marker: str = MARKER) -> dict[str, str]:
    """The ``key=value`` fields of the last stdout line that starts with ``marker``."""
    return process.parse_marked(run.stdout, marker, run.command_line)


def version() -> str:
    """polymake's version string, e.g. ``4.6`` (cached)."""
    global _version
    if _version is None:
        run = run_script(f'print "{MARKER} v=", $Polymake::Version, "\\n";\n', timeout=60)
        _version = parse_marked(run)["v"]
    return _version


# --------------------------------------------------------------------------- a-tint cycles


def _int_rows(rows: Sequence[Sequence[int]], n: int, what: str) -> list[list[int]]:
    out = []
    for v in rows:
        if len(v) != n or not all(isinstance(x, int) and not isinstance(x, bool) for x in v):
            raise FanError(f"{what} {tuple(v)} is not an integer vector of length {n}")
        out.append([int(x) for x in v])
    return out


def _modulo_ones(v: Sequence[int]) -> list[int]:
    """The representative of v modulo R·1 with x_0 = 0 (a-tint's normalisation)."""
    return [x - v[0] for x in v]


def _perl_matrix(rows: Sequence[Sequence[int]]) -> str:
    return "[" + ",".join("[" + ",".join(str(x) for x in r) + "]" for r in rows) + "]"


def cycle_script(
    rays: Sequence[Sequence[int]],
    maximal_cones: Sequence[Sequence[int]],
    weights: Sequence[int],
    lineality: Sequence[Sequence[int]],
    convention: str = "min",
    method: str = "intersect",
) -> str:
    """The a-tint script that builds the weighted fan as a ``Cycle`` and prints its degree.

    Input is a fan in homogeneous coordinates on R^n: integer rays, maximal cones as lists of
    ray indices, one weight per maximal cone, and a lineality basis whose span contains the
    all-ones vector (checked).  The script uses the single vertex ``(1, 0, ..., 0)`` and the
    rays ``(0, ρ − ρ_0·1)``, the lineality space modulo 1 with a leading 0, and the cells
    ``{vertex} ∪ cone``.  It prints ``TROPDEG_ATINT degree=... dim=... balanced=0|1``.

    ``method`` chooses how a-tint computes the degree (see :func:`cycle_degree`).
    """
    if convention not in ("min", "max"):
        raise FanError(f"unknown convention {convention!r}; use 'min' or 'max'")
    if method not in METHODS:
        raise FanError(f"unknown a-tint degree method {method!r}; use one of {', '.join(METHODS)}")
    if len(weights) != len(maximal_cones):
        raise FanError(f"{len(maximal_cones)} maximal cones but {len(weights)} weights")
    if not lineality:
        raise FanError("the lineality space must contain the all-ones vector; it is empty")
    n = len(lineality[0])
    lin = _int_rows(lineality, n, "lineality vector")
    ray_rows = _int_rows(rays, n, "ray")
    if lattice.rank([*lin, [1] * n], n) != lattice.rank(lin, n):
        raise FanError("the lineality space does not contain the all-ones vector (1, ..., 1)")
    # A basis of the lineality space modulo R·1, normalised to x_0 = 0.
    lin_mod: list[list[int]] = []
    for v in lin:
        w = _modulo_ones(v)
        if lattice.rank([*lin_mod, w], n) > len(lin_mod):
            lin_mod.append(w)
    vertices = [[1] + [0] * n] + [[0, *_modulo_ones(r)] for r in ray_rows]
    cells = []
    for cone in maximal_cones:
        if any(not isinstance(i, int) or not 0 <= i < len(ray_rows) for i in cone):
            raise FanError(f"maximal cone {tuple(cone)} refers to a ray that does not exist")
        cells.append([0, *sorted(i + 1 for i in cone)])
    for m in weights:
        if not isinstance(m, int) or isinstance(m, bool):
            raise FanError(f"weight {m!r} is not an integer")
    addition = "Min" if convention == "min" else "Max"
    lines = [
        'use application "tropical";',
        f"my $c = new Cycle<{addition}>(",
        f"  PROJECTIVE_VERTICES => {_perl_matrix(vertices)},",
        f"  MAXIMAL_POLYTOPES => {_perl_matrix(cells)},",
        f"  WEIGHTS => [{','.join(str(int(m)) for m in weights)}],",
    ]
    if lin_mod:
        lines.append(f"  LINEALITY_SPACE => {_perl_matrix([[0, *v] for v in lin_mod])},")
    else:
        lines.append(f"  LINEALITY_SPACE => new Matrix<Rational>(0, {n + 1}),")
    lines += [
        ");",
        "my $dim = $c->PROJECTIVE_DIM;",
        "my $balanced = $c->IS_BALANCED ? 1 : 0;",
    ]
    if method == "divisor":
        lines.append("my $degree = $c->DEGREE;")
    else:
        lines += [
            "my $degree = $c->WEIGHTS * ones_vector<Integer>($c->WEIGHTS->dim());",
            "if ($dim > 0) {",
            f"  my $p = intersect($c, uniform_linear_space<{addition}>({n - 1}, {n - 1} - $dim));",
            "  $degree = $p->WEIGHTS * ones_vector<Integer>($p->WEIGHTS->dim());",
            "}",
        ]
    lines += [
        f'print "{MARKER} degree=$degree dim=$dim balanced=$balanced\\n";',
        "",
    ]
    return "\n".join(lines)


def cycle_degree(
    rays: Sequence[Sequence[int]],
    maximal_cones: Sequence[Sequence[int]],
    weights: Sequence[int],
    lineality: Sequence[Sequence[int]],
    convention: str = "min",
    method: str = "intersect",
    timeout: float | None = 300,
) -> int:
    """a-tint's degree of a weighted fan given in homogeneous tropical coordinates.

    The degree is the intersection number with a generic uniform tropical linear space of
    complementary dimension in the same convention.  ``method="intersect"`` takes the total
    weight of ``intersect(C, uniform_linear_space(n-1, n-1-dim C))``, a single intersection
    product; ``method="divisor"`` reads ``C->DEGREE``, which a-tint computes as dim C nested
    divisors of a rational function.  Neither is always faster: for 8-dimensional fans with 15
    maximal cones, "intersect" took 3 s and "divisor" 22 s in TP^11, but 55 s and 46 s in
    TP^14 (where L has 5005 maximal cones).  The fan must be a proper weighted fan
    (cones meeting in common faces, see :func:`cycle_script` for the coordinates) and
    balanced: a-tint checks ``IS_BALANCED`` and an unbalanced fan raises :class:`FanError`,
    since its degree would be meaningless.
    """
    script = cycle_script(rays, maximal_cones, weights, lineality, convention, method)
    fields = parse_marked(run_script(script, timeout=timeout, name="cycle_degree"))
    if fields.get("balanced") != "1":
        raise FanError("a-tint reports that the weighted fan is not balanced")
    try:
        return int(fields["degree"])
    except (KeyError, ValueError):
        raise ToolError(f"a-tint printed no integer degree: {fields}") from None
