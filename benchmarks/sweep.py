#!/usr/bin/env python3
"""Sweep random distortion configurations through ``tropdeg.degree`` and count the fallbacks.

Usage (from the repository root)::

    python benchmarks/sweep.py [--count 1000] [--seed 2026] [--models F,E,G,Gp,Gpp]
        [--max-exponent 30] [--check-every 0] [--verbose]

Each configuration is drawn from ``random.Random(seed)`` (:func:`random_configuration`): a
built-in model (F, E, G, Gp, Gpp in turn), 1-4 parameters and exponents in 0..max-exponent,
in one of three shapes:

* ``segments`` — one parameter, initial segments u_i = {0, .., k_i} (eq. (10)), each k_i zero
  with probability 1/2, else uniform in 1..max (the shape of the paper's one-parameter
  families, up to 9·31 = 279 rows);
* ``axes`` — r parameters, each distorting one coordinate (two with probability 1/3) by an
  initial segment {0, e_j, .., k·e_j}, k uniform in 1..max (the shape of the radial models of
  Tables 1-3, whose sets are unions of such segments);
* ``sets`` — r parameters, u_i = {0} ∪ (0-2 random exponent vectors in [0, max]^r), and with
  probability 1/4 every set shifted by one random vector (the degree is shift-invariant).

A configuration whose X_[u] has dimension less than dim X + r (DimensionError: a user error,
refused before any count) is drawn again; the redraws are reported.  Each count is the full
``tropdeg.degree`` call with one translate, as users make it; the engine that produced each
count (``IntersectionCount.engine``) and, when the batched engine fell back, the recorded
reason (``IntersectionCount.fallback``) are collected.  ``--check-every K`` recounts every K-th
configuration with a second, independent translate (seed 2) and asserts the same degree.

It prints the number of fallbacks (with their reasons), the total time and the time per model.
"""

from __future__ import annotations

import argparse
import random
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import tropdeg
from tropdeg.engine import native
from tropdeg.errors import DimensionError, InternalError
from tropdeg.models.config import Configuration
from tropdeg.tropical.variety import tropical_variety

MODELS = ("F", "E", "G", "Gp", "Gpp")
SHAPES = ("segments", "axes", "sets")


def random_configuration(
    coordinates: tuple[str, ...], rng: random.Random, max_exponent: int = 30
) -> tuple[str, Configuration]:
    """(shape, configuration) drawn from ``rng`` as in the module docstring."""
    shape = rng.choice(SHAPES)
    n = len(coordinates)
    if shape == "segments":
        tops = [0 if rng.random() < 0.5 else rng.randint(1, max_exponent) for _ in range(n)]
        if not any(tops):
            tops[rng.randrange(n)] = rng.randint(1, max_exponent)
        sets = tuple(tuple((e,) for e in range(k + 1)) for k in tops)
        return shape, Configuration(coordinates, ("t1",), sets)
    r = rng.randint(1, 4)
    params = tuple(f"t{j + 1}" for j in range(r))
    zero = (0,) * r
    out: list[tuple[tuple[int, ...], ...]] = []
    if shape == "axes":
        axes: list[set[tuple[int, ...]]] = [{zero} for _ in range(n)]
        for j in range(r):
            for i in rng.sample(range(n), 2 if rng.random() < 1 / 3 else 1):
                for k in range(1, rng.randint(1, max_exponent) + 1):
                    axes[i].add(tuple(k if c == j else 0 for c in range(r)))
        out = [tuple(sorted(vecs)) for vecs in axes]
    else:
        for _ in range(n):
            vecs = {zero}
            for _ in range(rng.randint(0, 2)):
                vecs.add(tuple(rng.randint(0, max_exponent) for _ in range(r)))
            out.append(tuple(sorted(vecs)))
        if rng.random() < 0.25:
            shift = [rng.randint(0, max_exponent) for _ in range(r)]
            out = [
                tuple(tuple(a + s for a, s in zip(v, shift, strict=True)) for v in u) for u in out
            ]
    return shape, Configuration(coordinates, params, tuple(out))


def draw(
    model: str, coordinates: tuple[str, ...], rng: random.Random, max_exponent: int
) -> tuple[str, Configuration, Any, int]:
    """A configuration of full dimension with its degree result, and the number of redraws."""
    redraws = 0
    while True:
        shape, config = random_configuration(coordinates, rng, max_exponent)
        try:
            return shape, config, tropdeg.degree(model, config), redraws
        except DimensionError:
            redraws += 1


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--models", default=",".join(MODELS))
    parser.add_argument("--max-exponent", type=int, default=30)
    parser.add_argument("--check-every", type=int, default=0, metavar="K")
    parser.add_argument("--verbose", action="store_true", help="one line per configuration")
    args = parser.parse_args()
    models = tuple(m.strip() for m in args.models.split(",") if m.strip())

    print(f"engine inner loops: {native.status()}")
    start = time.perf_counter()
    coordinates = {m: tropical_variety(m).model.variables for m in models}
    for m in models:
        tropical_variety(m).fan.face_lattice()
    print(f"loaded {len(models)} fans in {time.perf_counter() - start:.2f} s")

    rng = random.Random(args.seed)
    seconds: dict[str, float] = defaultdict(float)
    per_model: Counter[str] = Counter()
    shapes: Counter[str] = Counter()
    engines: Counter[str] = Counter()
    fallbacks: Counter[str] = Counter()
    internal: Counter[str] = Counter()
    examples: dict[str, str] = {}
    redraws = checked = max_rows = 0
    sweep_start = time.perf_counter()
    for i in range(args.count):
        model = models[i % len(models)]
        t0 = time.perf_counter()
        try:
            shape, config, result, again = draw(model, coordinates[model], rng, args.max_exponent)
        except InternalError as exc:  # a bug: reported, and the sweep fails
            internal[str(exc)] += 1
            examples.setdefault(str(exc), model)
            continue
        finally:
            seconds[model] += time.perf_counter() - t0
        per_model[model] += 1
        shapes[shape] += 1
        redraws += again
        max_rows = max(max_rows, config.N + 1)
        for c in result.counts:
            engines[c.engine] += 1
            if not c.engine.startswith("batched"):
                reason = getattr(c, "fallback", None) or "(no reason recorded)"
                fallbacks[reason] += 1
                examples.setdefault(reason, f"{model} {config.to_json()}")
        if args.check_every and i % args.check_every == 0:
            again_result = tropdeg.degree(model, config, seeds=(2,))
            if again_result.degree != result.degree:
                print(
                    f"{model} {config.to_json()}: seeds 1 and 2 give {result.degree}, "
                    f"{again_result.degree}"
                )
                return 1
            checked += 1
        if args.verbose:
            print(
                f"{i:5} {model:4} {shape:9} r={config.r} rows={config.N + 1:4} "
                f"degree {result.degree:6} {result.counts[0].engine} "
                f"{time.perf_counter() - t0:.3f} s",
                flush=True,
            )
    total = time.perf_counter() - sweep_start

    print(
        f"{args.count} configurations (seed {args.seed}, exponents <= {args.max_exponent}, "
        f"up to {max_rows} rows; shapes {dict(shapes)}; {redraws} redrawn for DimensionError)"
    )
    print(f"engines: {dict(engines)}")
    print(f"fallbacks: {sum(fallbacks.values())}")
    for reason, k in fallbacks.most_common():
        print(f"  {k:5}  {reason}   e.g. {examples[reason]}")
    print(f"internal errors: {sum(internal.values())}")
    for reason, k in internal.most_common():
        print(f"  {k:5}  {reason}   ({examples[reason]})")
    if checked:
        print(f"second translate agreed on {checked} configurations")
    print(f"total: {total:.2f} s")
    for m in models:
        print(f"  {m:4} {per_model[m]:5} configurations  {seconds[m]:8.2f} s")
    return 1 if internal else 0


if __name__ == "__main__":
    raise SystemExit(main())
