"""trop(X) for a model: read from the shipped cache, the user cache, or computed with gfan.

A :class:`TropicalVariety` bundles what the degree engine needs about X: the model, its fan in
the **min** convention (converted once, here, from gfan's max convention), the lattice of the
torus stabiliser (for δ, :mod:`tropdeg.models.torus`) and the provenance of the cached fan.

* Built-in models F, E, G, Gp, Gpp read ``fans/<name>.json.gz`` (regenerate with
  ``scripts/compute_fans.py``).  P8 is the whole space.
* A user model (a JSON ideal file) is looked up in the user cache by the hash of its ideal,
  and computed with gfan on first use: ``_tropicalhypersurface`` for one equation, otherwise
  ``_tropicalstartingcone`` followed by ``_tropicaltraverse``.
"""

from __future__ import annotations

import datetime as dt
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

from tropdeg.errors import CacheError, ModelError
from tropdeg.lattice import IntMatrix
from tropdeg.models.model import Model, builtin_model, is_builtin, load_model
from tropdeg.models.torus import stabilizer_of_model
from tropdeg.tropical import cache as fan_cache
from tropdeg.tropical.fan import Convention, Fan

Progress = Callable[[str], None]


@dataclass(frozen=True)
class TropicalVariety:
    """trop(X) in the min convention, with the torus stabiliser lattice and provenance."""

    model: Model
    fan: Fan
    stabilizer: IntMatrix
    provenance: dict[str, Any]
    summary: dict[str, Any]
    source: str  # where the fan came from: a cache path or "computed"


def resolve_model(spec: str | Path | Model) -> Model:
    """A Model from a built-in name, a path to a JSON ideal file, or a Model."""
    if isinstance(spec, Model):
        return spec
    return load_model(spec)


def tropical_variety(spec: str | Path | Model, progress: Progress | None = None) -> TropicalVariety:
    """trop(X) for a model spec; computes and caches a user model's fan on first use."""
    model = resolve_model(spec)
    if model.name == "P8" and not model.equations:
        return _whole_space(model)
    if is_builtin(model):
        return _load_builtin(model.name)
    path = fan_cache.user_fan_path(model.ideal_hash())
    if not path.exists():
        _compute_user_fan(model, path, progress)
    return _from_record(model, fan_cache.read_fan(path))


@dataclass(frozen=True)
class FanDescription:
    """What ``tropdeg fan`` prints: the Table 4 summary and provenance of a cached trop(X)."""

    model: Model
    summary: dict[str, Any]
    provenance: dict[str, Any]
    source: str


def describe(spec: str | Path | Model, progress: Progress | None = None) -> FanDescription:
    """The summary and provenance of trop(X), read from the cache header (fast)."""
    model = resolve_model(spec)
    if model.name == "P8" and not model.equations:
        v = _whole_space(model)
        return FanDescription(model, v.summary, v.provenance, v.source)
    if is_builtin(model):
        path = fan_cache.builtin_fan_path(model.name)
        if not path.exists():
            raise _missing_builtin(path)
    else:
        path = fan_cache.user_fan_path(model.ideal_hash())
        if not path.exists():
            _compute_user_fan(model, path, progress)
    header = fan_cache.read_header(path)
    return FanDescription(model, header.get("summary", {}), header["provenance"], str(path))


def _missing_builtin(path: Path) -> CacheError:
    return CacheError(
        f"the shipped fan {path} is missing; reinstall tropdeg or regenerate it with "
        "scripts/compute_fans.py"
    )


@cache
def _load_builtin(name: str) -> TropicalVariety:
    path = fan_cache.builtin_fan_path(name)
    if not path.exists():
        raise _missing_builtin(path)
    return _from_record(builtin_model(name), fan_cache.read_fan(path))


def _from_record(model: Model, record: fan_cache.FanRecord) -> TropicalVariety:
    stabilizer = record.stabilizer
    if stabilizer is None:
        stabilizer = stabilizer_of_model(model)
    if record.fan.ambient_dim != len(model.variables):
        raise CacheError(
            f"fan cache file {record.path} has ambient dimension {record.fan.ambient_dim}, "
            f"but model {model.name!r} has {len(model.variables)} variables"
        )
    return TropicalVariety(
        model=model,
        fan=record.fan.in_convention(Convention.MIN),
        stabilizer=stabilizer,
        provenance=record.provenance,
        summary=record.summary,
        source=str(record.path),
    )


def _whole_space(model: Model) -> TropicalVariety:
    n = len(model.variables)
    identity = tuple(tuple(int(i == j) for j in range(n)) for i in range(n))
    fan = Fan.create(n, [], identity, [()], [1], Convention.MIN)
    return TropicalVariety(
        model=model,
        fan=fan,
        stabilizer=(),
        provenance={"source": "trop(P^n) = R^{n+1}, no computation"},
        summary=fan.summary(),
        source="trivial",
    )


def _compute_user_fan(model: Model, path: Path, progress: Progress | None) -> None:
    """Compute trop(X) of a user model with gfan and cache it (atomically) at ``path``."""
    from tropdeg.backends import gfan

    polys = model.sympy_polys()
    if not polys:
        raise ModelError(f"model {model.name!r} has no equations; use the model P8 for P^n")
    import sympy

    checks: dict[str, str] = {}
    if len(polys) == 1:
        factors = sympy.factor_list(polys[0].as_expr())[1]
        if len(factors) != 1 or factors[0][1] != 1:
            raise ModelError(
                f"model {model.name!r}: the equation is not irreducible over Q "
                f"({len(factors)} distinct factors); give one irreducible factor per model"
            )
        checks["prime"] = "irreducible over Q (sympy factor_list)"
    else:
        checks["prime"] = "not checked: gfan cannot decide primeness; check it in Macaulay2"
    gfan.find_gfan()  # a missing gfan is reported before any work starts
    n = len(model.variables)
    ideal = gfan.to_gfan_polys(model.equations, model.variables)
    say = progress or (lambda _msg: None)
    runs = []
    if len(polys) == 1:
        say("gfan _tropicalhypersurface ...")
        runs.append(gfan.tropical_hypersurface(n, ideal))
    else:
        say("gfan _tropicalstartingcone ... (this can take long for large ideals)")
        start = gfan.run_timed(["_tropicalstartingcone"], f"{gfan.gfan_ring(n)}\n{ideal}\n")
        runs.append(start)
        say(f"  found a starting cone in {start.seconds:.1f} s; gfan _tropicaltraverse ...")
        runs.append(gfan.tropical_traverse(start.output, progress=say))
    text = runs[-1].output
    if gfan.polymake_int(text, "PURE") != 1:
        raise ModelError(
            f"model {model.name!r}: its tropical variety is not pure, so the ideal is not "
            "prime; give the ideal of one irreducible component"
        )
    checks["pure"] = "yes (gfan PURE 1)"
    fan = Fan.from_gfan_text(text, Convention.MAX)
    say(f"  {len(fan.maximal_cones)} maximal cones; checking balancing and caching ...")
    provenance = {
        "model": model.name,
        "gfan_version": gfan.version(),
        "commands": [r.command_line for r in runs],
        "seconds": [round(r.seconds, 3) for r in runs],
        "input_ideal": list(model.equations),
        "variables": list(model.variables),
        "ideal_hash": model.ideal_hash(),
        "symmetry_generators": [],
        "checks": checks,
        "date": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
    }
    fan_cache.write_fan(path, fan, provenance, stabilizer=stabilizer_of_model(model))
