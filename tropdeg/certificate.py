"""Certificates of a tropical degree: what the engine found, and a check that needs none of it.

A certificate (``tropdeg degree --certificate c.json``, :func:`document`) lists, for each
translate ξ, every term (σ, T, m_σ, |det A_σ[T]|) of

    δ · deg X_[u] = Σ_{(σ, T)} m_σ · |det A_σ[T]|,     A_σ = Φ·(B_σ ⊕ I_r),

(:mod:`tropdeg.intersection`, min convention) together with everything needed to recompute
each term from the file alone: the rows of A (a coordinate x_i and an exponent a ∈ u_i, so
that row (i, a) of Φ(w, s) is w_i + ⟨a, s⟩), and for every cone that occurs its rays, the
lineality space and the lattice basis B_σ of span(σ) ∩ Z^n used for the determinant.

:func:`check` (``tropdeg check c.json``) verifies each term independently of the engine, in
exact arithmetic: B_σ is a lattice basis of span(σ) ∩ Z^n (full rank and saturated, by its
Smith normal form in python-flint); |det A_σ[T]| is the stated determinant; the solution z of
A_σ[T]·z = ξ_T has A_σ·z − ξ > 0 off T, so T is exactly where the minimum 0 is attained; and
w = B_σᵀ·z_w lies in the relative interior of σ, every support hyperplane of σ (computed by
Normaliz) being strictly positive on it.  The terms then sum to the stated raw count, and the
raw count divided by δ to the degree.

What the check cannot see: that no term is missing (that is the engine's completeness, the
argument of :mod:`tropdeg.intersection` and the agreement with Macaulay2 and the Chow
route in the tests), the multiplicities m_σ (gfan's, from the cached fan) and δ
(:mod:`tropdeg.torus`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from tropdeg.errors import CertificateError, ToolError

if TYPE_CHECKING:
    from tropdeg.degree import DegreeResult

FORMAT = "tropdeg-certificate"


def document(result: DegreeResult) -> dict[str, Any]:
    """The certificate of a tropical result: its terms and the data to recompute them."""
    if not result.counts or result.variety is None or result.config is None:
        raise CertificateError(
            f"a {result.method} result has no stable-intersection terms to certify; "
            "use the tropical method"
        )
    fan, cfg = result.variety.fan, result.config
    used = sorted({t.cone for c in result.counts for t in c.terms})
    names = cfg.distorted_names()
    return {
        "format": FORMAT,
        **result.to_json(),
        "convention": "min",
        "formula": (
            "raw_count = sum over terms of multiplicity * |det A[T]|, A = Phi (B + I_r) with "
            "row j = (B column of coordinate j, exponent j); degree = raw_count / delta"
        ),
        "genericity": (
            "every decision of the run was a strict sign of a linear form in xi, so the "
            "count is the one for the generic perturbation xi + (e, e^2, ...) "
            "(tropdeg.intersection)"
        ),
        "configuration": cfg.to_json(),
        "rows": [
            {"name": name, "coordinate": cfg.coordinates[i], "exponent": list(a)}
            for name, i, a in zip(names, cfg.coordinate_index, cfg.exponents, strict=True)
        ],
        "fan": {
            "model": result.variety.model.name,
            "ideal_hash": result.variety.model.ideal_hash(),
            "coordinates": list(cfg.coordinates),
            "lineality": [list(v) for v in fan.lineality],
        },
        "cones": {
            str(k): {
                "rays": [list(fan.rays[i]) for i in fan.maximal_cones[k]],
                "lattice_basis": [list(v) for v in fan.lattice_basis(k)],
                "multiplicity": fan.multiplicities[k],
            }
            for k in used
        },
        "counts": [
            {
                "xi": list(c.xi),
                "engine": c.engine,
                "total": c.total,
                "terms": [
                    {
                        "cone": t.cone,
                        "T": list(t.rows),
                        "multiplicity": t.multiplicity,
                        "det": t.det,
                    }
                    for t in c.terms
                ],
            }
            for c in result.counts
        ],
    }


@dataclass(frozen=True)
class Verified:
    """A certificate that checked: its degree and what was verified."""

    degree: int
    raw: int
    delta: int
    counts: int  # translates
    terms: int  # terms verified, over all translates
    cones: int  # distinct cones whose support hyperplanes were computed


def check(data: Any) -> Verified:
    """Verify every term of a certificate from its own data (module docstring)."""
    import flint

    try:
        return _check(data, flint)
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise CertificateError(f"malformed certificate ({exc.__class__.__name__}: {exc})") from None


def _check(data: Any, flint: Any) -> Verified:
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CertificateError('not a tropdeg certificate (no "format": "tropdeg-certificate")')
    coords = list(data["fan"]["coordinates"])
    column = {name: i for i, name in enumerate(coords)}
    rows = [(column[row["coordinate"]], [int(x) for x in row["exponent"]]) for row in data["rows"]]
    lineality = [[int(x) for x in v] for v in data["fan"]["lineality"]]
    hyperplanes: dict[str, list[list[int]]] = {}
    checked = 0
    for c, count in enumerate(data["counts"]):
        xi = [int(x) for x in count["xi"]]
        if len(xi) != len(rows):
            raise CertificateError(f"count {c}: ξ has {len(xi)} entries for {len(rows)} rows")
        total = 0
        for t, term in enumerate(count["terms"]):
            where = f"count {c}, term {t} (cone {term['cone']}, T = {term['T']})"
            cone = data["cones"][str(term["cone"])]
            if int(term["multiplicity"]) != int(cone["multiplicity"]):
                raise CertificateError(f"{where}: multiplicity differs from its cone's")
            if str(term["cone"]) not in hyperplanes:
                hyperplanes[str(term["cone"])] = _support_hyperplanes(
                    [[int(x) for x in v] for v in cone["rays"]], lineality
                )
                _check_lattice_basis(cone, lineality, flint, where)
            basis = [[int(x) for x in v] for v in cone["lattice_basis"]]
            if len(basis) + len(rows[0][1]) != int(data["dim"]) + 1:
                raise CertificateError(f"{where}: the cone is not of the dimension of trop(X)")
            det, w = _vertex(basis, rows, xi, [int(j) for j in term["T"]], flint, where)
            if det != int(term["det"]):
                raise CertificateError(
                    f"{where}: |det A[T]| is {det}, the certificate says {term['det']}"
                )
            for h in hyperplanes[str(term["cone"])]:
                if sum(hi * wi for hi, wi in zip(h, w, strict=True)) <= 0:
                    raise CertificateError(
                        f"{where}: the point is not in the relative interior of its cone"
                    )
            total += int(term["multiplicity"]) * det
            checked += 1
        if total != int(count["total"]) or total != int(data["raw_count"]):
            raise CertificateError(
                f"count {c}: the terms sum to {total}, the certificate says {count['total']} "
                f"(raw count {data['raw_count']})"
            )
    delta, degree = int(data["delta"]), int(data["degree"])
    if delta <= 0 or int(data["raw_count"]) != delta * degree:
        raise CertificateError(f"raw count {data['raw_count']} is not δ·degree = {delta}·{degree}")
    return Verified(
        degree, int(data["raw_count"]), delta, len(data["counts"]), checked, len(hyperplanes)
    )


def _support_hyperplanes(rays: list[list[int]], lineality: list[list[int]]) -> list[list[int]]:
    """The support hyperplanes of cone(rays) + span(lineality), by Normaliz (exact)."""
    if not rays:
        return []
    try:
        from PyNormaliz import Cone
    except ImportError:
        raise ToolError(
            "checking a certificate needs PyNormaliz; install it with "
            "pip install 'tropdeg[normaliz]'"
        ) from None
    cone = Cone(cone=rays, subspace=lineality) if lineality else Cone(cone=rays)
    return [[int(x) for x in h] for h in cone.SupportHyperplanes()]


def _check_lattice_basis(
    cone: dict[str, Any], lineality: list[list[int]], flint: Any, where: str
) -> None:
    """B is a basis of span(σ) ∩ Z^n: of the rank of σ's generators, spanning them, saturated."""
    basis = [[int(x) for x in v] for v in cone["lattice_basis"]]
    gens = lineality + [[int(x) for x in v] for v in cone["rays"]]
    n = len(basis[0]) if basis else 0
    rank = flint.fmpz_mat(basis).rank() if basis else 0
    gens_rank = flint.fmpz_mat(gens).rank() if gens else 0
    if rank != len(basis) or gens_rank != rank or flint.fmpz_mat(basis + gens).rank() != rank:
        raise CertificateError(f"{where}: the lattice basis does not span its cone")
    snf = flint.fmpz_mat(basis).snf() if basis else None
    if snf is not None and any(snf[i, i] != 1 for i in range(min(rank, n))):
        raise CertificateError(f"{where}: the lattice basis spans a proper sublattice")


def _vertex(
    basis: list[list[int]],
    rows: list[tuple[int, list[int]]],
    xi: list[int],
    ties: list[int],
    flint: Any,
    where: str,
) -> tuple[int, list[Any]]:
    """(|det A[T]|, w) for the vertex z of A·z ≥ ξ with A[T]·z = ξ_T, checking its tie set."""
    width = len(basis) + len(rows[0][1])
    a = [[v[i] for v in basis] + exponent for i, exponent in rows]
    if len(ties) != width or len(set(ties)) != width or not all(0 <= j < len(rows) for j in ties):
        raise CertificateError(f"{where}: T must be {width} distinct rows")
    square = flint.fmpz_mat([a[j] for j in ties])
    det = int(square.det())
    if det == 0:
        raise CertificateError(f"{where}: A[T] is singular")
    z = flint.fmpq_mat(square).solve(flint.fmpq_mat([[xi[j]] for j in ties]))
    zs = [z[p, 0] for p in range(width)]
    for j, row in enumerate(a):
        slack = sum(x * y for x, y in zip(row, zs, strict=True)) - xi[j]
        if (slack != 0) if j in ties else (slack <= 0):
            raise CertificateError(f"{where}: the minimum is not attained exactly on T (row {j})")
    w = [sum(zs[b] * basis[b][i] for b in range(len(basis))) for i in range(len(basis[0]))]
    return abs(det), w
