"""The ``solver`` and ``solve`` commands: build, list and run minimal solvers (Section 5).

The library is imported inside the run functions, so that ``tropdeg --help`` stays fast.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any

from tropdeg.cli.common import (
    CAMERA_MODELS_HELP,
    add_timeout,
    apply_timeout,
    command,
    emit,
    printable,
)

EPILOG_BUILD = """examples:
  tropdeg solver build --model Gp --u examples/table1_v.json --out my_solver.json
  tropdeg solver build --model G --out shared_focal.json      # no distortion: X itself
  tropdeg solver build --model examples/det_abc.json --u examples/det_abc_Fl.json --out Fl_abc.json
  tropdeg solve --solver my_solver.json --points pairs.json
  tropdeg solver build --model examples/rank2_abc.json \\
      --problem examples/rank2_abc_problem.json --out F_abc.json
  tropdeg solve --solver F_abc.json --data data.json

A problem that is not two-view comes as a problem file (--problem, docs/problems.md): u, how
one datum cuts L, the number of data, forms that vanish at no true solution, what a solution
reads, and how to draw scenes from the model's parametrisation.

A user model names its variables as it likes; a model whose variables are not x11 ... x33
declares which is the entry (i, j) of the 3x3 matrix with the key "matrix" (the rows are
the left camera's), and the configuration names the model's variables.

The generator draws a random instance over Z/p, takes the quotient basis B from a Groebner
basis in Macaulay2 (|B| must be tropdeg's degree of X_[u]), and keeps the smallest stable
template over the action variables.
"""

EPILOG_LIST = """examples:
  tropdeg solver list
  tropdeg solver list --json
"""

EPILOG_EXPORT = """examples:
  tropdeg solver export fEl --out fEl.c
  tropdeg solver export my_solver.json --out my_solver.c --symbol my_solver
  cc -std=c99 -O2 -c fEl.c          # no tropdeg, Python or LAPACK needed; link with -lm

The file is one self-contained C99 solver: the template as static arrays and the whole
per-call solver of 'tropdeg solve' (checks, normalisation, elimination, eigenvectors,
refinement, finish).  Its header documents the functions, e.g. for fEl
  int tropdeg_fEl(const double pairs[7][2][2], double *solutions, int max_solutions);
which writes the real solutions (X, f, lambda: 11 doubles each) and returns their number,
or a negative code for bad input (NaN, repeated points, degenerate data).
"""

EPILOG_SOLVE = """examples:
  tropdeg solve --solver fEl --points pairs.json
  tropdeg solve --solver my_solver.json --points pairs.json --json

The points file is {"pairs": [[[u_left, v_left], [u_right, v_right]], ...]}, one pair per
correspondence (7 for fEl).  The left camera multiplies the rows of X, the right camera the
columns: for fEl (u_l, v_l, 1) X (u_r, v_r, 1 + l (u_r^2 + v_r^2))^T = 0 with
X = diag(1/f, 1/f, 1) E.  Only real solutions are printed; f is reported positive.
"""


def register(sub: Any, common: argparse.ArgumentParser) -> None:
    solver = command(
        sub,
        common,
        "solver",
        help="build or list minimal solvers (elimination templates)",
        epilog=EPILOG_BUILD.split("\n\n")[0] + "\n  tropdeg solver list\n",
        description="Build an elimination template for X_[u] ∩ L, or list the built-in ones.",
    )
    ssub = solver.add_subparsers(dest="solver_command", metavar="SUBCOMMAND", required=True)
    build = command(
        ssub,
        common,
        "build",
        help="generate a solver for a model and a configuration",
        epilog=EPILOG_BUILD,
        description="Generate the elimination template of the minimal problem X_[u] ∩ L.",
    )
    build.add_argument("--model", required=True, help=CAMERA_MODELS_HELP)
    build.add_argument("--u", metavar="FILE", type=Path, help="distortion configuration")
    build.add_argument(
        "--problem",
        metavar="FILE",
        type=Path,
        help="a problem file (docs/problems.md): u, how each datum cuts L, what a solution "
        "reads, how to draw scenes; instead of --u, for a problem that is not two-view",
    )
    build.add_argument("--out", metavar="FILE", type=Path, required=True, help="template file")
    add_timeout(build)
    build.add_argument("--name", default=None, help="the solver's name (default: model_[u])")
    build.add_argument("--seed", type=int, default=0, help="seed of the random instance")
    build.add_argument(
        "--budget",
        type=float,
        default=120.0,
        metavar="SECONDS",
        help="time for removing rows, per action (default 120)",
    )
    build.add_argument(
        "--formulation",
        default="auto",
        help="auto (default: the paper's construction, then the eliminations of the "
        "duplicated coordinates, then solving sets of eq. (26); the best that finds the "
        "truth on scenes), nullspace (eq. (26)) or elimination",
    )
    build.add_argument(
        "--equations",
        choices=("all", "minimal"),
        default="all",
        help="the equations of an elimination: all (default) or minimal (the fewest, of the "
        "lowest degrees, with the same number of solutions over Z/p: smaller templates)",
    )
    build.add_argument(
        "--basis",
        default="solving-set",
        help="solving-set (default: actions t and 1/t, redundant sets) or standard (the "
        "paper's quotient basis; eq. (26) only)",
    )
    build.add_argument(
        "--elimination",
        default="lu",
        choices=("lu", "colpiv"),
        help="lu (default) or colpiv: with --basis standard, every row of the expansion "
        "degree and the basis chosen online by QR with column pivoting (numpy only)",
    )
    build.add_argument(
        "--action",
        action="append",
        default=None,
        metavar="NAME",
        help="an action to try (an unknown, or 1/NAME), repeatable (default: all)",
    )
    build.add_argument(
        "--time-limit",
        type=float,
        default=300.0,
        metavar="SECONDS",
        help="for the whole search (default 300); what it leaves out is reported as not tried",
    )
    build.add_argument(
        "--truth-only",
        action="store_true",
        help="keep a template that finds the truth on scenes even if it loses other real "
        "solutions (a solver for RANSAC, not for counting real solutions; default: at most "
        "0.2%% of scenes may have a count of the wrong parity)",
    )
    build.add_argument("--json", action="store_true", help="print the summary as JSON")
    build.set_defaults(run=cmd_build)
    lst = command(
        ssub,
        common,
        "list",
        help="the built-in solvers and their template sizes",
        epilog=EPILOG_LIST,
        description="List the built-in solvers, their template sizes and the published ones.",
    )
    lst.add_argument(
        "--time",
        type=int,
        nargs="?",
        const=200,
        default=0,
        metavar="SCENES",
        help="also time each solver per instance, batched, on SCENES scenes (default 200)",
    )
    lst.add_argument("--json", action="store_true", help="print the list as JSON")
    lst.set_defaults(run=cmd_list)
    export = command(
        ssub,
        common,
        "export",
        help="write a solver as one self-contained C99 file",
        epilog=EPILOG_EXPORT,
        description="Write a solver (built-in or a template file) as one standalone C99 file.",
    )
    export.add_argument("solver", metavar="NAME_OR_TEMPLATE", help="a built-in solver or a file")
    export.add_argument("--out", metavar="FILE", type=Path, required=True, help="the C file")
    export.add_argument(
        "--symbol",
        default=None,
        help="the C function's name (default: tropdeg_ and the solver's name)",
    )
    export.add_argument(
        "--model",
        metavar="FILE",
        default=None,
        help="the user model of a template file, to check its equations against",
    )
    export.add_argument("--json", action="store_true", help="print the summary as JSON")
    export.set_defaults(run=cmd_export)
    solve = command(
        sub,
        common,
        "solve",
        help="solve one minimal problem from point pairs",
        epilog=EPILOG_SOLVE,
        description="Solve a minimal problem: the real solutions (F or E, f, λ) and residuals.",
    )
    solve.add_argument(
        "--solver", required=True, help="a built-in solver (tropdeg solver list) or a file"
    )
    solve.add_argument("--points", type=Path, metavar="FILE", help="pairs file (two views)")
    solve.add_argument(
        "--data",
        type=Path,
        metavar="FILE",
        help='data file of a declared problem: {"data": [[one datum\'s entries], ...]}',
    )
    solve.add_argument(
        "--model",
        metavar="FILE",
        default=None,
        help="the user model of a template file, to check its equations against (a template "
        "of a built-in model is always checked)",
    )
    solve.add_argument(
        "--problem",
        metavar="FILE",
        type=Path,
        default=None,
        help="the problem file of a declared solver (with --model), to check its template",
    )
    solve.add_argument("--json", action="store_true", help="print the solutions as JSON")
    solve.set_defaults(run=cmd_solve)


def cmd_build(args: argparse.Namespace) -> int:
    from tropdeg.errors import SolverError
    from tropdeg.jsonio import check_output, read_json
    from tropdeg.models.config import parse_configuration
    from tropdeg.solvers.camera import infer_camera
    from tropdeg.solvers.from_model import problem_from_model
    from tropdeg.tropical.variety import resolve_model

    check_output(args.out, "template file")
    if args.seed < 0:
        raise SolverError(f"--seed must be an integer ≥ 0, not {args.seed}")
    if args.problem is not None and args.u is not None:
        raise SolverError(
            "give --u (a two-view problem) or --problem FILE (which holds u), not both"
        )
    if not (args.time_limit > 0 and math.isfinite(args.time_limit)):
        raise SolverError(
            f"--time-limit must be a positive number of seconds, not {args.time_limit}"
        )
    apply_timeout(args)
    start = time.monotonic()
    # parsed once, here at the boundary: the model, then the configuration in its variables
    model = resolve_model(str(args.model))
    scene_spec = None
    if args.problem is not None:
        from tropdeg.solvers.problem_file import load_problem

        spec = load_problem(args.problem, model)
        problem, scene_spec = spec.problem, spec.scenes
        if args.name:
            from dataclasses import replace

            problem = replace(problem, name=args.name)
        return _build_and_report(args, problem, scene_spec, start)
    model.entries()  # a model the cameras cannot act on is refused before anything is built
    config = None
    if args.u is not None:
        data = read_json(args.u, "configuration file", SolverError)
        if isinstance(data, dict):
            data = {k: v for k, v in data.items() if k != "description"}
        config = parse_configuration(data, model.variables)
        if config.r == 0:
            config = None
    camera = infer_camera(str(args.model), config, model)
    name = args.name or (
        f"{Path(str(args.model)).stem}_[u]" if config else Path(str(args.model)).stem
    )
    problem = problem_from_model(name, model, config, camera)
    return _build_and_report(args, problem, scene_spec, start)


def _build_and_report(args: argparse.Namespace, problem: Any, scene_spec: Any, start: float) -> int:
    """Build the template of ``problem`` with the options of ``args``, write it, report."""
    from tropdeg.errors import SolverError
    from tropdeg.solvers.generator import FORMULATIONS, build_template

    formulation = args.formulation
    if formulation not in FORMULATIONS:
        raise SolverError(
            f"unknown formulation {formulation!r}; choose one of {', '.join(FORMULATIONS)}"
        )
    tpl = build_template(
        problem,
        seed=args.seed,
        budget=args.budget,
        formulation=formulation,
        basis=args.basis,
        actions=args.action,
        time_limit=args.time_limit,
        max_wrong_parity=1.0 if args.truth_only else 0.002,
        elimination=args.elimination,
        equations=args.equations,
        scene_spec=scene_spec,
    )
    tpl.write(args.out)
    seconds = time.monotonic() - start
    prov = tpl.provenance
    tried = [t for t in prov.get("tried", []) if "shape" in t]
    data = {
        "name": problem.name,
        "template": list(tpl.shape),
        "basis": len(tpl.basis),
        "degree": problem.degree,
        "solutions": tpl.problem.n_solutions,
        "pairs": problem.n_pairs if problem.cut is None else None,
        "data": problem.n_pairs if problem.cut is None else problem.cut.n_data,
        "unknowns": tpl.n,
        "formulation": prov.get("formulation"),
        "action": prov.get("action"),
        "scenes": prov.get("scenes"),
        "tried": prov.get("tried", []),
        "seconds": round(seconds, 2),
        "out": str(args.out),
    }
    if prov.get("saturated_count") is not None:
        data["saturated_count"] = prov["saturated_count"]
    found = prov.get("scenes", {}).get("found")
    lines = [
        f"solver {printable(problem.name)}: "
        + (f"{problem.n_pairs} pairs" if problem.cut is None else f"{problem.cut.n_data} data")
        + f", {tpl.n} unknowns "
        f"({prov.get('formulation')})",
        f"template {tpl.shape[0]}×{tpl.shape[1]}, |B| = {len(tpl.basis)} for "
        + (
            f"{tpl.problem.n_solutions} solutions ({tpl.problem.n_rows} constraints for dim "
            f"X_[u] = {problem.n_pairs}: X_[u] ∩ L over Z/p; deg X_[u] = {problem.degree})"
            if tpl.problem.overdetermined
            else f"{problem.degree} solutions (tropdeg's degree)"
        )
        + f", action {prov.get('action')}"
        + ("" if found is None else f"; truth found on {found:.1%} of scenes"),
        f"tried {len(tried)} templates; built in {seconds:.1f} s, written to {args.out}",
    ]
    if prov.get("saturated_count") is not None:
        left, total = prov["saturated_count"], tpl.problem.n_solutions
        lines.insert(
            2,
            f"{left} of the {total} solutions are left after saturating by the nonzero forms "
            "(over Z/p); "
            + ("the others are flagged spurious" if left < total else "none is spurious"),
        )
    for t in tried:
        mark = "" if t.get("stable", True) else "  (not kept: unstable)"
        found_t = "" if "found" not in t else f", truth found {t['found']:.3f}"
        basis_t = "" if "basis" not in t else f", |B| = {t['basis']}"
        form = t.get("formulation", prov.get("formulation"))
        lines.append(
            f"  {form}, action {_action_name(t['action'])}: "
            f"{t['shape'][0]}×{t['shape'][1]}{basis_t}{found_t}{mark}"
        )
    emit(args, data, lines)
    return 0


def _action_name(action: Any) -> str:
    """An action as the generator records it: a name ("1/l"), or γ's index (0 for g1)."""
    return f"g{action + 1}" if isinstance(action, int) else str(action)


def _formulation(prov: dict[str, Any]) -> str:
    """A template's formulation, short: "nullspace (26)" or "elim x13,x31,x32,l"."""
    text = str(prov.get("formulation") or "nullspace (eq. (26))")
    if text.startswith("elimination: unknowns "):
        unknowns = text.removeprefix("elimination: unknowns ").split(";")[0]
        return "elim " + unknowns.replace(" ", "")
    return "nullspace (26)"


def _time_per_instance(name: str, scenes: int) -> float:
    """CPU seconds per instance of the built-in's solve_batch on scenes of its kind."""
    import time

    from tropdeg.solvers import builtin_solver
    from tropdeg.solvers.scenes import two_view

    solver = builtin_solver(name)
    pairs = two_view(solver.problem, scenes, seed=1).pairs
    solver.solve_batch(pairs[:2])
    start = time.process_time()
    solver.solve_batch(pairs)
    return (time.process_time() - start) / scenes


def cmd_list(args: argparse.Namespace) -> int:
    from tropdeg.solvers.builtin import BUILTIN, template_path
    from tropdeg.solvers.template import load_template

    rows: list[dict[str, Any]] = []
    for s in BUILTIN:
        path = template_path(s.name)
        tpl = load_template(path) if path.exists() else None
        prov: dict[str, Any] = tpl.provenance if tpl is not None else {}
        recorded = prov.get("scenes")
        scenes: dict[str, Any] = recorded if isinstance(recorded, dict) else {}
        complete = None
        if s.complete is not None:
            cpath = template_path(s.name, complete=True)
            complete = list(load_template(cpath).shape) if cpath.exists() else None
        rows.append(
            {
                "name": s.name,
                "model": s.model,
                "description": s.description,
                "template": list(tpl.shape) if tpl is not None else None,
                "complete_template": complete,
                "solutions": tpl.problem.n_solutions if tpl is not None else None,
                "basis": len(tpl.basis) if tpl is not None else None,
                "formulation": _formulation(prov) if tpl is not None else None,
                "found": scenes.get("found"),
                "found_scenes": scenes.get("count"),
                "stability_p90_log10_residual": prov.get("stability_p90_log10_residual"),
                "seconds_per_instance": (
                    _time_per_instance(s.name, args.time) if args.time and tpl else None
                ),
                "paper": s.paper or None,
                "autogen": s.autogen or None,
                "martyushev": s.martyushev or None,
            }
        )
    head = f"{'name':7} {'template':>9} {'|B|':>7}  {'formulation':22} {'stability':>17}"
    lines = [head + ("  µs/inst" if args.time else "") + "  published"]
    for r in rows:
        size = "×".join(map(str, r["template"])) if r["template"] else "missing"
        basis = f"{r['basis']}/{r['solutions']}" if r["template"] else "-"
        if r["found"] is not None:
            stab = f"found {100 * r['found']:.1f}% of {r['found_scenes']}"
        elif r["stability_p90_log10_residual"] is not None:
            stab = f"residual p90 {r['stability_p90_log10_residual']:.1f}"
        else:
            stab = "-"
        pub = "; ".join(
            f"{k} {r[k]}" for k in ("paper", "autogen", "martyushev") if r[k] is not None
        )
        per = r["seconds_per_instance"]
        timing = f"  {per * 1e6:7.0f}" if per is not None else (f"  {'-':>7}" if args.time else "")
        lines.append(
            f"{r['name']:7} {size:>9} {basis:>7}  {r['formulation'] or '-':22} {stab:>17}"
            f"{timing}  {pub or '-'}"
        )
        lines.append(f"        {r['description']}")
        if r["complete_template"]:
            lines.append(
                f"        complete template {'×'.join(map(str, r['complete_template']))}: the "
                "real-root counts (solve_batch_complete)"
            )
    emit(args, {"solvers": rows}, lines)
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from tropdeg.jsonio import check_output
    from tropdeg.solvers.export import layout, write_c

    check_output(args.out, "C file")
    solver = _load_solver(args.solver, args.model)
    symbol = write_c(solver, args.out, args.symbol)
    prob = solver.problem
    lay = layout(solver)
    fields = {name: list(range(off, off + size)) for name, off, size in lay["fields"]}
    data = {
        "name": prob.name,
        "symbol": symbol,
        "out": str(args.out),
        "pairs": prob.n_pairs,
        "max_solutions": prob.degree,
        "row": lay["row"],
        "layout": fields,
        "equations_checked": solver.checked,
    }
    where = ", ".join(
        f"{printable(name)} {off}" + (f"..{off + size - 1}" if size > 1 else "")
        for name, off, size in lay["fields"]
    )
    lines = [
        f"solver {printable(prob.name)} written to {args.out} as {symbol}",
        f"  int {symbol}(const double pairs[{prob.n_pairs}][2][2], double *solutions, "
        "int max_solutions);",
        f"  at most {prob.degree} real solutions of {lay['row']} doubles each: {where}",
        f"compile with: cc -std=c99 -O2 -c {args.out}  (link with -lm)",
    ]
    emit(args, data, lines)
    return 0


def _load_solver(spec: str, model: str | None = None, declared: bool = False) -> Any:
    """A built-in solver or a template file's, read once; with ``declared``, a file of a
    declared problem gives its :class:`~tropdeg.solvers.declared.DeclaredSolver`."""
    from tropdeg.solvers import DeclaredSolver, Solver
    from tropdeg.solvers.builtin import builtin_names, builtin_solver
    from tropdeg.solvers.template import load_template

    if spec in builtin_names():
        return builtin_solver(spec)
    tpl = load_template(spec)
    if declared and tpl.problem.cut is not None:
        return DeclaredSolver.from_template(tpl, spec)
    return Solver.from_template(tpl, spec, model=model)


def _finite(v: Any) -> bool:
    """A JSON number that is a finite float (a 400-digit integer is not)."""
    if isinstance(v, bool) or not isinstance(v, int | float):
        return False
    try:
        return math.isfinite(float(v))
    except OverflowError:
        return False


def _read_pairs(path: Path) -> list[Any]:
    from tropdeg.errors import SolverError
    from tropdeg.jsonio import read_json

    data = read_json(path, "points file", SolverError)
    if not isinstance(data, dict) or "pairs" not in data:
        raise SolverError(
            f'points file {str(path)!r} must be {{"pairs": [[[u_left, v_left], [u_right, '
            "v_right]], ...]}"
        )
    pairs = data["pairs"]
    ok = isinstance(pairs, list) and all(
        isinstance(p, list)
        and len(p) == 2
        and all(isinstance(pt, list) and len(pt) == 2 and all(_finite(v) for v in pt) for pt in p)
        for p in pairs
    )
    if not ok:
        raise SolverError(
            f"points file {str(path)!r}: every pair must be [[u_left, v_left], [u_right, "
            "v_right]] with finite numbers"
        )
    return pairs


def _read_data(path: Path) -> list[Any]:
    from tropdeg.errors import SolverError
    from tropdeg.jsonio import read_json

    data = read_json(path, "data file", SolverError)
    rows = data.get("data") if isinstance(data, dict) else None
    ok = isinstance(rows, list) and all(
        isinstance(r, list) and all(_finite(v) for v in r) for r in rows
    )
    if not ok:
        raise SolverError(
            f'data file {str(path)!r} must be {{"data": [[one datum\'s entries], ...]}} with '
            "finite numbers"
        )
    return rows  # type: ignore[return-value]


def _solve_declared(args: argparse.Namespace, solver: Any) -> int:
    import numpy as np

    from tropdeg.errors import SolverError

    if args.data is None:
        raise SolverError(
            f"{args.solver!r} is the solver of a declared problem: give its data with --data FILE"
        )
    checked = False
    if args.problem is not None:
        if args.model is None:
            raise SolverError("--problem FILE needs its model: give --model FILE too")
        from tropdeg.solvers.problem_file import load_problem, mismatch
        from tropdeg.tropical.variety import resolve_model

        why = mismatch(solver.problem, load_problem(args.problem, resolve_model(args.model)))
        if why:
            raise SolverError(
                f"template {args.solver!r} does not belong to {str(args.problem)!r}: {why}; "
                "rebuild it with 'tropdeg solver build --problem'"
            )
        checked = True
    out = solver.solve(np.array(_read_data(args.data), dtype=float))
    real = out.solutions(0)
    spurious = int((out.real[0] & out.spurious[0]).sum())
    data = {
        "solutions": real,
        "complex_solutions": int(out.m.shape[1]),
        "spurious_real": spurious,
        "failed": bool(out.failed[0]),
        "equations_checked": checked,
    }
    lines = [
        f"{printable(solver.name)}: {len(real)} real of {out.m.shape[1]} complex solutions"
        + (
            f" ({spurious} more real ones are spurious: a nonzero form vanishes)"
            if spurious
            else ""
        )
        + (" (elimination failed: degenerate data)" if out.failed[0] else "")
    ]
    if not checked:
        lines.append(
            "note: the template's equations and cut are taken on trust; give --model FILE "
            "--problem FILE to check them"
        )
    for i, sol in enumerate(real, start=1):
        lines.append(f"solution {i}: residual {sol['residual']:.2e}")
        for key, value in sol.items():
            if key == "residual":
                continue
            if isinstance(value, list):
                text = "; ".join(" ".join(f"{v: .9g}" for v in row) for row in value)
            else:
                text = f"{value:.12g}"
            lines.append(f"  {printable(key)} = {text}")
    emit(args, data, lines)
    return 0


def cmd_solve(args: argparse.Namespace) -> int:
    import numpy as np

    from tropdeg.errors import SolverError
    from tropdeg.solvers import DeclaredSolver

    solver = _load_solver(args.solver, args.model, declared=True)
    if isinstance(solver, DeclaredSolver):
        return _solve_declared(args, solver)
    if args.points is None:
        raise SolverError("give the point pairs with --points FILE")
    # every solution, certified by the degree (a solver with a complete template solves
    # again where its own does not certify them); bad data: solve's one-line errors
    sols = solver.solve_complete(np.array(_read_pairs(args.points), dtype=float))
    certified = bool(sols.certified)
    real = sols.real_solutions()
    data = {
        "solutions": [r.to_json() for r in real],
        "complex_solutions": len(sols),
        "certified": certified,
        "failed": sols.failed,
        "equations_checked": solver.checked,
    }
    params = ", ".join(printable(p) for p in sols.parameters) or "none"
    lines = [
        f"{printable(solver.name)}: {len(real)} real of {len(sols)} complex solutions"
        + (" (elimination failed: degenerate data)" if sols.failed else "")
        + ("" if sols.failed else ", all certified" if certified else ", not certified complete")
    ]
    if not solver.checked:
        lines.append(
            "note: the template's model is not built in, so its equations are taken on trust; "
            "give --model FILE to check them"
        )
    for i, sol in enumerate(real, start=1):
        lines.append(f"solution {i}: residual {sol.residual:.2e}")
        lines.append("  X = " + "; ".join(" ".join(f"{v: .9g}" for v in row) for row in sol.X))
        if sol.E is not None:
            lines.append("  E = " + "; ".join(" ".join(f"{v: .9g}" for v in row) for row in sol.E))
        if solver.problem.camera.focal:
            lines.append("  f = " + ("none (f² ≤ 0)" if sol.f is None else f"{sol.f:.12g}"))
        if sol.lam:
            lines.append(
                "  "
                + ", ".join(
                    f"{printable(n)} = {v:.12g}"
                    for n, v in zip(sol.parameters, sol.lam, strict=True)
                )
            )
    if not real:
        lines.append(f"(no real solutions; parameters: {params})")
    emit(args, data, lines)
    return 0
