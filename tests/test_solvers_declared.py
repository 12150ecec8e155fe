"""tropdeg/solvers/declared.py and problem_file.parse_problem: minimal problems declared by
files alone (issue 22).

The truth of every scene comes from the problem file's ``"scenes"`` (the model's
parametrisation, the data drawn from it), never from tropdeg's two-view scene code; the
declared 7-point F is solved beside the built-in two-view F on the same pairs, a second,
independent path.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from tropdeg.cli import main
from tropdeg.errors import SolverError
from tropdeg.solvers import DeclaredSolver, builtin_solver
from tropdeg.solvers import problem_file as pf
from tropdeg.solvers.declared import draw_scenes, truth_errors
from tropdeg.solvers.template import load_template
from tropdeg.tropical.variety import resolve_model

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
RANK2 = EXAMPLES / "rank2_abc.json"
RANK2_PROBLEM = EXAMPLES / "rank2_abc_problem.json"
P4PFR = EXAMPLES / "p4pfr.json"
P4PFR_PROBLEM = EXAMPLES / "p4pfr_problem.json"

pytestmark = pytest.mark.gfan


@pytest.fixture(scope="module")
def rank2() -> pf.ProblemSpec:
    return pf.load_problem(RANK2_PROBLEM, resolve_model(str(RANK2)))


@pytest.fixture(scope="module")
def p4pfr() -> pf.ProblemSpec:
    return pf.load_problem(P4PFR_PROBLEM, resolve_model(str(P4PFR)))


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The declared F built from its two files by the CLI, as a user would."""
    out = tmp_path_factory.mktemp("declared") / "F.json"
    argv = ["solver", "build", "--model", str(RANK2), "--problem", str(RANK2_PROBLEM)]
    assert main([*argv, "--out", str(out)]) == 0
    return out


def test_the_declared_f_has_tropdegs_degree_and_dimension(rank2: pf.ProblemSpec) -> None:
    """deg V(det) = 3 and dim 7, the data 7 = dim (trop(X)'s dimension: the file declares
    none); the cut has one constraint per pair and the scenes satisfy it exactly
    (check_scenes ran in load_problem; here again at another seed)."""
    problem = rank2.problem
    assert (problem.degree, problem.n_pairs, problem.cut.n_data) == (3, 7, 7)
    assert problem.two_view is None and rank2.scenes is not None
    pf.check_scenes(problem, rank2.scenes, seed=5)


def test_the_declared_f_finds_the_truth_and_the_two_view_solutions(
    rank2: pf.ProblemSpec, built: Path
) -> None:
    """On 500 scenes drawn by the file (seed unlike the generator's), the truth is among
    the real solutions in every one (≥ 99.5%), and the real F's are those of the built-in
    two-view F solver on the same pairs, up to scale."""
    solver = DeclaredSolver.from_file(built)
    scenes = draw_scenes(solver.problem, rank2.scenes, 500, 123)
    out = solver.solve_batch(scenes.data)
    err = truth_errors(scenes, out)
    assert np.mean(err < 1e-6) >= 0.995
    two_view = builtin_solver("F").solve_batch(scenes.data.reshape(500, 7, 2, 2))
    agree = 0
    for b in range(100):
        mine = [np.array(s["F"]).ravel() for s in out.solutions(b)]
        theirs = [x.real.ravel() / np.linalg.norm(x.real) for x in two_view.X[b][two_view.real[b]]]
        if len(mine) == len(theirs) and all(
            min(min(np.linalg.norm(a - t), np.linalg.norm(a + t)) for t in theirs) < 1e-8
            for a in mine
        ):
            agree += 1
    assert agree >= 99


def test_solve_reads_a_data_file_and_checks_the_template_against_its_files(
    rank2: pf.ProblemSpec, built: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``tropdeg solve --data`` prints the real solutions, among them the truth; with
    ``--model --problem`` the template is recomputed from the files and must agree."""
    scenes = draw_scenes(rank2.problem, rank2.scenes, 1, 7)
    data = tmp_path / "data.json"
    data.write_text(json.dumps({"data": scenes.data[0].tolist()}))
    argv = ["solve", "--solver", str(built), "--data", str(data), "--json"]
    assert main([*argv, "--model", str(RANK2), "--problem", str(RANK2_PROBLEM)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["equations_checked"] and report["complex_solutions"] == 3
    truth = scenes.m[0] / np.linalg.norm(scenes.m[0])
    found = [np.array(s["F"]).ravel() for s in report["solutions"]]
    assert min(min(np.linalg.norm(f - truth), np.linalg.norm(f + truth)) for f in found) < 1e-8


def test_a_template_of_another_problem_is_refused(
    built: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A problem file whose cut differs (the constraint transposed: the cameras swapped)
    does not own the template: one line, exit 2."""
    doc = json.loads(RANK2_PROBLEM.read_text())
    abc = "abcdefghi"
    doc["constraints"] = [
        {
            abc[3 * j + i]: v
            for k, v in doc["constraints"][0].items()
            for i, j in [divmod(abc.index(k), 3)]
        }
    ]
    doc.pop("scenes")
    other = tmp_path / "other.json"
    other.write_text(json.dumps(doc))
    data = tmp_path / "data.json"
    data.write_text(json.dumps({"data": np.random.default_rng(0).uniform(-1, 1, (7, 4)).tolist()}))
    argv = ["solve", "--solver", str(built), "--data", str(data), "--model", str(RANK2)]
    code = main([*argv, "--problem", str(other)])
    err = capsys.readouterr().err
    assert code == 2 and "does not belong to" in err and "cut differs" in err
    assert len(err.strip().splitlines()) == 1


def test_a_declared_template_round_trips_and_a_forged_one_is_refused(
    built: Path, tmp_path: Path
) -> None:
    """The template file holds the cut and the reads; changing a byte without resealing
    is refused by its checksum."""
    tpl = load_template(built)
    assert tpl.problem.cut is not None and tpl.problem.reads.matrices[0][0] == "F"
    doc = json.loads(built.read_text())
    forged = tmp_path / "forged.json"
    text = json.dumps(doc).replace('"ul"', '"UL"', 1)
    forged.write_text(text)
    with pytest.raises(SolverError, match="checksum"):
        load_template(forged)


# ---- P4Pfr: absolute pose with f and λ, not two-view --------------------------------------


def _p4pfr_two_rows() -> pf.ProblemSpec:
    """P4Pfr with the first two rows of the cross product only: 8 constraints, dim X_[u]."""
    doc = json.loads(P4PFR_PROBLEM.read_text())
    doc["constraints"] = doc["constraints"][:2]
    return pf.parse_problem(doc, resolve_model(str(P4PFR)))


@pytest.mark.slow
@pytest.mark.macaulay2
def test_p4pfr_from_its_files_has_degree_52_and_12_solutions(p4pfr: pf.ProblemSpec) -> None:
    """deg X = 10 and deg X_[u] = 52 (dim 8) from tropdeg.  The first two rows of the cross
    product (8 constraints, a square cut) cut 52 points over Z/p, counted twice: the standard
    monomials of eq. (26)'s system in γ and Macaulay2's degree in P^19; 12 of them are left
    after saturating by the depths (40 are at depth 0, 4 × deg X).  The file's three rows
    (12, an overdetermined cut) cut exactly those 12, the number of Larsson et al.'s P4Pfr;
    the scenes drawn by the file lie on the cut."""
    from tropdeg.solvers.modp import (
        PRIME,
        cut_count,
        random_instance_mod_p,
        saturated_count,
        standard_monomials,
    )

    spec = p4pfr
    problem = spec.problem
    assert (problem.degree, problem.n_pairs, problem.n_rows, problem.cut.n_data) == (52, 8, 12, 4)
    assert problem.overdetermined and len(problem.variables) == 20
    square = _p4pfr_two_rows().problem
    assert not square.overdetermined and square.degree == 52
    _, polys = random_instance_mod_p(square, PRIME, np.random.default_rng(0))
    assert len(standard_monomials(polys, square.n_unknowns, PRIME)) == 52
    assert cut_count(square, PRIME, np.random.default_rng(1)) == 52
    assert saturated_count(square, PRIME, np.random.default_rng(2)) == 12
    assert cut_count(problem, PRIME, np.random.default_rng(3)) == 12
    assert saturated_count(problem, PRIME, np.random.default_rng(4)) == 12
    scenes = draw_scenes(problem, spec.scenes, 50, 3)
    c = problem.cut.evaluate(scenes.data)
    assert np.abs(np.einsum("bij,bj->bi", c, scenes.m)).max() < 1e-12


@pytest.mark.slow
@pytest.mark.macaulay2
def test_p4pfr_builds_from_its_files_and_finds_the_truth(
    p4pfr: pf.ProblemSpec, tmp_path: Path
) -> None:
    """The generator, given the two files and the elimination the shipped template records
    (forced, to keep the test short), builds a template with |B| = 12, the count of X_[u] ∩
    L over Z/p, which finds the truth on at least 99.5% of 2,000 scenes drawn by the file
    (other seeds than the build's); the template solves from a data file through the CLI,
    and the true camera is among the solutions."""
    from tropdeg.solvers import formulation as fm
    from tropdeg.solvers.declared import scene_accuracy
    from tropdeg.solvers.generator import build_template

    spec = p4pfr
    form = fm.find(spec.problem, ["p11", "p21", "p22", "l"], "p23")
    tpl = build_template(
        spec.problem, formulation=form, actions=["p11"], scene_spec=spec.scenes, budget=60
    )
    assert tpl.problem.count == 12 and len(tpl.basis) == 12 and tpl.problem.degree == 52
    assert tpl.provenance["count_mod_p"] == 12 and tpl.provenance["saturated_count"] == 12
    acc = scene_accuracy(tpl, draw_scenes(tpl.problem, spec.scenes, 2000, 4321))
    assert acc["found"] >= 0.995 and acc["raw_median"] <= -9, acc
    out = tmp_path / "p4pfr.json"
    tpl.write(out)
    scene = draw_scenes(tpl.problem, spec.scenes, 1, 99)
    data = tmp_path / "data.json"
    data.write_text(json.dumps({"data": scene.data[0].tolist()}))
    argv = ["solve", "--solver", str(out), "--data", str(data), "--json"]
    assert main([*argv, "--model", str(P4PFR), "--problem", str(P4PFR_PROBLEM)]) == 0


def test_the_shipped_p4pfr_template_finds_the_truth(p4pfr: pf.ProblemSpec) -> None:
    """examples/p4pfr_solver.json (built by the command of docs/problems.md) is the files'
    problem, |B| = 12, and finds the truth on at least 99.5% of 2,000 scenes drawn by the
    file."""
    from tropdeg.solvers.declared import scene_accuracy

    spec = p4pfr
    tpl = load_template(EXAMPLES / "p4pfr_solver.json")
    assert pf.mismatch(tpl.problem, spec) == ""
    assert tpl.problem.count == 12 and len(tpl.basis) == 12
    acc = scene_accuracy(tpl, draw_scenes(tpl.problem, spec.scenes, 2000, 2468))
    assert acc["found"] >= 0.995 and acc["raw_median"] <= -9, acc


def test_p4pfr_is_estimated_among_forty_percent_outliers(p4pfr: pf.ProblemSpec) -> None:
    """100 correspondences of one camera drawn by the file, 40% replaced by random data: the
    shipped P4Pfr solver inside the robust estimator gives the true camera to 1e-8 and
    exactly the true correspondences as inliers, on three scenes."""
    from tropdeg.solvers.declared import estimate_declared

    spec = p4pfr
    solver = DeclaredSolver.from_file(EXAMPLES / "p4pfr_solver.json")
    for k in range(3):
        scene = draw_scenes(solver.problem, spec.scenes, 1, 100 + k, n_data=100)
        data = scene.data[0].copy()
        rng = np.random.default_rng(k)
        outlier = rng.random(100) < 0.4
        data[outlier] = rng.uniform(-1, 1, (outlier.sum(), data.shape[1])) * np.abs(data).max(0)
        est = estimate_declared(data, solver, threshold=1e-6, seed=k)
        m, truth = est.m / np.linalg.norm(est.m), scene.m[0] / np.linalg.norm(scene.m[0])
        assert min(np.linalg.norm(m - truth), np.linalg.norm(m + truth)) < 1e-8
        assert np.array_equal(np.asarray(est.inliers), ~outlier)


@pytest.mark.parametrize("count", [11, 13, None])
def test_a_resealed_p4pfr_template_with_a_wrong_count_is_refused(
    tmp_path: Path, count: int | None
) -> None:
    """An overdetermined cut's count is the template's own claim: resealed at 15 (the
    online stage would keep 11 of the 12 points), 13 (more than |B|) or none, the file is
    refused on loading, in one line."""
    from dataclasses import replace

    tpl = load_template(EXAMPLES / "p4pfr_solver.json")
    forged = replace(tpl, problem=replace(tpl.problem, count=count), checksum="").sealed()
    path = tmp_path / "forged.json"
    forged.write(path)
    with pytest.raises(SolverError) as err:
        DeclaredSolver.from_file(path)
    assert len(str(err.value).splitlines()) == 1


@pytest.mark.macaulay2
def test_an_overdetermined_cut_of_no_finite_set_is_a_one_line_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """P4Pfr's rows 2 and 3 of the cross product on five correspondences (10 constraints
    for dim X_[u] = 8) meet the boundary of X_[u] at λ = ∞ in a surface: X_[u] ∩ L is not
    finite, so the build stops in one line before any template, and writes nothing."""
    doc = json.loads(P4PFR_PROBLEM.read_text())
    doc["constraints"], doc["data"] = doc["constraints"][1:], 5
    path = tmp_path / "p4pfr_rows23.json"
    path.write_text(json.dumps(doc))
    out = tmp_path / "t.json"
    code = main(
        ["solver", "build", "--model", str(P4PFR), "--problem", str(path), "--out", str(out)]
    )
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert "cut X_[u] in not finite, not finite points" in err and not out.exists()


def _problem_file(tmp_path: Path, **changes: object) -> Path:
    doc = json.loads(RANK2_PROBLEM.read_text())
    for key, value in changes.items():
        if value is None:
            doc.pop(key, None)
        else:
            doc[key] = value
    path = tmp_path / "problem.json"
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"extra": 1}, "unknown key 'extra' in the problem file"),
        ({"configuration": None}, 'gives no "configuration"'),
        ({"data": 6}, "6 data × 1 constraints = 6, but dim X_\\[u\\] = 7"),
        ({"read": {"F": [["a", "b"], ["zz", "d"]]}}, "\"read\" 'F' must be rows of equal length"),
        ({"read": {"f": ["a^2", "b"]}}, "must be \\[numerator, denominator\\] of one degree"),
        (
            {"nonzero": json.loads(RANK2_PROBLEM.read_text())["constraints"]},
            'a "nonzero" form vanishes at a truth drawn by "scenes"',
        ),
        ({"scenes": {"parameters": {}, "free": {}, "datum": {}}}, "must give a range to each"),
        (
            {
                "constraints": [
                    {**json.loads(RANK2_PROBLEM.read_text())["constraints"][0], "a": "2*ul*ur"}
                ]
            },
            "constraint 1 of datum 1 does not vanish",
        ),
    ],
    ids=["unknown-key", "no-u", "too-few-data", "bad-read", "bad-root", "nonzero", "scenes", "cut"],
)
def test_malformed_problem_files_are_one_line_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], changes: dict, message: str
) -> None:
    """Each is refused by ``solver build --problem`` in one line, exit 2, no file."""
    path = _problem_file(tmp_path, **changes)
    out = tmp_path / "t.json"
    code = main(
        ["solver", "build", "--model", str(RANK2), "--problem", str(path), "--out", str(out)]
    )
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert __import__("re").search(message, err), err
    assert "Traceback" not in err and not out.exists()


def test_problem_and_u_together_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "t.json"
    argv = ["solver", "build", "--model", str(RANK2), "--problem", str(RANK2_PROBLEM)]
    code = main([*argv, "--u", str(EXAMPLES / "det_abc_Fl.json"), "--out", str(out)])
    assert code == 2 and "not both" in capsys.readouterr().err and not out.exists()


def test_the_examples_are_what_the_script_writes(tmp_path: Path) -> None:
    """examples/*problem*.json and their models are regenerated by the committed script."""
    import subprocess
    import sys

    script = ROOT / "scripts" / "make_problem_examples.py"
    subprocess.run(
        [sys.executable, str(script), "--out", str(tmp_path)], check=True, capture_output=True
    )
    for name in ("rank2_abc.json", "rank2_abc_problem.json", "p4pfr.json", "p4pfr_problem.json"):
        assert (tmp_path / name).read_text() == (EXAMPLES / name).read_text(), name
    shutil.rmtree(tmp_path)


def test_estimate_finds_the_truth_among_forty_percent_outliers(
    rank2: pf.ProblemSpec, built: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """120 data of one truth drawn by the file, 40% of them replaced by random data: the
    estimate is the truth to 1e-8 (up to sign), every inlier is a true datum and nearly all
    true data are inliers; the CLI gives the same, seeded; too few data is one line."""
    from tropdeg.solvers.declared import estimate_declared

    scene = draw_scenes(rank2.problem, rank2.scenes, 1, 77, n_data=120)
    data = scene.data[0].copy()
    rng = np.random.default_rng(3)
    bad = rng.choice(120, 48, replace=False)
    data[bad] = rng.uniform(-1, 1, size=(48, 4))
    solver = DeclaredSolver.from_file(built)
    result = estimate_declared(data, solver, threshold=1e-6, seed=2)
    truth = scene.m[0]
    assert min(np.linalg.norm(result.m - truth), np.linalg.norm(result.m + truth)) < 1e-8
    true = np.ones(120, dtype=bool)
    true[bad] = False
    assert not np.any(result.inliers & ~true) and result.n_inliers >= 70
    path = tmp_path / "data.json"
    path.write_text(json.dumps({"data": data.tolist()}))
    argv = ["estimate", "--solver", str(built), "--data", str(path), "--threshold", "1e-6"]
    assert main([*argv, "--seed", "2", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["inliers"] == result.inliers.tolist()
    path.write_text(json.dumps({"data": data[:5].tolist()}))
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "needs at least 7 data; got 5" in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow
@pytest.mark.macaulay2
def test_fl_rebuilt_as_a_declared_problem_is_the_shipped_template_with_its_solutions() -> None:
    """The built-in 8-point F+λ with its camera removed and its cut written to a problem
    file and read back: the generator, with the spec's options of its complete template
    (the paper's construction; the elimination of its own template keeps only templates
    that find the truth on scenes, which a declared problem draws from its file's
    "scenes") and its seed, gives the shipped complete template (action, rows, columns,
    basis); on 200 two-view scenes the declared solver's real X and λ are the camera
    solver's (which normalises the image coordinates first) on at least 195."""
    from dataclasses import replace

    from tropdeg.solvers.builtin import spec
    from tropdeg.solvers.cut import problem_labels, two_view_cut
    from tropdeg.solvers.generator import build_template
    from tropdeg.solvers.problem import Reads
    from tropdeg.solvers.scenes import two_view

    shipped = builtin_solver("Fl").complete
    assert shipped is not None
    prob = shipped.problem
    labels = problem_labels(prob)
    cut = pf.parse_cut(pf.cut_to_json(two_view_cut(prob), labels), labels, prob.n_pairs, "Fl")
    index = prob.matrix_index()
    reads = Reads((("X", tuple(tuple(index[3 * i : 3 * i + 3]) for i in range(3))),))
    declared = replace(prob, two_view=None, cut=cut, reads=reads)
    options = spec("Fl").complete or {}
    tpl = build_template(declared, seed=shipped.template.provenance["seed"], **options)
    for field in ("action", "rows", "excessive", "reducible", "basis", "e_rank", "sign"):
        assert getattr(tpl, field) == getattr(shipped.template, field), field
    scenes = two_view(prob, 200, 5)
    out = DeclaredSolver(tpl).solve_batch(scenes.pairs.reshape(200, prob.n_pairs, 4))
    ref = shipped.solve_batch(scenes.pairs)
    agree = 0
    for b in range(200):
        mine = [(np.array(s["X"]).ravel(), s["l"]) for s in out.solutions(b)]
        theirs = [
            (x.real.ravel() / np.linalg.norm(x.real), lam[0].real)
            for x, lam in zip(ref.X[b][ref.real[b]], ref.lam[b][ref.real[b]], strict=True)
        ]
        agree += len(mine) == len(theirs) and all(
            min(
                min(np.linalg.norm(a - t), np.linalg.norm(a + t)) + abs(la - lt) for t, lt in theirs
            )
            < 1e-6
            for a, la in mine
        )
    assert agree >= 195


@pytest.mark.macaulay2
def test_the_build_reports_the_count_after_saturating_by_the_nonzero_forms(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """With the form x33 (the entry i, nonzero on every generic point) declared, nothing is
    spurious: 3 of 3 are left after the saturation, in the summary and the provenance."""
    path = _problem_file(tmp_path, nonzero=[{"i": "1"}])
    out = tmp_path / "t.json"
    argv = ["solver", "build", "--model", str(RANK2), "--problem", str(path), "--out", str(out)]
    assert main([*argv, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["saturated_count"] == 3
    assert load_template(out).provenance["saturated_count"] == 3
