"""``method="section"``: deg X_[u] by counting the points of one random linear section over F_p.

This is an independent check of the tropical degree (Theorem 3.2, Theorem 4.4), in the spirit
of the proof of Proposition 3.1 and of the minimal problems of Section 2.2: with
k = dim X_[u] = dim X + r, a general linear space of codimension k in P^N meets X_[u] in
deg X_[u] reduced points.  We pull the k linear forms back along the parametrisation (20)

    φ : X × (C*)^r → X_[u],   (x, λ) ↦ (x_i λ^a)_{(i, a) ∈ columns},

and count the solutions (x, λ) of the system, in the polynomial ring over F_p in the model's
coordinates x_0..x_n, the parameters λ_1..λ_r (renamed ``t1..tr``) and one more variable w:

* the generators of the ideal of X (coefficients reduced mod p);
* k random linear forms  Σ_{(i,a)} c_{l,(i,a)} x_i λ^a = 0,  l = 1..k, one coefficient per
  distorted coordinate (column) of P^N;
* one random affine normalisation  Σ_i h_i x_i = 1, which picks one representative of each
  point of P^n (the finitely many solutions avoid the hyperplane h = 0 for a random h);
* the torus condition  w·λ_1⋯λ_r = 1 (Rabinowitsch), so λ ∈ (C*)^r.

The count is dim_{F_p} of the quotient ring, read off the leading terms of a Gröbner basis
computed by Macaulay2's F4 (``groebnerBasis(I, Strategy => "F4")``; the issue measured it 100×
faster than saturating by λ_1⋯λ_r).

**Raw count versus degree.**  The solutions are the preimage φ^{-1}(L ∩ X_[u]).  Over a dense
open U ⊂ X_[u] the map φ is finite étale of degree δ (the generic fibre; see
:func:`tropdeg.models.torus.fibre_degree`), and a general L of codimension k = dim X_[u] meets
X_[u] only inside U (the complement has dimension < k) and transversally.  So the system has
exactly **raw_count = δ · deg X_[u]** solutions, all reduced: the quotient's dimension counts
points, not multiplicities.  :func:`section_count` returns the raw count; the caller divides by
δ (:meth:`SectionResult.degree`, :func:`section_degree_checked`).

**Why x is not put in the torus.**  Points of X_[u] with some x_i = 0 are allowed (only
λ ∈ (C*)^r is part of the parametrisation), and since every solution maps into L ∩ X_[u] ⊂ U,
the count over all x ∈ X (with λ in the torus) is the right one.  Requiring x ∈ (C*)^{n+1}
would be wrong for a model contained in a coordinate hyperplane, and is not needed otherwise:
a general L avoids the boundary of the image anyway.

**Probabilistic.**  The count over F_p equals the count over C for all but finitely many p and
for coefficients outside a proper closed subset.  The default p = 65521 (:data:`DEFAULT_PRIME`,
chosen for the speed of F4, see there) makes a bad draw unlikely but not negligible: it would
lose solutions to the boundary or merge them (a lower count), or leave a positive-dimensional
system (detected).  Trust a count only when independent runs agree:
:func:`section_degree_checked` runs two seeds at two different primes.
The model's ideal must be the (prime) ideal of X — a non-radical ideal would count
multiplicities.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

import sympy

from tropdeg.backends import macaulay2
from tropdeg.errors import ConfigError, MethodError
from tropdeg.models.config import Configuration
from tropdeg.models.model import Model

__all__ = [
    "DEFAULT_PRIME",
    "SECOND_PRIME",
    "SectionResult",
    "section_count",
    "section_degree_checked",
    "section_script",
]

DEFAULT_PRIME = 65521
"""The largest prime below 2^16: the largest characteristic for which Macaulay2 1.21's F4 stays
on its fast path.  ZZ/p and F4 also accept p near 2^31 (2147483629, 2^31 - 1, 4294967291, with
the same Gröbner bases as Buchberger), but already for p = 65537 F4 is > 100× slower: E with
``radial(2, 2)`` takes 3.9 s at p = 65521 and did not finish in 7 minutes at p = 2147483629."""

SECOND_PRIME = 65519
"""The next prime below :data:`DEFAULT_PRIME`; :func:`section_degree_checked` uses both, so a
bad reduction of the model mod one prime cannot be confirmed by the second run."""

_MARKER = "TROPDEG_SECTION"


@dataclass(frozen=True)
class SectionResult:
    """One finite-field count of a random linear section of X_[u].

    ``raw_count`` = δ · deg X_[u]: the number of solutions (x, λ), x ∈ X ⊂ P^n,
    λ ∈ (C*)^r, of k = dim X + r random linear equations pulled back along (20) — *not* the
    degree unless the parametrisation is injective (δ = 1).  ``seconds`` is the wall-clock
    time of the M2 run, ``gb_seconds`` the time M2 spent in the Gröbner basis.  ``script`` is
    the complete M2 input, enough to rerun the count.
    """

    raw_count: int
    prime: int
    seed: int
    linear_forms: int
    seconds: float
    gb_seconds: float
    engine: str
    script: str

    def degree(self, delta: int) -> int:
        """deg X_[u] = raw_count / δ; raises MethodError if δ does not divide the count."""
        if delta < 1:
            raise MethodError(f"the fibre degree δ must be positive, got {delta}")
        if self.raw_count % delta:
            raise MethodError(
                f"section count {self.raw_count} (seed {self.seed}, p = {self.prime}) is not "
                f"divisible by the fibre degree δ = {delta}; the count or δ is wrong"
            )
        return self.raw_count // delta


# --------------------------------------------------------------------------- the M2 script


def _mod_p(c: sympy.Rational, p: int) -> int:
    num, den = int(c.p), int(c.q)
    if den % p == 0:
        raise MethodError(f"the prime {p} divides a denominator of the model; choose another")
    return num * pow(den, -1, p) % p


def _m2_monomial(names: tuple[str, ...], exps: tuple[int, ...]) -> str:
    parts = [n if e == 1 else f"{n}^{e}" for n, e in zip(names, exps, strict=True) if e]
    return "*".join(parts)


def _m2_term(coeff: int, mono: str) -> str:
    if not mono:
        return str(coeff)
    if coeff in (1, -1):
        return mono if coeff == 1 else f"-{mono}"
    return f"{coeff}*{mono}"


def _signed(c: int, p: int) -> int:
    """The representative of c mod p in (-p/2, p/2], for readable model equations."""
    return c - p if c > p // 2 else c


def _model_ideal(model: Model, xs: tuple[str, ...], p: int) -> list[str]:
    """The model's equations mod p, in M2's names ``xs`` (through the M2 serializer)."""
    reduced = []
    for poly in model.sympy_polys():
        terms = {}
        for exps, c in poly.terms():
            cp = _mod_p(sympy.Rational(c), p)
            if cp:
                terms[tuple(int(e) for e in exps)] = _signed(cp, p)
        if not terms:
            raise MethodError(f"an equation of model {model.name!r} vanishes mod {p}")
        reduced.append(terms)
    return macaulay2.polynomials(reduced, xs)


def _check_inputs(model: Model, config: Configuration) -> None:
    if tuple(config.coordinates) != tuple(model.variables):
        raise ConfigError(
            f"the configuration's coordinates ({', '.join(config.coordinates[:3])}, ...) are not "
            f"the variables of model {model.name!r} ({', '.join(model.variables[:3])}, ...)"
        )


def _projective_dim(model: Model, p: int, timeout: float | None) -> int:
    """dim X, from the model if recorded, else computed by M2 over F_p."""
    if model.dim is not None:
        return model.dim
    xs = tuple(f"x{i}" for i in range(len(model.variables)))
    gens = _model_ideal(model, xs, p) or ["0_R"]
    script = (
        f"R = ZZ/{int(p)}[{', '.join(macaulay2.ring_names(xs))}];\n"
        f"IX = ideal({', '.join(gens)});\n"
        f'print("{_MARKER} dim=" | toString(dim IX - 1));\n'
    )
    run = macaulay2.run_script(script, timeout, name="dimension")
    return int(macaulay2.parse_marked(run, _MARKER)["dim"])


def section_script(
    model: Model, config: Configuration, k: int, *, seed: int = 0, prime: int = DEFAULT_PRIME
) -> str:
    """The M2 script that counts the solutions for ``k`` linear forms drawn with ``seed``.

    Coefficients are drawn in Python (``random.Random(seed)``, uniform in 1..p-1), so the
    script text alone determines the system.  Variables are renamed ``x0..xn``, ``t1..tr``,
    ``w``.  The script prints ``TROPDEG_SECTION dim=<Krull dim> count=<degree> ...``.
    """
    _check_inputs(model, config)
    rng = random.Random(seed)
    p = prime
    n1, r = config.n_coordinates, config.r
    xs = tuple(f"x{i}" for i in range(n1))
    ts = tuple(f"t{j + 1}" for j in range(r))
    variables = list(macaulay2.ring_names([*xs, *ts, *(["w"] if r else [])]))

    def coeff() -> int:
        return rng.randrange(1, p)

    columns = [
        _m2_monomial(xs + ts, tuple(1 if m == i else 0 for m in range(n1)) + a)
        for i, a in config.columns
    ]
    forms = [" + ".join(_m2_term(coeff(), m) for m in columns) for _ in range(k)]
    normalisation = " + ".join(_m2_term(coeff(), x) for x in xs) + " - 1"
    # No user string reaches the script: the model is named by its ideal's hash, and the
    # comments with the user's coordinate and parameter names go through macaulay2.comment.
    renaming = ", ".join(f"{v}={x}" for v, x in zip(model.variables, xs, strict=True))
    if r:
        renaming += "; " + ", ".join(f"{v}={t}" for v, t in zip(config.parameters, ts, strict=True))
    lines = [
        macaulay2.comment(
            f"tropdeg section count: ideal sha256 {model.ideal_hash()[:16]}, r = {r}, "
            f"N = {config.N}, k = {k} linear forms, seed {seed}, p = {p}"
        ),
        macaulay2.comment("columns: " + ", ".join(config.distorted_names())),
        macaulay2.comment(f"renaming: {renaming}"),
        f"kk = ZZ/{int(p)};",
        f"R = kk[{', '.join(variables)}, MonomialOrder => GRevLex];",
    ]
    gens = _model_ideal(model, xs, p)
    lines.append(f"IX = ideal({', '.join(gens)});" if gens else "IX = ideal(0_R);")
    lines.append("-- k random linear forms in the distorted coordinates x_i t^a")
    lines.append("L = ideal(\n  " + ",\n  ".join(forms) + ");" if forms else "L = ideal(0_R);")
    lines.append("-- random affine chart of P^n and the torus condition (Rabinowitsch)")
    lines.append(f"H = ideal({normalisation});")
    lines.append(f"T = ideal(w*{'*'.join(ts)} - 1);" if r else "T = ideal(0_R);")
    lines += [
        "I = IX + L + H + T;",
        'tg = elapsedTiming(G = groebnerBasis(I, Strategy => "F4"));',
        "M = monomialIdeal leadTerm G;",
        "d = dim M;",
        "c = if d <= 0 then degree M else -1;",
        f'print("{_MARKER} dim=" | toString d | " count=" | toString c | " gbsize=" | '
        'toString numColumns G | " gbseconds=" | toString(tg#0));',
    ]
    return "\n".join(lines) + "\n"


def section_count(
    model: Model,
    config: Configuration,
    *,
    seed: int = 0,
    prime: int | None = None,
    timeout: float | None = None,
) -> SectionResult:
    """The raw count δ · deg X_[u] of one random linear section, over F_p (see module doc).

    ``prime`` defaults to :data:`DEFAULT_PRIME`; ``timeout`` (seconds) bounds each M2 run.
    Raises :class:`MethodError` if the system is not zero-dimensional or has no solutions
    (a bad draw, or dim X_[u] < dim X + r), and :class:`ToolError` if M2 is missing or fails.
    """
    p = DEFAULT_PRIME if prime is None else int(prime)
    if p < 2 or not sympy.isprime(p):
        raise MethodError(f"the characteristic must be a prime, got {prime}")
    _check_inputs(model, config)
    k = _projective_dim(model, p, timeout) + config.r
    script = section_script(model, config, k, seed=seed, prime=p)
    run = macaulay2.run_script(script, timeout, name=f"section-seed{int(seed)}")
    fields = macaulay2.parse_marked(run, _MARKER)
    dim, count = int(fields["dim"]), int(fields["count"])
    where = f"model {model.name!r}, seed {seed}, p = {p}"
    if dim > 0:
        raise MethodError(
            f"the linear section is {dim}-dimensional ({where}); the draw is degenerate or "
            f"dim X_[u] > dim X + r"
        )
    if count <= 0:
        raise MethodError(
            f"the linear section is empty ({where}); the draw is degenerate or "
            f"dim X_[u] < dim X + {config.r}"
        )
    return SectionResult(
        raw_count=count,
        prime=p,
        seed=seed,
        linear_forms=k,
        seconds=run.seconds,
        gb_seconds=float(fields["gbseconds"]),
        engine=macaulay2.engine_name(),
        script=script,
    )


def section_degree_checked(
    model: Model,
    config: Configuration,
    delta: int,
    seeds: tuple[int, ...] = (0, 1),
    *,
    primes: tuple[int, ...] = (DEFAULT_PRIME, SECOND_PRIME),
    timeout: float | None = None,
) -> int:
    """deg X_[u] = raw count / δ, trusted only if the counts for all ``seeds`` agree.

    ``delta`` is the degree of the generic fibre of (20) (:func:`tropdeg.models.torus.fibre_degree`;
    δ = 1 whenever every distorted coordinate keeps its undistorted monomial, 0 ∈ u_i, as in
    all radial configurations).  Run j uses ``seeds[j]`` and ``primes[j % len(primes)]``.
    Raises :class:`MethodError` if two runs give different raw counts or δ does not divide
    the common count.  Runs one after the other (each run gets ``timeout``).
    """
    if len(seeds) < 2 or len(set(seeds)) != len(seeds):
        raise MethodError(f"give at least two distinct seeds, got {seeds}")
    if not primes:
        raise MethodError("give at least one prime")
    results = [
        section_count(model, config, seed=s, prime=primes[j % len(primes)], timeout=timeout)
        for j, s in enumerate(seeds)
    ]
    counts = {(res.seed, res.prime): res.raw_count for res in results}
    if len(set(counts.values())) != 1:
        shown = ", ".join(f"seed {s} mod {p}: {c}" for (s, p), c in counts.items())
        raise MethodError(
            f"section counts of model {model.name!r} disagree ({shown}); rerun with other seeds"
        )
    return results[0].degree(delta)
