"""Cached fan files: gzip-compressed JSON with provenance and a payload checksum.

A cache file is ``{"format": "tropdeg-fan", "version": 1, "provenance": {...},
"payload_sha256": "...", "payload": {...}}``.  The payload is :meth:`Fan.to_dict` plus the
derived ``summary`` (the Table 4 numbers), so that loading needs no polyhedral computation.
The checksum is the SHA-256 of the payload's canonical JSON (sorted keys, no spaces).

Provenance records how the fan was made: the gfan version, the exact commands, the input
ideal and its hash, the symmetry group and the date.  Loading verifies the checksum; any
damage gives a :class:`CacheError`.  Writes are atomic (temporary file, fsync, rename), so an
interrupted write never leaves a half-written cache file.

Built-in fans are shipped in the top-level ``fans/`` directory (the package ``tropdeg.fans``);
fans of user models live in the user cache directory, keyed by the ideal's hash.
"""

from __future__ import annotations

import gzip
import hashlib
import json
import os
import tempfile
import zlib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from tropdeg.errors import CacheError, FanError
from tropdeg.fan import FaceLattice, Fan
from tropdeg.lattice import IntMatrix

FORMAT = "tropdeg-fan"
VERSION = 1


def canonical_json(obj: Any) -> bytes:
    """The canonical serialisation that checksums are computed over."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":")).encode()


def payload_checksum(payload: dict[str, Any]) -> str:
    return hashlib.sha256(canonical_json(payload)).hexdigest()


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically: a temporary file in the same folder, then rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.chmod(tmp, 0o644)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_fan(
    path: Path, fan: Fan, provenance: dict[str, Any], stabilizer: IntMatrix | None = None
) -> None:
    """Write a fan cache file atomically.  The fan is checked for balancing first.

    The payload also holds the face lattice (so that loading needs no polyhedral
    computation) and, if given, the lattice M of the torus stabiliser of X
    (:mod:`tropdeg.torus`).
    """
    fan.check_balanced()
    payload = fan.to_dict()
    payload["summary"] = fan.summary()
    payload["faces"] = fan.face_lattice().to_dict()
    if stabilizer is not None:
        payload["stabilizer"] = [list(v) for v in stabilizer]
    document = {
        "format": FORMAT,
        "version": VERSION,
        "provenance": provenance,
        "payload_sha256": payload_checksum(payload),
        "payload": payload,
    }
    raw = json.dumps(document, sort_keys=True, indent=None, separators=(",", ":")).encode()
    atomic_write_bytes(Path(path), gzip.compress(raw, mtime=0))


def read_document(path: Path) -> dict[str, Any]:
    """Read and verify a cache file; return the whole document."""
    path = Path(path)
    try:
        raw = gzip.decompress(path.read_bytes())
        document = json.loads(raw)
    except FileNotFoundError:
        raise CacheError(f"fan cache file {path} does not exist") from None
    except (OSError, EOFError, zlib.error, gzip.BadGzipFile, ValueError) as exc:
        raise CacheError(
            f"fan cache file {path} is corrupted or truncated ({exc}); "
            "delete it and regenerate it with scripts/compute_fans.py"
        ) from None
    if not isinstance(document, dict) or document.get("format") != FORMAT:
        raise CacheError(f"{path} is not a tropdeg fan cache file")
    if document.get("version") != VERSION:
        raise CacheError(
            f"{path} has cache format version {document.get('version')}, this tropdeg reads "
            f"version {VERSION}; regenerate it with scripts/compute_fans.py"
        )
    payload = document.get("payload")
    if not isinstance(payload, dict) or payload_checksum(payload) != document.get("payload_sha256"):
        raise CacheError(
            f"fan cache file {path} fails its checksum; delete it and regenerate it with "
            "scripts/compute_fans.py"
        )
    return document


@dataclass(frozen=True)
class FanRecord:
    """A fan read from the cache, with its provenance and its stored Table 4 summary."""

    fan: Fan
    provenance: dict[str, Any]
    summary: dict[str, Any]
    stabilizer: IntMatrix | None
    path: Path


def read_fan(path: Path) -> FanRecord:
    """Load a fan, its provenance and its summary from a verified cache file."""
    document = read_document(path)
    payload = document["payload"]
    try:
        fan = Fan.from_dict(payload)
        if "faces" in payload:
            fan.set_face_lattice(FaceLattice.from_dict(payload["faces"]))
        stabilizer = payload.get("stabilizer")
        if stabilizer is not None:
            stabilizer = tuple(tuple(int(x) for x in v) for v in stabilizer)
    except (FanError, TypeError, ValueError) as exc:
        raise CacheError(f"fan cache file {path}: {exc}") from None
    return FanRecord(
        fan, document["provenance"], payload.get("summary", {}), stabilizer, Path(path)
    )


def builtin_fan_path(model_name: str) -> Path:
    """Path of the shipped fan of a built-in model (``fans/<name>.json.gz``)."""
    return Path(str(resources.files("tropdeg.fans").joinpath(f"{model_name}.json.gz")))


def user_cache_dir() -> Path:
    """Where fans of user models are cached: $TROPDEG_CACHE_DIR, else XDG_CACHE_HOME/tropdeg."""
    override = os.environ.get("TROPDEG_CACHE_DIR")
    if override:
        return Path(override)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "tropdeg"


def user_fan_path(ideal_hash: str) -> Path:
    """Cache path of a user model's fan, keyed by the hash of its ideal."""
    return user_cache_dir() / "fans" / f"{ideal_hash}.json.gz"
