"""What every command module shares: parser helpers and rendering (no library imports)."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any

CAMERA_MODELS_HELP = (
    "F, E, G, Gp (G'), Gpp (G''), P8, or a path to a JSON ideal file "
    '{"name": ..., "variables": [...], "equations": [...]}'
)


def command(
    sub: Any, common: argparse.ArgumentParser, name: str, **kwargs: Any
) -> argparse.ArgumentParser:
    """A subcommand with the common options, whose help keeps the examples' line breaks."""
    parser: argparse.ArgumentParser = sub.add_parser(
        name, parents=[common], formatter_class=argparse.RawDescriptionHelpFormatter, **kwargs
    )
    return parser


def add_model(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", required=True, help=CAMERA_MODELS_HELP)


def emit(args: argparse.Namespace, data: dict[str, Any], lines: Sequence[str]) -> None:
    if getattr(args, "json", False):
        print(json.dumps(data, indent=2))
    else:
        print("\n".join(lines))


def progress(done: int, total: int) -> None:
    """Progress of a stable intersection: faces of trop(X) done, by dimension."""
    if sys.stderr.isatty():
        end = "\n" if done == total else "\r"
        print(f"  intersecting: {done}/{total}", end=end, file=sys.stderr, flush=True)


def say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)
