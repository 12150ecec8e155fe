#!/usr/bin/env python3
"""Write ``examples/fEl_pairs.json``: the 7 point pairs of one noise-free Section 5.2 scene.

The scene is ``tropdeg.experiments.scenes.generate("noise-free", 1, seed=2018)``; its truth
(f, λ) is recorded beside the pairs, so that ``tropdeg solve --solver fEl --points
examples/fEl_pairs.json`` can be compared with it.

    python scripts/make_example_pairs.py
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tropdeg.experiments.scenes import generate  # noqa: E402

SEED = 2018


def main() -> int:
    scene = generate("noise-free", 1, seed=SEED)
    document = {
        "description": (
            f"7 point pairs of the noise-free Section 5.2 scene of seed {SEED} "
            "(scripts/make_example_pairs.py); left camera with focal length f, right camera "
            "with division-model distortion λ"
        ),
        "pairs": scene.pairs[0].round(12).tolist(),
        "truth": {"f": round(float(scene.f[0]), 12), "lambda": round(float(scene.lam[0]), 12)},
    }
    out = ROOT / "examples" / "fEl_pairs.json"
    out.write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {out}: f = {document['truth']['f']}, λ = {document['truth']['lambda']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
