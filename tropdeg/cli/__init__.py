"""The ``tropdeg`` command line: a thin layer that parses, calls the library and renders.

Errors caused by input or environment are one line on stderr with exit status 2; ``--debug``
shows the traceback instead.
"""

from __future__ import annotations

import argparse
import json
import sys
import traceback
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tropdeg import __version__
from tropdeg.config import load_configuration, radial
from tropdeg.degree import METHODS, DegreeResult, degree
from tropdeg.errors import ConfigError, MethodError, TropdegError
from tropdeg.jsonio import check_output, read_json, write_output
from tropdeg.variety import describe, resolve_model, tropical_variety

CAMERA_MODELS_HELP = (
    "F, E, G, Gp (G'), Gpp (G''), P8, or a path to a JSON ideal file "
    '{"name": ..., "variables": [...], "equations": [...]}'
)

EPILOG_DEGREE = """examples:
  tropdeg degree --model E --u examples/table1_u.json
  tropdeg degree --model G --u examples/table3.json --json
  tropdeg degree --model F                  # no distortion: deg X
  tropdeg degree --model Gp --u examples/table1_v.json --method all
  tropdeg degree --model my_model.json --u config.json --certificate cert.json
"""

EPILOG_CHECK = """examples:
  tropdeg degree --model E --u examples/table2.json --certificate cert.json
  tropdeg check cert.json

The check cannot see whether a term is missing (the engine's completeness) and takes delta
from the certificate.  Where a cached fan has the model's ideal hash, the cones and their
multiplicities are compared with it; otherwise they are taken from the certificate.
"""

EPILOG_FAN = """examples:
  tropdeg fan --model E
  tropdeg fan --model Gp --json
  tropdeg fan --ideal my_model.json         # computed with gfan on first use, then cached
"""

EPILOG_CONFIG = """examples:
  tropdeg config radial --left 1 --right 1 --shared   # Table 1's u
  tropdeg config radial --left 0 --right 1            # Table 1's v
  tropdeg config radial --left 2 --right 2 --out table3.json
  tropdeg config show examples/table2.json --model E
"""

EPILOG_CHOW = """examples:
  tropdeg chow --model E
  tropdeg chow --model Gp --u examples/table1_v.json    # the face that u selects
  tropdeg chow --model F --json
"""

EPILOG_LANDSCAPE = """examples:
  tropdeg landscape --model G --family examples/family_cameras.json --p 0:10 --q 0:10
  tropdeg landscape --model F --family fam.json --p 0:6 --method chow --json

A family is a configuration whose exponents are affine in p and q, e.g.
  {"u": {"x13": "p", "x23": "p", "x31": "q", "x32": "q", "x33": "p+q"}}
  {"parameters": ["l1", "l2"], "sets": {"x33": [[0, 0], ["p", "q"]]}}
"""

EPILOG_IDEAL = """examples:
  tropdeg ideal --model F --u examples/table1_u.json          # Example 1.1
  tropdeg ideal --model Gp --u examples/table1_v.json --mingens
  tropdeg ideal --model E --u examples/table2.json --out E_t2.json
  tropdeg ideal --model Gp
  tropdeg ideal --model my_model.json --json
"""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tropdeg",
        description=(
            "Degrees of distortion varieties X_[u] of camera models, computed tropically "
            "(Kileel-Kukelova-Pajdla-Sturmfels, Distortion varieties, FoCM 2018)."
        ),
        epilog="example:\n  tropdeg degree --model E --u examples/table1_u.json",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"tropdeg {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = _command(
        sub,
        "degree",
        help="degree and dimension of X_[u]",
        epilog=EPILOG_DEGREE,
        description="Compute deg X_[u] by stable intersection (Theorem 4.4).",
    )
    _add_model(p)
    p.add_argument(
        "--u",
        metavar="FILE",
        type=Path,
        help="distortion configuration (JSON); omit for no distortion",
    )
    p.add_argument(
        "--method", choices=METHODS, default="tropical", help="degree method (default: tropical)"
    )
    p.add_argument(
        "--seeds",
        metavar="S",
        type=int,
        nargs="+",
        default=[1],
        help="seeds of the translates ξ; one finished count is certified generic, and more "
        "seeds are independent checks that must agree (default: 1)",
    )
    p.add_argument(
        "--certificate",
        metavar="OUT",
        type=Path,
        help="write the contributing (cone, T, m, |det|) terms and ξ as JSON",
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(run=cmd_degree)

    p = _command(
        sub,
        "check",
        help="verify a certificate of tropdeg degree term by term, without the engine",
        epilog=EPILOG_CHECK,
        description=(
            "Recompute every term (cone, T, m, |det|) of a certificate from its own data, in "
            "exact arithmetic: the lattice basis, |det A[T]|, the tie set T and the relative "
            "interior (support hyperplanes by Normaliz); then the sum and the division by δ. "
            "Exit status 0 if everything verifies, 1 if a term does not."
        ),
    )
    p.add_argument("certificate", type=Path, help="a file written by degree --certificate")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(run=cmd_check)

    p = _command(
        sub,
        "fan",
        help="summary of the tropical variety trop(X)",
        epilog=EPILOG_FAN,
        description="Print Table 4's numbers (in R^n/R1) and the provenance of trop(X).",
    )
    group = p.add_mutually_exclusive_group(required=True)
    group.add_argument("--model", help=CAMERA_MODELS_HELP)
    group.add_argument("--ideal", metavar="FILE", type=Path, help="a user model's JSON file")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(run=cmd_fan)

    p = _command(
        sub,
        "config",
        help="build or check distortion configurations",
        epilog=EPILOG_CONFIG,
        description="Build configurations from camera models, or validate a file.",
    )
    csub = p.add_subparsers(dest="config_command", metavar="ACTION", required=True)
    q = csub.add_parser(
        "radial",
        help="the division model's configuration (equations (5), (21), (22))",
        epilog=EPILOG_CONFIG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    q.add_argument(
        "--left",
        type=int,
        required=True,
        metavar="K",
        help="distortion terms of the left camera (U2, rows of x)",
    )
    q.add_argument(
        "--right",
        type=int,
        required=True,
        metavar="K",
        help="distortion terms of the right camera (U1, columns of x)",
    )
    q.add_argument(
        "--shared", action="store_true", help="one set of parameters for both cameras (Table 1's u)"
    )
    q.add_argument("--out", type=Path, metavar="FILE", help="write the JSON here")
    q.set_defaults(run=cmd_config_radial)
    q = _command(
        csub,
        "show",
        help="validate a configuration file and print it",
        epilog=EPILOG_CONFIG,
    )
    q.add_argument("file", type=Path)
    _add_model(q)
    q.add_argument("--json", action="store_true", help="print the canonical JSON")
    q.set_defaults(run=cmd_config_show)

    p = _command(
        sub,
        "chow",
        help="the Chow polytope Ch(X) and its completeness certificate",
        epilog=EPILOG_CHOW,
        description="Ch(X) from the cache: deg X_[u] = max over Ch(X) of u·w (Theorem 3.2).",
    )
    _add_model(p)
    p.add_argument(
        "--u",
        metavar="FILE",
        type=Path,
        help="a one-parameter configuration of initial segments: print its degree (the "
        "support function) and the vertices of Ch(X) that attain it",
    )
    p.add_argument("--json", action="store_true", help="print the polytope as JSON")
    p.set_defaults(run=cmd_chow)

    p = _command(
        sub,
        "landscape",
        help="the degree over a family of configurations, split into linear pieces",
        epilog=EPILOG_LANDSCAPE,
        description="Degree chambers (Theorem 3.2, Corollary 4.5) over a grid of (p, q).",
    )
    _add_model(p)
    p.add_argument(
        "--family",
        metavar="FILE",
        type=Path,
        required=True,
        help="JSON configuration with exponents affine in p and q",
    )
    p.add_argument("--p", metavar="A:B", required=True, help="p ranges over A..B (inclusive)")
    p.add_argument("--q", metavar="A:B", default="0:0", help="q ranges over A..B (default 0:0)")
    p.add_argument(
        "--method",
        choices=("tropical", "chow", "support"),
        default="tropical",
        help="how each degree is computed (support: the cached Chow polytope)",
    )
    p.add_argument("--workers", type=int, help="processes for the sweep (default: all cores)")
    p.add_argument("--json", action="store_true", help="print the pieces as JSON")
    p.set_defaults(run=cmd_landscape)

    p = _command(
        sub,
        "ideal",
        help="the generators of the ideal of X",
        epilog=EPILOG_IDEAL,
        description="Print the generators of I(X), or of I(X_[u]) by Theorem 3.10, by degree.",
    )
    _add_model(p)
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
    p.add_argument("--json", action="store_true", help="print the generators as JSON")
    p.set_defaults(run=cmd_ideal)
    return parser


def _command(sub: Any, name: str, **kwargs: Any) -> argparse.ArgumentParser:
    """A subcommand whose help keeps the examples' line breaks."""
    parser: argparse.ArgumentParser = sub.add_parser(
        name, formatter_class=argparse.RawDescriptionHelpFormatter, **kwargs
    )
    return parser


def _add_model(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", required=True, help=CAMERA_MODELS_HELP)


def _emit(args: argparse.Namespace, data: dict[str, Any], lines: Sequence[str]) -> None:
    if getattr(args, "json", False):
        print(json.dumps(data, indent=2))
    else:
        print("\n".join(lines))


def _progress(done: int, total: int) -> None:
    """Progress of a stable intersection: faces of trop(X) done, by dimension."""
    if sys.stderr.isatty():
        end = "\n" if done == total else "\r"
        print(f"  intersecting: {done}/{total}", end=end, file=sys.stderr, flush=True)


def cmd_degree(args: argparse.Namespace) -> int:
    if args.certificate is not None:
        if args.method not in ("tropical", "all"):
            raise MethodError(
                f"--certificate lists the stable-intersection terms, which --method {args.method}"
                " does not compute; use --method tropical or all"
            )
        check_output(args.certificate, "certificate")
    variety = tropical_variety(args.model, progress=_say)
    config = load_configuration(args.u, variety.model.variables) if args.u is not None else None
    result = degree(
        variety.model, config, method=args.method, seeds=tuple(args.seeds), progress=_progress
    )
    if args.certificate is not None:
        write_output(
            args.certificate, json.dumps(result.certificate(), indent=1) + "\n", "certificate"
        )
    data = result.to_json()
    data["config"] = str(args.u) if args.u is not None else None
    bound = result.bound_rule
    if result.bound is not None:
        attained = "attained" if result.bound == result.degree else "not attained"
        bound = f"{result.bound} ({attained}; {result.bound_rule})"
    lines = [
        f"model       {result.model}",
        f"config      {args.u if args.u is not None else 'none (no distortion)'}",
        f"dimension   {result.dim}",
        f"ambient     P^{result.ambient}",
        f"degree      {result.degree}",
        f"Prop. 3.1   {bound}",
        f"delta       {result.delta} (degree of X x (C*)^r -> X_[u]; raw count {result.raw})",
        f"method      {_describe_method(result)}",
        f"time        {result.seconds:.3f} s",
    ]
    if result.chow_point:
        lines.append(f"Chow point  {list(result.chow_point)} (the vertex of Ch(X) that u selects)")
    for part in result.parts:
        lines.append(f"  {part.method:<9} degree {part.degree} in {part.seconds:.3f} s")
    _emit(args, data, lines)
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    from tropdeg.certificate import cached_fan, check
    from tropdeg.errors import CertificateError

    document = read_json(args.certificate, "certificate", CertificateError)
    found = cached_fan(document)
    verified = check(document, *found) if found else check(document)
    data = {"certificate": str(args.certificate), "verified": True, **vars(verified)}
    params = verified.configuration.get("parameters", [])
    lines = [
        f"certificate {args.certificate}",
        f"model       {verified.model}, configuration in {len(params)} parameter(s) "
        f"{', '.join(params)}",
        f"verified    {verified.terms} terms over {verified.counts} translate(s), "
        f"{verified.cones} cones: lattice bases, |det A[T]|, tie sets, relative interiors",
        "cones       "
        + (
            f"equal to those of trop(X) in {verified.fan}, with their multiplicities"
            if verified.fan
            else "not compared with trop(X): no cached fan has this ideal's hash"
        ),
        f"degree      {verified.degree} = raw count {verified.raw} / delta {verified.delta}",
        "not checked the completeness of the terms and delta",
    ]
    _emit(args, data, lines)
    return 0


def _describe_method(result: DegreeResult) -> str:
    if result.method == "tropical":
        if len(result.counts) == 1:
            return "tropical: stable intersection, one translate (certified generic)"
        return f"tropical: stable intersection, {len(result.counts)} independent translates agree"
    if result.method == "chow":
        return "chow: Theorem 3.2, u · Chow point of in_{-u}(X)"
    if result.method == "section":
        return "section: random linear section over two finite fields (Macaulay2), counts agree"
    return f"all: {', '.join(p.method for p in result.parts)} agree"


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def cmd_fan(args: argparse.Namespace) -> int:
    spec = args.model if args.model is not None else args.ideal
    variety = describe(spec, progress=_say)
    s = dict(variety.summary)
    prov = variety.provenance
    data = {"model": variety.model.name, "source": variety.source, **s, "provenance": prov}
    mults = ", ".join(f"{k}: {v}" for k, v in s.get("multiplicities", {}).items())
    pointed = s.get("dim", 0) - s.get("lineality_dim", 0)
    lines = [
        f"model          {variety.model.name}",
        f"ambient        R^{s.get('ambient_dim')}" + (" / R1" if s.get("modulo_ones") else ""),
        f"dimension      {s.get('dim')} (modulo lineality: {pointed})",
        f"lineality      {s.get('lineality_dim')}",
        f"f-vector       ({', '.join(map(str, s.get('f_vector', [])))})",
        f"maximal cones  {s.get('n_maximal_cones')}",
        f"multiplicities {mults}  (multiplicity: number of maximal cones)",
        f"convention     {s.get('convention')} (as computed by gfan)",
        f"source         {variety.source}",
    ]
    if prov.get("gfan_version"):
        lines.append(f"gfan           {prov.get('gfan_version')}, {prov.get('date', '')}")
    for cmd in prov.get("commands", []):
        lines.append(f"  command      {cmd}")
    if prov.get("checks"):
        for key, val in prov["checks"].items():
            lines.append(f"  check        {key}: {val}")
    _emit(args, data, lines)
    return 0


def cmd_config_radial(args: argparse.Namespace) -> int:
    if args.out is not None:
        check_output(args.out, "configuration file")
    cfg = radial(args.left, args.right, shared=args.shared)
    text = json.dumps(cfg.to_json(), indent=1) + "\n"
    if args.out is not None:
        write_output(args.out, text, "configuration file")
        print(f"wrote {args.out}: r = {cfg.r}, N = {cfg.N} ({cfg.N + 1} coordinates)")
    else:
        sys.stdout.write(text)
    return 0


def cmd_config_show(args: argparse.Namespace) -> int:
    model = resolve_model(args.model)
    cfg = load_configuration(args.file, model.variables)
    data = cfg.to_json()
    lines = [
        f"parameters  {', '.join(cfg.parameters) or '(none)'}  (r = {cfg.r})",
        f"ambient     P^{cfg.N}",
        f"coordinates {' '.join(cfg.distorted_names())}",
    ]
    _emit(args, data, lines)
    return 0


def cmd_chow(args: argparse.Namespace) -> int:
    from tropdeg.chambers import chow_polytope
    from tropdeg.chow import initial_segments

    model = resolve_model(args.model)
    poly = chow_polytope(model.name)
    data = poly.to_json()
    lines = [
        f"Chow polytope of {poly.model} in R^{len(poly.variables)} "
        f"(coordinate sum {poly.coordinate_sum} = deg X · (dim X + 1))",
        f"dimension   {poly.dim}",
        f"vertices    {len(poly.vertices)}",
        f"f-vector    ({', '.join(map(str, poly.f_vector))})",
        f"facets      {len(poly.facets)}, each confirmed by the vertex oracle "
        f"({len(poly.certificate)} certificate entries)",
        f"computed    {poly.provenance.get('date', '?')}, "
        f"{poly.provenance.get('oracle_calls', '?')} oracle calls",
    ]
    if args.u is not None:
        u = initial_segments(load_configuration(args.u, model.variables))
        best = poly.maximisers(u)
        data = {
            "model": poly.model,
            "u": list(u),
            "degree": poly.support(u),
            "maximisers": [list(v) for v in best],
        }
        lines = [
            f"deg {poly.model}_[u] = max over Ch(X) of u·w = {poly.support(u)}",
            f"attained at {len(best)} vertex(es) of Ch({poly.model}):",
        ]
        lines += [f"  {list(v)}" for v in best[:10]]
        if len(best) > 10:
            lines.append(f"  ... and {len(best) - 10} more")
    _emit(args, data, lines)
    return 0


def _interval(text: str, name: str) -> range:
    try:
        low, high = (int(x) for x in text.split(":"))
    except ValueError:
        raise ConfigError(f"--{name} {text!r}: give an integer interval like 0:10") from None
    if high < low:
        raise ConfigError(f"--{name} {text!r}: the interval is empty")
    return range(low, high + 1)


def cmd_landscape(args: argparse.Namespace) -> int:
    from tropdeg.chambers import landscape, parse_family

    model = resolve_model(args.model)
    family = parse_family(read_json(args.family, "family file", ConfigError), model.variables)
    grid = (_interval(args.p, "p"), _interval(args.q, "q"))
    result = landscape(model, family, grid, method=args.method, workers=args.workers)
    _emit(args, result.to_json(), [result.table()])
    return 0


def cmd_ideal(args: argparse.Namespace) -> int:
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
        from tropdeg import ideals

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
    lines = [title]
    for d, gens in groups:
        lines.append(f"degree {d}: {len(gens)} generator{'s' if len(gens) != 1 else ''}")
        if args.out is None:
            lines.extend(f"  {g}" for g in gens)
    if "minimal_generators" in data:
        counts = ", ".join(f"{k} of degree {d}" for d, k in data["minimal_generators"].items())
        lines.append(f"minimal generators (Macaulay2): {counts}")
    if args.out is not None:
        lines.append(f"wrote {args.out} (a model file: tropdeg fan --ideal {args.out})")
    _emit(args, data, lines)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code: int = args.run(args)
        return code
    except TropdegError as exc:
        if args.debug:
            raise
        print(f"tropdeg: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("tropdeg: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into head, say
        sys.stderr.close()
        return 0
    except Exception as exc:  # a bug: one line unless --debug
        if args.debug:
            traceback.print_exc()
            return 1
        print(
            f"tropdeg: internal error: {type(exc).__name__}: {exc} (rerun with --debug)",
            file=sys.stderr,
        )
        return 1
