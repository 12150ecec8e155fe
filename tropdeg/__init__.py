"""tropdeg: tropical and polyhedral degrees of distortion varieties.

The distortion variety X_[u] of a projective variety X ⊂ P^n duplicates each coordinate x_i and
multiplies the copies by monomials λ^a, a ∈ u_i, in distortion parameters λ (Kileel, Kukelova,
Pajdla, Sturmfels, *Distortion varieties*, FoCM 2018).  Its degree is the number of complex
solutions of the minimal problem of a camera model with lens distortion.

>>> import tropdeg
>>> tropdeg.degree("F", tropdeg.radial(1, 1, shared=True)).degree
16
"""

from tropdeg.config import Configuration, load_configuration, parse_configuration, radial
from tropdeg.degree import DegreeResult, degree
from tropdeg.errors import TropdegError
from tropdeg.models import Model, builtin_model, load_model
from tropdeg.variety import TropicalVariety, tropical_variety

__version__ = "0.1.0"


def __getattr__(name: str) -> object:
    """``tropdeg.landscape`` and ``tropdeg.chow_polytope``, imported on first use."""
    if name in ("landscape", "chow_polytope"):
        from tropdeg import chambers

        return getattr(chambers, name)
    raise AttributeError(f"module 'tropdeg' has no attribute {name!r}")


__all__ = [
    "Configuration",
    "DegreeResult",
    "Model",
    "TropdegError",
    "TropicalVariety",
    "__version__",
    "builtin_model",
    "chow_polytope",
    "degree",
    "landscape",
    "load_configuration",
    "load_model",
    "parse_configuration",
    "radial",
    "tropical_variety",
]
