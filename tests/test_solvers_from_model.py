"""tropdeg.solvers.from_model: the problem X_[u] ∩ L of a model, and the tie of a template
file to it (issue 18: a forged template gave wrong solutions silently)."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from forgery import forged as _forged

from tropdeg.errors import SolverError
from tropdeg.solvers import BUILTIN
from tropdeg.solvers.from_model import mismatch, problem_from_model
from tropdeg.solvers.template import load_template


@pytest.mark.parametrize("s", BUILTIN, ids=lambda s: s.name)
def test_the_generators_vanish_at_the_truth_of_a_scene(s) -> None:  # type: ignore[no-untyped-def]
    """Every generator of I(X_[u]) vanishes at the point x_ij·λ^α of a scene drawn from the
    geometry (two cameras, points in space, the division model): the equations are those of
    the camera's variety, and the coordinates are in the right order.  The number of data
    is dim X_[u], which tropdeg.degree computes independently, from trop(X)."""
    from tropdeg.api import degree
    from tropdeg.solvers.scenes import two_view

    problem = problem_from_model(s.name, s.model, s.config, s.camera)
    result = degree(s.model, s.config)
    assert (problem.n_pairs, problem.degree) == (result.dim, result.degree)
    sc = two_view(problem, 5, seed=7)
    for b in range(5):
        m = [
            sc.X[b, c.row - 1, c.col - 1] * float(np.prod(sc.lam[b] ** np.array(c.alpha)))
            for c in problem.coordinates
        ]
        for g in problem.generators:
            terms = [float(c) * float(np.prod(np.power(m, e))) for c, e in g]
            assert abs(sum(terms)) <= 1e-9 * sum(abs(t) for t in terms), (s.name, g[:2])


def test_a_problem_is_its_own_match_and_a_changed_one_is_not() -> None:
    """mismatch is "" for the problem it would make, names the field that differs, and
    cannot tell (None) for a model that is not built in and not given."""
    from dataclasses import replace

    from tropdeg.solvers.builtin import spec

    s = spec("Fl")
    problem = problem_from_model(s.name, s.model, s.config, s.camera)
    assert mismatch(problem) == ""
    assert "degree" in str(mismatch(replace(problem, degree=problem.degree + 1)))
    assert "generators" in str(mismatch(replace(problem, generators=problem.generators[::-1])))
    assert mismatch(replace(problem, model="mine.json")) is None


def test_a_resealed_template_with_one_changed_coefficient_is_refused(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Issue 18: one generator coefficient changed and the checksum recomputed gave "11 real
    of 23" without the true f.  The generators are recomputed from the model and
    configuration the file names, and must be the same."""
    from tropdeg.solvers import Solver

    def doctor(data):  # type: ignore[no-untyped-def]
        c = Fraction(data["problem"]["generators"][3][0][0])
        data["problem"]["generators"][3][0][0] = str(c + 1)

    path = _forged(tmp_path, "fEl", doctor)
    load_template(path)  # structurally sound: only the tie to its problem can catch it
    with pytest.raises(SolverError, match="generators are not the equations"):
        Solver.from_file(path)


def test_a_template_whose_camera_does_not_fit_its_coordinates_is_refused(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Issue 18: a template claiming 20 right-camera parameters for a one-parameter problem
    printed "23 real of 23"."""
    from tropdeg.solvers import Solver

    def doctor(data):  # type: ignore[no-untyped-def]
        data["problem"]["camera"]["right_params"] = [0] * 20

    with pytest.raises(SolverError, match="camera are not those of the model"):
        Solver.from_file(_forged(tmp_path, "fEl", doctor))


def test_a_resealed_template_with_other_rows_is_refused(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Rows that still fit every structural check, but are not the template's: the template
    must solve its own equations on random instances."""
    from tropdeg.solvers import Solver

    def doctor(data):  # type: ignore[no-untyped-def]
        gens = len(data["problem"]["generators"])
        data["rows"][5][0] = (data["rows"][5][0] + 1) % gens

    path = _forged(tmp_path, "Efl", doctor)
    with pytest.raises(SolverError, match="does not solve its own equations"):
        Solver.from_file(path)


def test_a_resealed_redundant_template_that_solves_one_instance_is_refused(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Fl's 28×39 (a redundant solving set, 29 monomials for 16 solutions) with the
    multiplier of one row changed still solves the first random instance of the self-check,
    but not the second, and finds the truth on about 11 % of scenes: every instance must
    pass.  Changing the first row's multiplier instead leaves a template that solves like the
    shipped one (the same accuracy on 1,000 scenes): accepted."""
    from tropdeg.solvers import Solver

    def shift(row):  # type: ignore[no-untyped-def]
        def doctor(data):  # type: ignore[no-untyped-def]
            gen, mu = data["rows"][row]
            data["rows"][row] = [gen, [mu[0] + 1, *mu[1:]]]

        return doctor

    with pytest.raises(SolverError, match="does not solve its own equations"):
        Solver.from_file(_forged(tmp_path, "Fl", shift(3)))
    Solver.from_file(_forged(tmp_path, "Fl", shift(0)))


def test_a_template_of_a_user_model_is_checked_against_the_model_given(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A template naming a model that is not built in: its equations are taken on trust
    (``checked`` False) unless the user gives the model, never a path from the file."""
    from tropdeg.models.model import builtin_model
    from tropdeg.solvers import Solver

    def doctor(data):  # type: ignore[no-untyped-def]
        data["problem"]["model"] = "/etc/passwd"

    path = _forged(tmp_path, "fEf", doctor)
    assert Solver.from_file(path).checked is False
    with pytest.raises(SolverError, match="camera are not those of the model"):
        Solver.from_file(path, model=builtin_model("G"))  # a user model has no f

    def doctor_f(data):  # type: ignore[no-untyped-def]
        data["problem"]["model"] = "my_fundamental.json"

    path = _forged(tmp_path, "F", doctor_f)
    assert Solver.from_file(path, model=builtin_model("F")).checked is True
    with pytest.raises(SolverError, match=r"not those of the model|not the equations"):
        Solver.from_file(path, model=builtin_model("E"))
