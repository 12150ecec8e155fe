"""tropdeg.solvers.problem_file: a problem file's "datum"/"constraints"/"data", read strictly,
and the check of its cut at random points."""

from __future__ import annotations

import dataclasses
import json
import re
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tropdeg.errors import SolverError
from tropdeg.models.model import MATRIX_VARIABLES, Model, builtin_model
from tropdeg.models.parametrization import parse_parametrization
from tropdeg.solvers import BUILTIN, builtin_solver
from tropdeg.solvers import problem_file as pf
from tropdeg.solvers.builtin import template_path
from tropdeg.solvers.cut import problem_labels, two_view_cut
from tropdeg.solvers.problem import DataCut

NAMES = [s.name for s in BUILTIN if template_path(s.name).exists()]
DOCS = Path(__file__).resolve().parent.parent / "docs" / "problems.md"


def _fl() -> tuple[Any, tuple[str, ...]]:
    problem = builtin_solver("Fl").problem
    return problem, problem_labels(problem)


def _file(**change: Any) -> dict[str, Any]:
    """Fl's problem file, with keys changed (None: removed)."""
    problem, labels = _fl()
    data = pf.cut_to_json(two_view_cut(problem), labels)
    for key, value in change.items():
        if value is None:
            data.pop(key)
        else:
            data[key] = value
    return data


def _refused(data: object, match: str) -> str:
    problem, labels = _fl()
    with pytest.raises(SolverError, match=match) as err:
        pf.parse_cut(data, labels, problem.n_pairs, problem.name)
    text = str(err.value)
    assert "\n" not in text and text.startswith("problem 'Fl': ")
    return text


@pytest.mark.parametrize("name", NAMES)
def test_the_two_view_cut_written_as_a_file_reads_back_to_itself(name: str, tmp_path: Path) -> None:
    problem = builtin_solver(name).problem
    labels = problem_labels(problem)
    cut = two_view_cut(problem)
    path = tmp_path / "problem.json"
    path.write_text(json.dumps(pf.cut_to_json(cut, labels)))
    assert pf.load_cut(path, problem) == cut


def test_the_example_of_docs_problems_md_is_the_cut_of_det_abc_and_of_the_builtin_fl() -> None:
    """The det_abc / F+λ example of docs/problems.md (its keys read today) is the cut tropdeg
    writes for examples/det_abc.json with examples/det_abc_Fl.json, in the model's own names,
    and that is the built-in Fl's cut: the same polynomials on the same coordinates."""
    from tropdeg.models.model import load_model
    from tropdeg.solvers.camera import infer_camera
    from tropdeg.solvers.from_model import problem_from_model

    block = re.search(r"```json\n(\{\"configuration\".*?)```", DOCS.read_text(), re.S)
    assert block is not None
    doc = json.loads(block.group(1))
    examples = DOCS.parent.parent / "examples"
    model = load_model(examples / "det_abc.json")
    config = json.loads((examples / "det_abc_Fl.json").read_text())
    problem = problem_from_model("det_abc_Fl", model, config, infer_camera("", config, model))
    assert {k: config[k] for k in ("parameters", "sets")} == doc["configuration"]
    labels = problem_labels(problem, model.variables)
    assert labels[:4] == ("a", "b", "c", "c*l")
    cut = pf.parse_cut({k: doc[k] for k in pf.CUT_KEYS}, labels, problem.n_pairs, problem.name)
    assert cut == two_view_cut(problem) == two_view_cut(builtin_solver("Fl").problem)


def test_a_rational_coefficient_and_left_out_coordinates() -> None:
    problem = builtin_solver("F").problem
    labels = problem_labels(problem)
    doc = {
        "datum": ["p", "q"],
        "constraints": [{"x11": "1/2*p^2 - q", "x33": "p*q - p*q"}, {"x12": "3"}],
    }
    with pytest.raises(SolverError, match="3 data × 2 constraints = 6, but dim X_\\[u\\] = 7"):
        pf.parse_cut({**doc, "data": 3}, labels, 7, "F")
    with pytest.raises(SolverError, match="= 14 on P\\^8 leave no point"):
        pf.parse_cut({**doc, "data": 7}, labels, 7, "F")
    cut = pf.parse_cut({**doc, "data": 4}, labels, 8, "F")
    assert cut.constraints == (
        ((0, (((0, 1), Fraction(-1)), ((2, 0), Fraction(1, 2)))),),
        ((1, (((0, 0), Fraction(3)),)),),
    )
    assert cut.evaluate_exact([[2, 5]] * 4)[0] == [Fraction(-3)] + [Fraction(0)] * 8


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ([1, 2], "holds a JSON object like"),
        (_file(extra=1), "unknown key 'extra' in the problem file; the keys read are datum"),
        (_file(scenes={}), "unknown key 'scenes' in the problem file; the keys read are datum"),
        (_file(data=None), "gives no 'data'"),
        (_file(datum="ul vl ur vr"), '"datum" must be a list of 1 to 100 names'),
        (_file(datum=[f"e{k}" for k in range(101)]), '"datum" must be a list of 1 to 100'),
        (_file(datum=["ul", "vl", "u r", "vr"]), "a \"datum\" entry must be a name .* not 'u r'"),
        (_file(datum=["ul", "vl", "ul", "vr"]), "names 'ul' twice"),
        (_file(data=True), '"data" must be the number of data'),
        (_file(data=0), '"data" must be the number of data'),
        (_file(data="8"), '"data" must be the number of data'),
        (_file(data=4), "4 data × 1 constraints = 4, but dim X_\\[u\\] = 8"),
        (_file(constraints=[]), '"constraints" must be a list of objects'),
        (_file(constraints=["ul*ur"]), "constraint 1 must be an object"),
        (_file(constraints=[{"x13*l2": "ul"}]), "names 'x13\\*l2', which is not a coordinate"),
        (_file(constraints=[{"x11": 1}]), "must be a polynomial .* as a string, not 1"),
        (_file(constraints=[{"x11": "ul*lam"}]), "uses unknown variable\\(s\\) lam; write a"),
        (_file(constraints=[{"x11": "1.5*ul"}]), "has a float coefficient"),
        (_file(constraints=[{"x11": "ul*"}]), "coordinate 'x11': the coefficient ends"),
        (_file(constraints=[{"x11": "(ul+vl+ur+vr)^100"}]), "expands to more than 20000 terms"),
        (_file(constraints=[{"x11": "ul - ul"}]), "constraint 1 has only zero coefficients"),
    ],
)
def test_a_malformed_problem_file_is_one_line_naming_the_problem_and_the_fix(
    data: object, match: str
) -> None:
    _refused(data, match)


def test_too_many_terms_altogether_are_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(pf, "MAX_CUT_TERMS", 10)
    _refused(_file(), "more than 10 terms together")


def test_the_file_is_read_by_the_bounded_strict_reader(tmp_path: Path) -> None:
    problem = builtin_solver("F").problem
    twice = tmp_path / "twice.json"
    twice.write_text('{"data": 7, "data": 7}')
    with pytest.raises(SolverError, match="gives the key 'data' twice"):
        pf.load_cut(twice, problem)
    big = tmp_path / "big.json"
    with big.open("wb") as fh:
        fh.truncate(pf.MAX_PROBLEM_BYTES + 1)
    with pytest.raises(SolverError, match="problem file"):
        pf.load_cut(big, problem)


# ---- the check -----------------------------------------------------------------------------


def _rank_two_f() -> Model:
    """F = V(det) with the parametrisation x = a bᵀ + c dᵀ (the rank-2 matrices)."""
    coords = [f"a{i}*b{j} + c{i}*d{j}" for i in (1, 2, 3) for j in (1, 2, 3)]
    params = [f"{v}{k}" for v in "abcd" for k in (1, 2, 3)]
    par = parse_parametrization({"parameters": params, "coordinates": coords}, MATRIX_VARIABLES)
    return dataclasses.replace(builtin_model("F"), parametrization=par)


@pytest.mark.parametrize("name", NAMES)
def test_every_builtin_cut_passes_the_check(name: str) -> None:
    problem = builtin_solver(name).problem
    said = pf.check_cut(two_view_cut(problem), problem)
    assert "skipped" in said and f"rank {problem.n_pairs}" in said


@pytest.mark.parametrize("name", ["F", "Fl", "Fl1l2"])
def test_the_two_view_cut_passes_the_check_on_x_u(name: str) -> None:
    problem = builtin_solver(name).problem
    said = pf.check_cut(two_view_cut(problem), problem, _rank_two_f())
    assert said.endswith("on P^N and on X_[u]")


def test_a_constraint_declared_twice_is_caught() -> None:
    problem = builtin_solver("Fl").problem
    row = two_view_cut(problem).constraints[0]
    cut = DataCut(("ul", "vl", "ur", "vr"), (row, row), 4, len(problem.variables))
    with pytest.raises(SolverError, match="the 8 constraints have rank 4"):
        pf.check_cut(cut, problem, _rank_two_f())


def test_a_constraint_that_degenerates_only_on_x_u_is_caught() -> None:
    """X = the hyperplane x11 = x22: a constraint whose x11 and x22 coefficients cancel there
    has rank 7 on P^8 but rank 6 on X; the two-view cut has rank 7 on both."""
    params = [f"t{k}" for k in range(8)]
    coords = ["t0", "t1", "t2", "t3", "t0", "t4", "t5", "t6", "t7"]
    plane = Model(
        "plane",
        MATRIX_VARIABLES,
        ("x11 - x22",),
        parametrization=parse_parametrization(
            {"parameters": params, "coordinates": coords}, MATRIX_VARIABLES
        ),
    )
    problem = builtin_solver("F").problem
    problem = dataclasses.replace(problem, name="plane", n_pairs=7)
    labels = problem_labels(problem)
    pf.check_cut(two_view_cut(problem), problem, plane)
    bad = {
        "datum": ["ul", "vl", "ur", "vr"],
        "constraints": [
            {
                "x11": "ul",
                "x22": "-ul",
                "x12": "vl",
                "x13": "ur",
                "x21": "vr",
                "x23": "ul*vl",
                "x31": "ul*ur",
                "x32": "1",
            }
        ],
        "data": 7,
    }
    cut = pf.parse_cut(bad, labels, 7, "plane")
    assert "skipped" in pf.check_cut(cut, problem)  # rank 7 on P^8
    with pytest.raises(SolverError, match=r"on X_\[u\] .* rank 6 < 7: some constraint"):
        pf.check_cut(cut, problem, plane)


# ---- a cut that is not two-view: P4Pfr's two rows of the cross product -------------------


def _p4pfr_file() -> tuple[dict[str, Any], tuple[str, ...]]:
    """P4Pfr's cut as docs/problems.md writes it: X_[u] ⊂ P^19 with p1j, p2j distorted by
    {1, λ} and p3j not, one datum (u, v, y1, y2, y3) and two constraints, w = 1 + λ r²."""
    labels = tuple(
        lab
        for i in (1, 2, 3)
        for j in (1, 2, 3, 4)
        for lab in ((f"p{i}{j}", f"p{i}{j}*l") if i < 3 else (f"p{i}{j}",))
    )
    y = ["y1", "y2", "y3", "1"]
    first = {f"p3{j}": f"v*{y[j - 1]}" for j in (1, 2, 3, 4)}
    first |= {f"p2{j}": f"-{y[j - 1]}" for j in (1, 2, 3, 4)}
    first |= {f"p2{j}*l": f"-(u^2+v^2)*{y[j - 1]}" for j in (1, 2, 3, 4)}
    second = {f"p1{j}": y[j - 1] for j in (1, 2, 3, 4)}
    second |= {f"p1{j}*l": f"(u^2+v^2)*{y[j - 1]}" for j in (1, 2, 3, 4)}
    second |= {f"p3{j}": f"-u*{y[j - 1]}" for j in (1, 2, 3, 4)}
    doc = {"datum": ["u", "v", "y1", "y2", "y3"], "constraints": [first, second], "data": 4}
    return doc, labels


def test_p4pfrs_two_constraints_per_datum_vanish_at_the_truth_exactly() -> None:
    """A random P (3×4, M = P[:, :3] invertible) and λ over Q; each datum is an image point
    (u, v) at depth s, Y = M⁻¹(s (u, v, 1 + λ r²) − p4), so that P (Y, 1) ∝ (u, v, w).  The
    cut's C (8 rows: datum-major, two per datum) annihilates the truth m, and has rank 8."""
    import flint

    doc, labels = _p4pfr_file()
    cut = pf.parse_cut(doc, labels, 8, "P4Pfr")
    assert (cut.n_data, cut.n_constraints, cut.n_coordinates) == (4, 2, 20)
    rng = np.random.default_rng(5)

    def q() -> Fraction:
        return Fraction(int(rng.integers(-50, 51)), int(rng.integers(1, 20)))

    p = [[q() for _ in range(4)] for _ in range(3)]
    lam = q()
    minv = flint.fmpq_mat(
        3, 3, [flint.fmpq(v.numerator, v.denominator) for r in p for v in r[:3]]
    ).inv()
    data = []
    for _ in range(4):
        u, v, s = q(), q(), q()
        rhs = [s * u - p[0][3], s * v - p[1][3], s * (1 + lam * (u * u + v * v)) - p[2][3]]
        y = [
            sum(
                (Fraction(int(minv[i, k].p), int(minv[i, k].q)) * rhs[k] for k in range(3)),
                Fraction(0),
            )
            for i in range(3)
        ]
        data.append([u, v, *y])
    truth = {f"p{i + 1}{j + 1}": p[i][j] for i in range(3) for j in range(4)}
    truth |= {f"p{i + 1}{j + 1}*l": lam * p[i][j] for i in range(2) for j in range(4)}
    m = [truth[lab] for lab in labels]
    c = cut.evaluate_exact(data)
    assert len(c) == 8 and all(sum(a * b for a, b in zip(row, m, strict=True)) == 0 for row in c)
    assert all(any(row) for row in c)
    fm = flint.fmpq_mat(8, 20, [flint.fmpq(v.numerator, v.denominator) for r in c for v in r])
    assert fm.rank() == 8
    floats = cut.evaluate(np.array([[[float(v) for v in d] for d in data]]))[0]
    assert np.allclose(floats, np.array([[float(v) for v in r] for r in c]), rtol=1e-12, atol=1e-9)
