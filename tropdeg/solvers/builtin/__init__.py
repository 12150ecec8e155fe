"""The built-in minimal solvers, one home each: ``<name>.py`` (its :data:`SPEC`,
:class:`~tropdeg.solvers.builtin.spec.BuiltinSpec`) and ``<name>.json`` (its template).

All are made by the same generator (``scripts/build_solvers.py``); the shipped templates are
trusted, as the shipped fans are, and the tests check each against its problem.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import Any

from tropdeg.errors import SolverError
from tropdeg.solvers.builtin import Efl, El, F, Fl, Fl1l2, fEf, fEfl, fEl
from tropdeg.solvers.builtin.spec import BuiltinSpec

__all__ = ["BUILTIN", "BuiltinSpec", "builtin_names", "builtin_solver", "spec", "template_path"]

HOME = Path(__file__).parent

BUILTIN: tuple[BuiltinSpec, ...] = (
    fEl.SPEC,
    Fl.SPEC,
    Fl1l2.SPEC,
    El.SPEC,
    Efl.SPEC,
    fEf.SPEC,
    fEfl.SPEC,
    F.SPEC,
)

_BY_NAME = {s.name: s for s in BUILTIN}


def builtin_names() -> tuple[str, ...]:
    return tuple(s.name for s in BUILTIN)


def spec(name: str) -> BuiltinSpec:
    if name not in _BY_NAME:
        raise SolverError(
            f"unknown built-in solver {name!r}; choose one of {', '.join(builtin_names())}"
        )
    return _BY_NAME[name]


def template_path(name: str, complete: bool = False) -> Path:
    """The shipped template of the built-in solver ``name``, beside its module; with
    ``complete``, its complete template (:attr:`BuiltinSpec.complete`)."""
    s = spec(name)
    if complete and s.complete is None:
        raise SolverError(f"the built-in solver {name} has no complete template")
    return HOME / (f"{s.name}_complete.json" if complete else f"{s.name}.json")


@cache
def builtin_solver(name: str) -> Any:
    """The built-in solver ``name`` (one of :func:`builtin_names`), from its template, with
    its complete template if it has one (:attr:`BuiltinSpec.complete`)."""
    from tropdeg.solvers.solver import Solver
    from tropdeg.solvers.template import load_template

    paths = [template_path(name)]
    if spec(name).complete is not None:
        paths.append(template_path(name, complete=True))
    for path in paths:
        if not path.exists():
            raise SolverError(
                f"the template {path.name} of {name} is not shipped in this installation; "
                "build it with scripts/build_solvers.py"
            )
    # shipped with tropdeg: trusted, as its fans are
    complete = Solver(load_template(paths[1])) if len(paths) > 1 else None
    return Solver(load_template(paths[0]), complete=complete)
