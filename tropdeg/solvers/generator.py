"""The offline stage: the search for an elimination template of X_[u] ∩ L (Section 5.1,
issue 20).

:func:`build_template` takes the :class:`~tropdeg.solvers.problem.Problem` of a model and a
configuration (:func:`tropdeg.solvers.from_model.problem_from_model`) and tries the
paper's construction (:mod:`tropdeg.solvers.standard`), the eliminations of the duplicated
coordinates (:mod:`tropdeg.solvers.formulation`) and solving sets of eq. (26), each built
over Z/p (:mod:`tropdeg.solvers.modp`, :mod:`tropdeg.solvers.macaulay`), keeps those that
find the truth on scenes drawn from the geometry (:mod:`tropdeg.solvers.checks`) and
returns the cheapest online, a :class:`~tropdeg.solvers.template.Template` with its
provenance (model, u, p, seed, what was tried, the accuracy on scenes) and a checksum.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tropdeg.errors import SolverError
from tropdeg.solvers.modp import PRIME, minimal_system, standard_monomials
from tropdeg.solvers.problem import Problem
from tropdeg.solvers.standard import GENERATOR_VERSION, build_standard

__all__ = [
    "FORMULATIONS",
    "GENERATOR_VERSION",
    "PRIME",
    "build_template",
]

Mono = tuple[int, ...]


def scene_accuracy(tpl: Any, sc: Any, method: str | None = None) -> dict[str, float]:
    """How a template does on scenes drawn from the geometry (``sc``, from
    :func:`tropdeg.solvers.scenes.two_view`): the fraction whose truth is found within a
    relative 1e-6 after the default refinement (``found``), the same without it
    (``raw_found``), the raw solver's median log10 error (``raw_median``: the largest of
    the medians of f, each λ and X, :func:`~tropdeg.solvers.scenes.truth_errors`), and the
    fraction of scenes whose number of real solutions has the wrong parity
    (``wrong_parity``).  ``method``: the online elimination (:class:`~tropdeg.solvers.
    solver.Solver`'s; None, the template's own).

    The data of a scene are real, so the non-real points of X_[u] ∩ L come in conjugate
    pairs and the number of real ones has the parity of deg X_[u]: a count of the other
    parity is a real solution lost (or a spurious one kept by a redundant solving set).
    An elimination template of 8pt F+λ (28×39) found the truth on 99.8% of scenes and
    still lost real solutions on 5.8% of them (msolve's exact counts: 377 of 400 agreed),
    3.7% with the wrong parity; so the truth alone is no measure of a template.
    """
    if tpl.problem.cut is not None:
        from tropdeg.solvers import declared

        return declared.scene_accuracy(tpl, sc, method)
    from tropdeg.solvers.scenes import truth_error_parts, truth_errors
    from tropdeg.solvers.solver import Solver

    solver = Solver(tpl, method=method)
    with np.errstate(all="ignore"):
        out = solver.solve_batch(sc.pairs, residuals=False)
        refined = truth_errors(tpl.problem, sc, out)
        n_real = out.real.sum(axis=1)
        wrong = (n_real % 2 != tpl.problem.n_solutions % 2) & ~out.failed
        raw = truth_error_parts(
            tpl.problem, sc, solver.solve_batch(sc.pairs, residuals=False, refine=0)
        )
    medians = [
        float(np.median(np.log10(np.maximum(v, 1e-17)))) for k, v in raw.items() if k != "error"
    ]
    return {
        "found": float(np.mean(refined < 1e-6)),
        "raw_found": float(np.mean(raw["error"] < 1e-6)),
        "raw_median": max(medians),
        "wrong_parity": float(np.mean(wrong)),
    }


def _solving_set_templates(
    problem: Problem,
    formulation: Any,
    system: Sequence[tuple[int, dict[Mono, int]]],
    action: Any,
    p: int,
    max_degree: int,
    budget: float,
    say: Callable[[str], None],
    accuracy: Callable[[dict[str, Any]], dict[str, float]] | None = None,
    accept: Callable[[dict[str, float]], bool] | None = None,
) -> list[dict[str, Any]]:
    """Templates with a solving set (:mod:`tropdeg.solvers.macaulay`) for one action.

    The Macaulay matrix is expanded degree by degree until a valid solving set appears.
    Rows are then removed greedily, with the largest solving set and with one shrunk
    towards deg X_[u]; of each sequence of removals, the template kept is the smallest
    whose ``accuracy`` (on scenes drawn from the geometry, :func:`scene_accuracy`) is
    still acceptable, found by bisection (accuracy falls as rows go: the extra rows of a
    *tall* template, eliminated by least squares, condition the elimination).  Without
    ``accuracy`` the minimal template of each sequence.
    """
    from tropdeg.solvers import macaulay as mc

    polys = [q for _, q in system]
    gens = [g for g, _ in system]
    n = formulation.n
    name = action.name(formulation.unknowns)
    start = min(max(sum(e) for e in q) for q in polys)
    for d in range(start, max_degree + 1):
        mac = mc.expand(polys, n, d, p)
        if mac.matrix.size > 4e7:
            say(f"    action {name}: the expansion to degree {d} is too large; stopped")
            return []
        if mc.solving_set(mac, np.ones(len(mac.rows), dtype=bool), action, n) is None:
            continue
        deadline = time.monotonic() + budget
        out: list[dict[str, Any]] = []
        small = mc.shrink_basis(mac, action, n, problem.n_solutions, deadline)
        for within in (None, small):
            states = mc.removal_sequence(mac, action, n, problem.n_solutions, deadline, within)
            if not states:
                continue

            make = functools.partial(
                _result, mac, action, formulation, gens, problem.n_solutions, d, within, deadline
            )
            res = make(states[-1], tall=False)
            if accuracy is not None and accept is not None and res is not None:
                res = _most_reduced(states, make, accuracy, accept, res)
            if res is not None and all(res["shape"] != o["shape"] for o in out):
                out.append(res)
        return out
    say(f"    action {name}: no valid solving set up to degree {max_degree}")
    return []


def _result(
    mac: Any,
    action: Any,
    formulation: Any,
    gens: Sequence[int],
    roots: int,
    degree: int,
    within: Any,
    deadline: float,
    keep: np.ndarray,
    tall: bool,
) -> dict[str, Any] | None:
    """The generator's record of the template on the rows ``keep`` of ``mac``."""
    from tropdeg.solvers import macaulay as mc

    shape = mc.finalize(mac, keep, action, formulation.n, roots, within, tall=tall)
    if shape is None:
        return None
    return {
        "shape": shape,
        "action": action.var,
        "sign": action.sign,
        "formulation": formulation,
        "degree": degree,
        "rows": [(gens[mac.rows[r][0]], mac.rows[r][1]) for r in shape.rows],
        "excessive": list(shape.excessive),
        "reducible": list(shape.reducible),
        "basis": list(shape.basis),
        "e_rank": -1,
        "expanded_shape": list(mac.matrix.shape),
        "complete": time.monotonic() <= deadline,
    }


def _most_reduced(
    states: Sequence[np.ndarray],
    make: Callable[[np.ndarray, bool], Any],
    accuracy: Callable[[dict[str, Any]], dict[str, float]],
    accept: Callable[[dict[str, float]], bool],
    minimal: dict[str, Any],
) -> dict[str, Any]:
    """The template of the latest removal state that is still accurate enough (bisection
    over ``states``, all rows first); the minimal square template if it already is, the
    all-rows one if none is."""

    def ok(res: Any) -> bool:
        if res is None:
            return False
        res["accuracy"] = accuracy(res)
        return accept(res["accuracy"])

    if ok(minimal):
        return minimal
    lo, hi = 0, len(states) - 1  # states[lo] accurate (checked below), states[hi] not
    first = make(states[0], True)
    if not ok(first):
        return first if first is not None else minimal
    best = first
    while hi - lo > 1:
        mid = (lo + hi) // 2
        res = make(states[mid], True)
        if ok(res):
            lo, best = mid, res
        else:
            hi = mid
    # between the last accurate state and the next, one row at a time (the states remove
    # rows in blocks): the rows that the next state drops, in the removal order
    keep = states[lo].copy()
    for r in np.flatnonzero(states[lo] & ~states[hi]):
        trial = keep.copy()
        trial[r] = False
        res = make(trial, True)
        if res is not None and ok(res):
            keep, best = trial, res
    return best


FORMULATIONS = ("auto", "nullspace", "elimination")
"""The choices of ``tropdeg solver build --formulation``."""


def _formulations(problem: Problem, choice: Any, p: int, limit: int) -> list[Any]:
    """The formulations to try: eq. (26), and the ``limit`` most promising eliminations
    (fewest unknowns, then the lowest degrees of the equations in t; one of each set of
    equal degree profiles, which symmetric choices share)."""
    from tropdeg.solvers import formulation as fm

    if isinstance(choice, fm.Formulation):
        return [choice]
    if isinstance(choice, dict):  # {"unknowns": [...], "chart": "x33"}, as a spec records it
        return [fm.find(problem, choice["unknowns"], choice["chart"])]
    if choice not in FORMULATIONS:
        raise SolverError(
            f"unknown formulation {choice!r}; choose one of {', '.join(FORMULATIONS)}"
        )
    out = [] if choice == "elimination" or problem.overdetermined else [fm.nullspace(problem)]
    if choice == "nullspace" or not problem.parameters:
        return out
    found = fm.candidates(problem)
    profiles: dict[Any, Any] = {}
    for f in found:
        if f.n > found[0].n or (f.n >= problem.n_unknowns and not problem.overdetermined):
            break
        system = fm.system_mod_p(problem, f, p, np.random.default_rng(1))
        key = tuple(sorted((max(sum(e) for e in q), len(q)) for _, q in system))
        profiles.setdefault(key, f)
    ranked = sorted(profiles.items(), key=lambda kv: (sorted(d for d, _ in kv[0]), kv[0]))
    return out + [f for _, f in ranked[:limit]]


def build_template(
    problem: Problem,
    p: int = PRIME,
    seed: int = 0,
    actions: Sequence[int | str] | None = None,
    max_degree: int = 8,
    budget: float = 120.0,
    log: Callable[[str], None] | None = None,
    min_stability: float = -5.0,
    prereduce: bool = True,
    formulation: Any = "auto",
    basis: str = "solving-set",
    limit: int = 3,
    min_found: float = 0.997,
    max_raw_median: float = -9.0,
    max_wrong_parity: float = 0.002,
    scenes: int = 1000,
    equations: str = "all",
    time_limit: float | None = None,
    elimination: str = "lu",
    extra_rows: int | None = None,
    scene_spec: Any = None,
) -> Any:
    """Generate an elimination template of ``problem``; see the module doc.

    A declared problem (a problem file: ``problem.cut``) draws its scenes by its file's
    ``scene_spec`` (:class:`~tropdeg.solvers.problem_file.SceneSpec`, required for it;
    :func:`tropdeg.solvers.declared.draw_scenes`), a two-view one from its camera.

    ``formulation`` (:mod:`tropdeg.solvers.formulation`): ``"nullspace"`` (eq. (26)),
    ``"elimination"`` (the ``limit`` most promising), ``"auto"`` (both), or one
    :class:`~tropdeg.solvers.formulation.Formulation`.  ``basis``: ``"solving-set"``
    (every action t_l and 1/t_l, solving sets that may be redundant,
    :mod:`tropdeg.solvers.macaulay`) or ``"standard"`` (the quotient basis of the
    paper's Section 5.1, action γ_a; eq. (26) only).  ``elimination``: ``"lu"``, or
    ``"colpiv"`` for the standard basis (every row of the expansion degree, the basis
    chosen online by column pivoting, :mod:`tropdeg.solvers.colpiv`); ``extra_rows``: with
    ``"colpiv"``, only a basis of their row space and that many rows more
    (:func:`~tropdeg.solvers.standard.build_standard`).

    Every formulation's quotient basis over Z/p must have |B| = ``problem.degree``
    (tropdeg's degree) — a finding, never a thing to tune; a formulation that was forced
    and disagrees is a :class:`SolverError`, one tried by ``"auto"`` is reported and
    skipped.  A template is kept only if it is stable: its 90th percentile log10 residual
    before refinement on random instances is below ``min_stability``, and on scenes drawn
    from the geometry (:func:`scene_accuracy`) it finds the truth in at least
    ``min_found`` of them (``scenes`` scenes) and the median log10 error of the raw solver
    is at most ``max_raw_median``, and at most ``max_wrong_parity`` of them have a number of
    real solutions of the wrong parity (a real solution lost).  Of those the one of least
    estimated cost online (:func:`tropdeg.solvers.macaulay.cost`) is returned (of equal
    cost, the one that finds the truth on most scenes, then the most accurate raw); the
    provenance lists every template tried, with its size, stability and time.
    """
    from tropdeg.solvers.scenes import two_view

    say = log or (lambda _msg: None)
    t0 = time.monotonic()
    if basis not in ("solving-set", "standard"):
        raise SolverError(f"unknown basis {basis!r}; choose solving-set or standard")
    if elimination not in ("lu", "colpiv"):
        raise SolverError(f"unknown elimination {elimination!r}; choose lu or colpiv")
    if elimination == "colpiv" and basis != "standard":
        raise SolverError("column pivoting is built for the standard basis only")
    if basis == "standard":
        if formulation not in ("auto", "nullspace"):
            raise SolverError("the standard basis is built for the nullspace formulation only")
        if actions is not None and not all(isinstance(a, int) for a in actions):
            raise SolverError("the standard basis takes action variables by their index")
        indices = None if actions is None else [int(a) for a in actions]
        tpl = build_standard(
            problem, p, seed, indices, max_degree, budget, say, min_stability, prereduce, t0,
            elimination, extra_rows,
        )  # fmt: skip
        saturated = _saturated(problem, p, seed, say)
        if saturated is None:
            return tpl
        from dataclasses import replace

        provenance = {**tpl.provenance, "saturated_count": saturated}
        return replace(tpl, provenance=provenance, checksum="").sealed()
    if problem.overdetermined:
        if basis == "standard" or formulation == "nullspace":
            raise SolverError(
                f"{problem.name}: its cut is overdetermined ({problem.n_rows} constraints for "
                f"dim X_[u] = {problem.n_pairs}); the nullspace formulation and the standard "
                "basis need a square one: use --formulation elimination"
            )
        problem = _with_count(problem, p, seed, say)
    drawn: Any
    if problem.cut is not None:
        from tropdeg.solvers.declared import draw_scenes

        if scene_spec is None:
            raise SolverError(
                f'{problem.name}: a declared problem needs "scenes" in its problem file, to '
                "keep only templates that find the truth on scenes drawn from the geometry"
            )
        drawn = draw_scenes(problem, scene_spec, scenes, seed + 2)
    else:
        drawn = two_view(problem, scenes, seed + 2)
    search = _Search(
        problem, p, seed, max_degree, budget, say, min_stability, prereduce,
        drawn, min_found, max_raw_median, max_wrong_parity,
        math.inf if time_limit is None else t0 + time_limit,
    )  # fmt: skip
    if formulation in ("auto", "nullspace") and not problem.overdetermined:
        search.standard()  # the paper's construction first: quick, and one to fall back on
    forms = _formulations(problem, formulation, p, limit)
    for form in forms:
        search.formulation(
            form, actions, equations, forced=formulation != "auto" and len(forms) == 1
        )
    if not search.candidates:
        lost = sum(1 for t in search.tried if t.get("lost_real_only"))
        hint = (
            f" ({lost} found the truth but lost other real solutions on more than "
            f"{max_wrong_parity:.1%} of scenes; a solver for RANSAC may keep them: "
            "--truth-only, max_wrong_parity=1)"
            if lost
            else ""
        )
        raise SolverError(f"{problem.name}: no template is numerically stable{hint}")
    # the least cost; of equal cost, the one that finds the truth most often, then the
    # most accurate before refinement
    _, _, entry, make = min(
        search.candidates, key=lambda c: (c[0], c[1], -c[2]["found"], c[2]["raw_median"])
    )
    provenance = {
        "generator_version": GENERATOR_VERSION,
        "prime": p,
        "seed": seed,
        "model": problem.model,
        "config": problem.config,
        "degree_tropdeg": problem.degree,
        **({"count_mod_p": problem.count} if problem.overdetermined else {}),
        "formulation": entry["formulation"],
        "action": entry["action"],
        "min_stability": min_stability,
        "min_found": min_found,
        "max_raw_median": max_raw_median,
        "max_wrong_parity": max_wrong_parity,
        "stability_p90_log10_residual": entry["p90_log10_residual"],
        "scenes": {
            "count": scenes,
            "seed": seed + 2,
            **{k: entry[k] for k in ("found", "raw_found", "raw_median", "wrong_parity")},
        },
        "seconds": round(time.monotonic() - t0, 2),
        "tried": search.tried,
    }
    saturated = _saturated(problem, p, seed, say)
    if saturated is not None:
        provenance["saturated_count"] = saturated
    return make(provenance)


def _with_count(problem: Problem, p: int, seed: int, say: Callable[[str], None]) -> Problem:
    """``problem`` with the count of its overdetermined cut: the points of X_[u] ∩ L over
    Z/p (:func:`~tropdeg.solvers.modp.cut_count`) at two independent random instances,
    which must agree and be finite (a one-line SolverError otherwise)."""
    from dataclasses import replace

    from tropdeg.solvers.modp import cut_count

    counts = [cut_count(problem, p, np.random.default_rng(seed + k)) for k in (5, 6)]
    if counts[0] is None or counts[0] != counts[1] or counts[0] < 1:
        shown = ", ".join("not finite" if c is None else str(c) for c in counts)
        raise SolverError(
            f"{problem.name}: its {problem.n_rows} constraints cut X_[u] in {shown} points at "
            f"two random instances over Z/{p}; an overdetermined cut must cut the same "
            "finite, nonempty set for all data: check the extra constraints"
        )
    say(
        f"{problem.name}: {problem.n_rows} constraints for dim X_[u] = {problem.n_pairs} "
        f"(overdetermined): X_[u] ∩ L has {counts[0]} points over Z/{p} at two random "
        f"instances, of deg X_[u] = {problem.degree}"
    )
    return replace(problem, count=counts[0])


def _saturated(problem: Problem, p: int, seed: int, say: Callable[[str], None]) -> int | None:
    """For a declared problem with ``nonzero`` forms, the count of its saturation over Z/p
    (:func:`~tropdeg.solvers.modp.saturated_count`), reported beside tropdeg's degree: the
    template solves all deg X_[u] points, and the online stage flags the spurious ones."""
    if problem.nonzero is None:
        return None
    from tropdeg.solvers.modp import saturated_count

    count = saturated_count(problem, p, np.random.default_rng(seed + 3))
    say(
        f"{problem.name}: {count} of the {problem.n_solutions} points of X_[u] ∩ L are left after "
        "saturating by the nonzero forms (over Z/p); "
        + (
            "the others are flagged spurious online"
            if count is None or count < problem.n_solutions
            else "none is spurious"
        )
    )
    return count


def _template_cost(tpl: Any) -> float:
    """:func:`tropdeg.solvers.macaulay.cost` of a template."""
    from tropdeg.solvers import macaulay as mc

    e = tpl.e_rank if tpl.e_rank >= 0 else len(tpl.excessive)
    shape = mc.TemplateShape(
        tuple(range(len(tpl.rows))),
        tuple(tpl.excessive[:e]),
        tuple(tpl.reducible),
        tuple(tpl.basis),
    )
    return mc.cost(shape)


def _actions(form: Any, actions: Sequence[int | str]) -> list[Any]:
    """Actions given by name (``"l"``, ``"1/l"``: an unknown or its reciprocal) as
    :class:`~tropdeg.solvers.macaulay.Action`, or variable indices (both signs)."""
    from tropdeg.solvers import macaulay as mc

    if all(isinstance(a, int) for a in actions):
        return list(actions)
    out = []
    for a in actions:
        name, sign = (str(a)[2:], -1) if str(a).startswith("1/") else (str(a), 1)
        if name not in form.unknowns:
            raise SolverError(
                f"the action {a!r} is not an unknown of the {form.describe_kind()}: "
                f"choose one of {', '.join(form.unknowns)} or their reciprocals 1/…"
            )
        out.append(mc.Action(form.unknowns.index(name), sign))
    return out


@dataclass
class _Search:
    """What the search shares while it tries templates: the problem, the options, the
    scenes of its accuracy, the time it may take (``end``, ``time.monotonic()``), every
    template tried (the provenance's ``tried``) and the stable ones, each with its cost and
    a function that seals it with a provenance (``candidates``)."""

    problem: Problem
    p: int
    seed: int
    max_degree: int
    budget: float
    say: Callable[[str], None]
    min_stability: float
    prereduce: bool
    scenes: Any
    min_found: float
    max_raw_median: float
    max_wrong_parity: float
    end: float
    tried: list[dict[str, Any]] = field(default_factory=list)
    candidates: list[Any] = field(default_factory=list)

    def time_left(self) -> float:
        """Seconds for the next step: the budget per action, within the time limit."""
        return min(self.budget, max(self.end - time.monotonic(), 1.0))

    def accuracy(self, res: dict[str, Any]) -> dict[str, float]:
        from tropdeg.solvers.template import Template

        return scene_accuracy(
            Template.from_generator(self.problem, res, provenance={}), self.scenes
        )

    def accept(self, acc: dict[str, float]) -> bool:
        return self.finds_truth(acc) and acc["wrong_parity"] <= self.max_wrong_parity

    def finds_truth(self, acc: dict[str, float]) -> bool:
        return acc["found"] >= self.min_found and acc["raw_median"] <= self.max_raw_median

    def standard(self) -> None:
        """The paper's construction (eq. (26), the quotient basis) as one more candidate."""
        from dataclasses import replace

        t1 = time.monotonic()
        desc = "nullspace (eq. (26)), standard basis"
        try:
            tpl = build_standard(
                self.problem, self.p, self.seed, None, self.max_degree, self.time_left(),
                self.say, self.min_stability, self.prereduce, t1,
            )  # fmt: skip
        except SolverError as exc:
            self.tried.append({"formulation": desc, "error": str(exc)})
            return
        acc = scene_accuracy(tpl, self.scenes)
        entry = {
            "formulation": desc,
            "action": f"g{tpl.action + 1}",
            "shape": list(tpl.shape),
            "basis": len(tpl.basis),
            "cost": round(_template_cost(tpl)),
            "p90_log10_residual": tpl.provenance["stability_p90_log10_residual"],
            **{k: round(v, 4) for k, v in acc.items()},
            "stable": self.accept(acc),
            "lost_real_only": self.finds_truth(acc) and not self.accept(acc),
            "seconds": round(time.monotonic() - t1, 2),
        }
        self.tried.append(entry)
        self.say(
            f"  standard basis: {tpl.shape[0]}×{tpl.shape[1]}, truth found {acc['found']:.3f} "
            f"(raw {acc['raw_found']:.3f}, median {acc['raw_median']:.1f}, wrong parity "
            f"{acc['wrong_parity']:.3f})" + ("" if entry["stable"] else "  unstable")
        )
        if entry["stable"]:
            old = dict(tpl.provenance)

            def make(provenance: dict[str, Any]) -> Any:
                merged = {**old, **provenance, "basis_from": old.get("basis_from")}
                return replace(tpl, provenance=merged, checksum="").sealed()

            self.candidates.append((_template_cost(tpl), tpl.shape, entry, make))

    def formulation(
        self, form: Any, actions: Sequence[int | str] | None, equations: str, forced: bool
    ) -> None:
        """Templates of one formulation: its count over Z/p must be tropdeg's degree (else
        a finding: an error if the formulation was forced, reported otherwise); then the
        actions of the distortion parameters, and the other unknowns only if none of
        those gives a stable template."""
        from tropdeg.solvers import formulation as fm

        problem, p = self.problem, self.p
        desc = form.describe(problem)
        if time.monotonic() > self.end:
            self.say(f"  the time limit is spent; {desc} is not tried")
            self.tried.append({"formulation": desc, "error": "time limit"})
            return
        t1 = time.monotonic()
        system = fm.system_mod_p(problem, form, p, np.random.default_rng(self.seed))
        count = len(standard_monomials([q for _, q in system], form.n, p))
        self.say(f"{problem.name}: {desc}; {len(system)} equations, {count} solutions over Z/{p}")
        if count != problem.n_solutions:
            expected = (
                f"X_[u] ∩ L has {problem.count} points over Z/{p} (Macaulay2 in P^N)"
                if problem.overdetermined
                else f"tropdeg's degree of X_[u] is {problem.degree}"
            )
            why = f"{problem.name}: the {desc} has {count} solutions over Z/{p} but {expected}"
            if forced:
                raise SolverError(why)
            self.tried.append({"formulation": desc, "error": why})
            return
        if form.kind == "elimination" and equations == "minimal":
            system = minimal_system(system, form.n, p, problem.n_solutions, self.say)
        if actions is not None:
            groups = [_actions(form, actions)]
        else:
            # the distortion parameters first (their reciprocals are the published solvers'
            # actions); the other unknowns only if no template of those is stable
            lam = [v for v in range(form.n) if form.unknowns[v] in problem.parameters]
            rest = [v for v in range(form.n) if v not in lam]
            groups = [g for g in (lam, rest) if g]
        before = len(self.candidates)
        for group in groups:
            if len(self.candidates) > before or time.monotonic() > self.end:
                break
            self.actions(form, system, group, desc, t1)

    def actions(self, form: Any, system: Any, group: Sequence[Any], desc: str, t1: float) -> None:
        """Templates for the actions ``group`` (Actions, or unknowns' indices: t_v and
        1/t_v); every one goes into ``tried``, the stable ones into ``candidates``."""
        from tropdeg.solvers import macaulay as mc
        from tropdeg.solvers.checks import stability
        from tropdeg.solvers.template import Template

        problem = self.problem
        if all(isinstance(a, mc.Action) for a in group):
            acts: list[mc.Action] = list(group)
        else:
            acts = [mc.Action(v, sg) for v in group for sg in (-1, 1)]
        for act in acts:
            name = act.name(form.unknowns)
            if time.monotonic() > self.end:
                self.tried.append({"formulation": desc, "action": name, "error": "time limit"})
                continue
            found = _solving_set_templates(
                problem, form, system, act, self.p, self.max_degree, self.time_left(),
                self.say, self.accuracy, self.accept,
            )  # fmt: skip
            for res in found:
                tpl = Template.from_generator(problem, res, provenance={})
                # random generic instances (a complex L) as a sanity check; random real
                # point pairs that no scene could give are no measure of a formulation
                err = stability(tpl, np.random.default_rng(self.seed + 1), trials=40, real=False)
                acc = res.get("accuracy") or self.accuracy(res)
                stable = err <= self.min_stability and self.accept(acc)
                entry = {
                    "formulation": desc,
                    "action": name,
                    "shape": list(tpl.shape),
                    "basis": len(tpl.basis),
                    "cost": round(mc.cost(res["shape"])),
                    "p90_log10_residual": round(err, 2),
                    **{k: round(v, 4) for k, v in acc.items()},
                    "stable": stable,
                    "lost_real_only": err <= self.min_stability
                    and self.finds_truth(acc)
                    and not stable,
                    "seconds": round(time.monotonic() - t1, 2),
                }
                self.tried.append(entry)
                self.say(
                    f"    action {name}: {tpl.shape[0]}×{tpl.shape[1]}, |B| = "
                    f"{len(tpl.basis)}, residual p90 {err:.1f}, truth found {acc['found']:.3f}"
                    f" (raw {acc['raw_found']:.3f}, median {acc['raw_median']:.1f}, wrong"
                    f" parity {acc['wrong_parity']:.3f})" + ("" if stable else "  unstable")
                )
                if stable:
                    self.candidates.append(
                        (
                            mc.cost(res["shape"]),
                            tpl.shape,
                            entry,
                            functools.partial(_seal, problem, res),
                        )
                    )


def _seal(problem: Problem, res: dict[str, Any], provenance: dict[str, Any]) -> Any:
    """The template of the generator's record ``res``, with its provenance, sealed."""
    from tropdeg.solvers.template import Template

    provenance = {
        **provenance,
        "basis_from": "solving set over ZZ/p (tropdeg.solvers.macaulay)",
        "expanded_degree": res["degree"],
        "expanded_shape": res["expanded_shape"],
        "greedy_complete": res["complete"],
        "monomial_order": "grevlex",
    }
    return Template.from_generator(problem, res, provenance=provenance).sealed()
