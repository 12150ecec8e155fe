#!/usr/bin/env python3
"""Compute the tropical varieties trop(X) of the two-view models F, E, G, G', G'' with gfan.

Regenerates, for each model M, in ``--out`` (default ``build/gfan``):

* ``M.gfan``             -- gfan's raw output: the full fan (all maximal cones), max convention;
* ``M.cmdK.in``          -- the stdin of the K-th gfan command;
* ``M.provenance.json``  -- model, gfan version, exact commands, input ideal and its hash,
  symmetry generators, starting weight, seconds per command, date;

and the cache file ``fans/M.json.gz`` (through :func:`store`).

Method (Table 4 of Kileel-Kukelova-Pajdla-Sturmfels):

* F is a hypersurface: ``gfan _tropicalhypersurface``.
* E, G, G', G'': a random point of X over Puiseux series (``tropdeg.tropical.puiseux``,
  seeded) has a valuation vector in trop(X).  Negated and shifted (gfan uses max) it is a weight w.
  ``gfan _initialforms --ideal --pair`` gives the pair (GB of in_w I, GB of I);
  ``gfan _homogeneityspace`` of in_w I checks that w is in the relative interior of a maximal
  cone (dimension = Krull dimension of I), otherwise the next seed is drawn; then
  ``gfan _tropicaltraverse --symmetry`` with the symmetry group of X traverses the whole fan.
  With ``--symmetry`` gfan prints all cones (CONES, MAXIMAL_CONES, MULTIPLICITIES) as well as
  orbit representatives (*_ORBITS), so no expansion is needed.

Symmetry groups (checked in Macaulay2 by testing phi(I) == I for all 144 row/column
permutations with and without transpose; gfan re-checks them):
E: all row and column permutations and the transpose (order 72); G: swap rows 1,2, swap
columns 1,2, transpose (order 8); G': swap rows 1,2 and all column permutations (order 12);
G'': all row permutations and swap columns 1,2 (order 12).

Results (gfan 0.6.2, in R^9/R1): F (9,18,15), mult 1^15; E (591,4506,12588,15102,6498),
mult 2^6426 4^72; G (100,746,2158,2800,1380), mult 1^800 2^572 4^8; G' and G'' (32,213,603,780,390),
mult 1^336 2^54.  Table 4 of the paper prints the G and G' rows the other way round.

Usage: python scripts/compute_fans.py [F E G Gp Gpp] [--out DIR] [--fans-dir DIR] [--timeout S]
       python scripts/compute_fans.py --rewrite [F E G Gp Gpp]  # no gfan: re-encode fans/
``--rewrite`` reads each cache file and writes it again in the current cache format, with the
same fan, stabiliser and provenance (for a change of the format, not of the fans).
Ctrl-C kills gfan and leaves no partial files (every file is written to a temporary file and
renamed into place only after all of a model's commands have finished).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import random
import re
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tropdeg.backends import gfan  # noqa: E402
from tropdeg.errors import TropdegError  # noqa: E402
from tropdeg.models.model import Model, builtin_model  # noqa: E402
from tropdeg.tropical.puiseux import gfan_weight, random_point, valuation_vector  # noqa: E402

MODELS = ("F", "E", "G", "Gp", "Gpp")
MAX_SEEDS = 50


def _idx(i: int, j: int) -> int:
    return 3 * i + j


def row_perm(s: list[int]) -> list[int]:
    """Permutation of the coordinates x_ij (row-major, 0-based) induced by rows i -> s[i]."""
    return [_idx(s[i], j) for i in range(3) for j in range(3)]


def col_perm(s: list[int]) -> list[int]:
    """Permutation of the coordinates induced by columns j -> s[j]."""
    return [_idx(i, s[j]) for i in range(3) for j in range(3)]


TRANSPOSE = [_idx(j, i) for i in range(3) for j in range(3)]
SWAP12, CYCLE = [1, 0, 2], [1, 2, 0]

SYMMETRY: dict[str, list[list[int]]] = {
    "F": [row_perm(SWAP12), row_perm(CYCLE), col_perm(SWAP12), col_perm(CYCLE), TRANSPOSE],
    "E": [row_perm(SWAP12), row_perm(CYCLE), col_perm(SWAP12), col_perm(CYCLE), TRANSPOSE],
    "G": [row_perm(SWAP12), col_perm(SWAP12), TRANSPOSE],
    "Gp": [row_perm(SWAP12), col_perm(SWAP12), col_perm(CYCLE)],
    "Gpp": [row_perm(SWAP12), row_perm(CYCLE), col_perm(SWAP12)],
}


def log(msg: str) -> None:
    print(f"[compute_fans] {msg}", file=sys.stderr, flush=True)


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file in the same folder and os.replace."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _section(text: str, key: str) -> list[str]:
    m = re.search(rf"^{key}\s*\n(.*?)(?:\n\s*\n|\Z)", text, re.MULTILINE | re.DOTALL)
    return m.group(1).splitlines() if m else []


def table4_summary(text: str) -> dict[str, Any]:
    """Table-4 numbers in R^9/R1 read from gfan's output (DIM and LINEALITY_DIM minus 1)."""
    f_vector = [int(c) for c in _section(text, "F_VECTOR")[0].split()]
    mults: dict[int, int] = {}
    for line in _section(text, "MULTIPLICITIES"):
        k = int(line.split()[0])
        mults[k] = mults.get(k, 0) + 1
    lin = gfan.polymake_int(text, "LINEALITY_DIM")
    return {
        "dim": gfan.polymake_int(text, "DIM") - 1,
        "lineality_dim": lin - 1,
        # gfan's F_VECTOR starts with the lineality space; Table 4 lists cones of dim 1, 2, ...
        # modulo the lineality space.
        "f_vector": f_vector[1:],
        "multiplicities": dict(sorted(mults.items())),
        "n_maximal_cones": len(_section(text, "MAXIMAL_CONES")),
    }


def compute_one(name: str, timeout: float) -> tuple[str, dict[str, Any], list[str]]:
    """Run gfan for one model; return (fan text, provenance, stdin texts of the commands)."""
    model: Model = builtin_model(name)
    n = len(model.variables)
    ideal_text = gfan.to_gfan_polys(model.equations, model.variables)
    runs: list[gfan.GfanRun] = []
    seed: int | None = None
    weight: list[int] | None = None
    valuation: list[int] | None = None
    rejected: list[int] = []
    if name == "F":
        log("F: gfan _tropicalhypersurface")
        runs.append(gfan.tropical_hypersurface(n, ideal_text, timeout))
        symmetry: list[list[int]] = []
    else:
        assert model.dim is not None
        krull = model.dim + 1
        for s in range(MAX_SEEDS):
            x = random_point(name, random.Random(s))
            val = valuation_vector(x)
            w = gfan_weight(val)
            pair = gfan.initial_forms_pair(n, ideal_text, w, timeout)
            initial, _ = gfan.split_pair(pair.output)
            hrun = gfan.run_timed(
                ["_homogeneityspace"], f"{gfan.gfan_ring(n)}\n{initial}\n", timeout
            )
            hdim = gfan.polymake_int(hrun.output, "LINEALITY_DIM")
            log(f"{name}: seed {s}: weight {w}: Groebner cone dim {hdim} (need {krull})")
            if hdim == krull:
                seed, weight, valuation = s, list(w), list(val)
                runs += [pair, hrun]
                break
            rejected.append(s)
        else:
            raise TropdegError(f"{name}: no seed < {MAX_SEEDS} gave a maximal cone")
        symmetry = SYMMETRY[name]
        log(f"{name}: gfan _tropicaltraverse --symmetry ({len(symmetry)} generators)")
        runs.append(
            gfan.tropical_traverse(
                pair.output, symmetry, timeout, progress=lambda ln: log(f"{name}: gfan: {ln}")
            )
        )
    text = runs[-1].output
    summary = table4_summary(text)
    log(f"{name}: {summary} in {sum(r.seconds for r in runs):.1f} s")
    stdin_files = [f"{name}.cmd{k + 1}.in" for k in range(len(runs))]
    provenance: dict[str, Any] = {
        "model": name,
        "gfan_version": gfan.version(),
        "commands": [f"{r.command_line} < {f}" for r, f in zip(runs, stdin_files, strict=True)],
        "stdin_files": stdin_files,
        "output_file": f"{name}.gfan",
        "input_ideal": list(model.equations),
        "variables": list(model.variables),
        "gfan_variables": [gfan.gfan_name(i, n) for i in range(n)],
        "ideal_hash": model.ideal_hash(),
        "symmetry_generators": symmetry,
        "symmetry_note": (
            "permutations of the coordinates 0..8 = x11,x12,...,x33 (row-major); checked with "
            "Macaulay2 and by gfan"
            if symmetry
            else "none used (_tropicalhypersurface)"
        ),
        "starting_weight": weight,
        "starting_valuation_min_convention": valuation,
        "puiseux_seed": seed,
        "rejected_seeds": rejected,
        "seconds": [round(r.seconds, 3) for r in runs],
        "total_seconds": round(sum(r.seconds for r in runs), 3),
        "convention": "max",
        "table4_summary": summary,
        "script": "scripts/compute_fans.py",
        "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }
    return text, provenance, [r.input_text for r in runs]


def store(model_name: str, gfan_text: str, provenance: dict[str, Any], fans_dir: Path) -> None:
    """Write the cache file ``fans/<model>.json.gz`` through tropdeg.cache."""
    from tropdeg.models.torus import stabilizer_of_model
    from tropdeg.tropical.cache import write_fan
    from tropdeg.tropical.fan import Fan

    write_fan(
        fans_dir / f"{model_name}.json.gz",
        Fan.from_gfan_text(gfan_text),
        provenance,
        stabilizer=stabilizer_of_model(builtin_model(model_name)),
    )


def rewrite(model_name: str, fans_dir: Path) -> None:
    """Re-encode ``fans/<model>.json.gz`` in the current cache format (fan and provenance kept)."""
    from tropdeg.tropical.cache import read_fan, write_fan

    path = fans_dir / f"{model_name}.json.gz"
    record = read_fan(path)
    write_fan(path, record.fan, record.provenance, stabilizer=record.stabilizer)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Compute trop(X) of the two-view models with gfan.")
    ap.add_argument(
        "models",
        nargs="*",
        default=list(MODELS),
        help=f"models to compute (default: {' '.join(MODELS)})",
    )
    ap.add_argument(
        "--out",
        type=Path,
        default=ROOT / "build" / "gfan",
        help="directory for raw gfan output, stdin files and provenance",
    )
    ap.add_argument(
        "--fans-dir",
        type=Path,
        default=ROOT / "fans",
        help="directory for the cache files <M>.json.gz",
    )
    ap.add_argument("--no-cache", action="store_true", help="do not write <M>.json.gz files")
    ap.add_argument("--timeout", type=float, default=3600.0, help="seconds per gfan command")
    ap.add_argument(
        "--rewrite",
        action="store_true",
        help="re-encode the existing cache files in the current format (no gfan)",
    )
    args = ap.parse_args(argv)
    aliases = {"G'": "Gp", "G''": "Gpp"}
    names = [aliases.get(m, m) for m in args.models]
    for m in names:
        if m not in MODELS:
            ap.error(f"unknown model {m!r}; choose from {' '.join(MODELS)}")
    try:
        for name in names:
            if args.rewrite:
                rewrite(name, args.fans_dir)
                log(f"{name}: rewrote {args.fans_dir}/{name}.json.gz")
                continue
            text, prov, inputs = compute_one(name, args.timeout)
            # Everything is computed; now write (each file atomically).
            for fname, stdin in zip(prov["stdin_files"], inputs, strict=True):
                atomic_write_text(args.out / fname, stdin)
            atomic_write_text(args.out / f"{name}.gfan", text)
            atomic_write_text(
                args.out / f"{name}.provenance.json", json.dumps(prov, indent=2) + "\n"
            )
            if not args.no_cache:
                store(name, text, prov, args.fans_dir)
            log(f"{name}: wrote {args.out}/{name}.gfan and provenance")
    except KeyboardInterrupt:
        log("interrupted; gfan was killed and no partial files were written")
        return 130
    except TropdegError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
