"""What a built-in solver is: its problem, its camera, its scenes and the published sizes.

Each built-in solver has one home, ``tropdeg/solvers/builtin/<name>.py``: a module whose
docstring states the problem and whose :data:`SPEC` says which model of
:mod:`tropdeg.models` (named as in the README's Errata) with which configuration of
``tropdeg config radial``, which camera cuts L, how the generator built the template beside
it (``<name>.json``, rebuilt by ``scripts/build_solvers.py``), on which scenes it is tested
and measured, and the template sizes published for the same problem.  The rest — the
minimal number of pairs (dim X_[u]), the number of solutions (deg X_[u]), how f and λ are
read off a solution (the camera: formula (27), Lemma 5.1, the ratios of duplicated
coordinates) — follows from the template's problem.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from tropdeg.solvers.problem import Camera

__all__ = ["SCENE_KINDS", "BuiltinSpec"]

SCENE_KINDS = ("two-view", "section-5.2")
"""``two-view``: :func:`tropdeg.solvers.scenes.two_view` for the solver's camera;
``section-5.2``: also the scenarios of Section 5.2 (:mod:`tropdeg.experiments.scenes`)."""


@dataclass(frozen=True)
class BuiltinSpec:
    """A built-in solver (module docstring).

    ``build``: the options of :func:`tropdeg.solvers.generator.build_template` that made the
    shipped template (the formulation, the basis, the actions, the time budget);
    ``published``: sizes of other generators for the same problem ({"paper": "103×126",
    "autogen": "32×50", "martyushev": "19×39"}).  ``complete``: for a template that finds
    the truth but may lose other real solutions (one chosen for solving, not for counting),
    the options that built its *complete* template, ``<name>_complete.json``, which
    :meth:`~tropdeg.solvers.solver.Solver.solve_batch_complete` solves where the solutions
    of the first are not certified complete (:func:`~tropdeg.solvers.solver.certified`):
    the real-root statistics need every real solution.
    """

    name: str
    model: str
    config: dict[str, Any] | None
    camera: Camera
    description: str
    scenes: str = "two-view"
    build: dict[str, Any] = field(default_factory=dict)
    published: dict[str, str] = field(default_factory=dict)
    complete: dict[str, Any] | None = None

    @property
    def paper(self) -> str:
        return self.published.get("paper", "")

    @property
    def autogen(self) -> str:
        return self.published.get("autogen", "")

    @property
    def martyushev(self) -> str:
        return self.published.get("martyushev", "")
