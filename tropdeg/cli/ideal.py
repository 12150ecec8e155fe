"""The ``ideal`` command: I(X) and I(X_[u]) (Theorem 3.10, Proposition 4.2).

The library is imported inside the run functions, so that ``tropdeg --help`` stays fast.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path
from typing import Any

from tropdeg.cli.common import add_limits, add_model, apply_limits, command, emit
from tropdeg.errors import MethodError

EPILOG_IDEAL = """examples:
  tropdeg ideal --model F --u examples/table1_u.json          # Example 1.1
  tropdeg ideal --model Gp --u examples/table1_v.json --mingens
  tropdeg ideal --model E --u examples/table2.json --out E_t2.json
  tropdeg ideal --model Gp
  tropdeg ideal --model my_model.json --json
  tropdeg ideal --model examples/p4pfr.json --components   # one component: X is irreducible
"""


def register(sub: Any, common: argparse.ArgumentParser) -> None:
    p = command(
        sub,
        common,
        "ideal",
        help="the generators of the ideal of X",
        epilog=EPILOG_IDEAL,
        description="Print the generators of I(X), or of I(X_[u]) by Theorem 3.10, by degree.",
    )
    add_model(p)
    p.add_argument(
        "--u",
        metavar="FILE",
        type=Path,
        help="distortion configuration: print the generators of I(X_[u]) instead "
        "(Theorem 3.10; several parameters by Proposition 4.2)",
    )
    p.add_argument(
        "--out",
        metavar="FILE",
        type=Path,
        help="write I(X_[u]) as a model file, usable as --model / --ideal",
    )
    p.add_argument(
        "--mingens",
        action="store_true",
        help="also count the minimal generators per degree (Macaulay2)",
    )
    p.add_argument(
        "--components",
        action="store_true",
        help="also list the minimal primes of the ideal over QQ, their dimensions and degrees "
        "(Macaulay2 decompose): tropdeg's degree counts every component of top dimension",
    )
    p.add_argument("--json", action="store_true", help="print the generators as JSON")
    add_limits(p)
    p.set_defaults(run=cmd_ideal)


def cmd_ideal(args: argparse.Namespace) -> int:
    apply_limits(args)
    from tropdeg.jsonio import check_output, write_output
    from tropdeg.models.config import load_configuration
    from tropdeg.tropical.variety import resolve_model

    model = resolve_model(args.model)
    if args.u is None:
        if args.mingens:
            raise MethodError("--mingens needs --u (the generators of I(X) are printed as given)")
        if args.out is not None:
            raise MethodError("--out writes the ideal of X_[u] as a model file; give --u")
        by_degree: dict[int, list[str]] = defaultdict(list)
        for eq, poly in zip(model.equations, model.sympy_polys(), strict=True):
            by_degree[poly.total_degree()].append(eq)
        data: dict[str, Any] = {
            "model": model.name,
            "variables": list(model.variables),
            "generators": {str(d): gens for d, gens in sorted(by_degree.items())},
        }
        title = f"ideal of {model.name} in {', '.join(model.variables)}"
        groups = sorted(by_degree.items())
    else:
        from tropdeg.algebra import ideals

        config = load_configuration(args.u, model.variables)
        if args.out is not None:
            check_output(args.out, "model file")
        if config.is_one_parameter_initial_segments():
            ideal = ideals.ideal_of_distortion(model, config)
            how = "Theorem 3.10"
        else:
            ideal = ideals.iterated_ideal(model, config)
            how = "Theorem 3.10 iterated by Proposition 4.2"
        data = ideal.to_json()
        if args.mingens:
            data["minimal_generators"] = {
                str(d): k for d, k in ideals.minimal_generator_counts(ideal).items()
            }
        groups = [(d, list(gs)) for d, gs in ideal.by_degree().items()]
        title = (
            f"ideal of {model.name}_[u] for {args.u} ({how}), "
            f"in {len(ideal.variables)} variables: {', '.join(ideal.variables)}"
        )
        if args.out is not None:
            document = {
                "name": f"{model.name}_[u]",
                "variables": list(ideal.variables),
                "equations": list(ideal.generators),
                "dim": ideal.dim,
                "description": f"{title}; labels: {', '.join(ideal.labels)}",
                "provenance": ideal.provenance,
            }
            write_output(args.out, json.dumps(document, indent=1) + "\n", "model file")
    if args.components:
        from tropdeg.algebra import ideals as ideal_tools

        names = list(data["variables"])
        gens = [g for _, gs in groups for g in gs]
        found = ideal_tools.components(names, gens, timeout=None)
        data["components"] = [{"dim": c.dim, "degree": c.degree} for c in found]
    lines = [title]
    for d, gens in groups:
        lines.append(f"degree {d}: {len(gens)} generator{'s' if len(gens) != 1 else ''}")
        if args.out is None:
            lines.extend(f"  {g}" for g in gens)
    if "minimal_generators" in data:
        counts = ", ".join(f"{k} of degree {d}" for d, k in data["minimal_generators"].items())
        lines.append(f"minimal generators (Macaulay2): {counts}")
    if "components" in data:
        comps = data["components"]
        shown = "; ".join(f"dim {c['dim']}, degree {c['degree']}" for c in comps)
        lines.append(f"components (minimal primes over QQ, Macaulay2): {shown}")
        top = [c for c in comps if c["dim"] == comps[0]["dim"]] if comps else []
        if len(top) > 1:
            lines.append(
                f"warning: {len(top)} components of top dimension {top[0]['dim']}: tropdeg's "
                f"degree is their sum, {sum(c['degree'] for c in top)}; if the variety meant is "
                "one of them, add equations that cut it alone (a saturation) to the model file"
            )
    if args.out is not None:
        lines.append(f"wrote {args.out} (a model file: tropdeg fan --ideal {args.out})")
    emit(args, data, lines)
    return 0
