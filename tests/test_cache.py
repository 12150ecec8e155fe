"""Fan cache files: provenance, checksums, corruption, atomic writes (tropdeg.tropical.cache)."""

from __future__ import annotations

import base64
import gzip
import json

import numpy as np
import pytest

from tropdeg.errors import CacheError, FanError
from tropdeg.models.model import builtin_model
from tropdeg.tropical import cache
from tropdeg.tropical.fan import Convention, Fan, LevelArrays

PROVENANCE_KEYS = {
    "gfan_version",
    "commands",
    "input_ideal",
    "ideal_hash",
    "symmetry_generators",
    "date",
}


def line_fan() -> Fan:
    rays = [(1, 0, 0), (0, 1, 0), (0, 0, 1)]
    return Fan.create(3, rays, [(1, 1, 1)], [[0], [1], [2]], [1, 1, 1], Convention.MAX)


@pytest.mark.parametrize("name", ["F", "E", "G", "Gp", "Gpp"])
def test_shipped_fans_record_provenance(name):
    record = cache.read_fan(cache.builtin_fan_path(name))
    assert cache.read_header(cache.builtin_fan_path(name))["version"] == cache.VERSION
    assert set(record.provenance) >= PROVENANCE_KEYS
    assert record.provenance["ideal_hash"] == builtin_model(name).ideal_hash()
    assert record.stabilizer is not None


def test_round_trip(tmp_path):
    path = tmp_path / "line.json.gz"
    cache.write_fan(path, line_fan(), {"note": "test"}, stabilizer=((1, -2, 1),))
    record = cache.read_fan(path)
    assert record.fan == line_fan()
    assert record.provenance == {"note": "test"}
    assert record.stabilizer == ((1, -2, 1),)
    assert record.summary["f_vector"] == [3]
    assert [p.name for p in tmp_path.iterdir()] == ["line.json.gz"]  # no temporary left


def rewrite(path, edit_header, edit_payload):
    """Apply edits to a cache file's header and payload, with a valid checksum again."""
    header, _, payload = gzip.decompress(path.read_bytes()).partition(b"\n")
    header, data = json.loads(header), json.loads(payload)
    edit_header(header)
    edit_payload(data)
    payload = cache.canonical_json(data)
    header["sha256"] = cache.checksum(header, payload)
    path.write_bytes(gzip.compress(cache.canonical_json(header) + b"\n" + payload))


def test_face_lattice_arrays_in_the_narrowest_dtype():
    small = np.array([[-1, 0, 127]])
    arrays = LevelArrays(small, np.array([[300, -2]]), np.array([[-(2**31) + 1]]), small[None])
    data = arrays.to_dict()
    assert [data[k]["dtype"] for k in ("rays", "basis", "facets", "normals")] == [
        "<i1",
        "<i2",
        "<i4",
        "<i1",
    ]
    back = LevelArrays.from_dict(data)
    for name in ("rays", "basis", "facets", "normals"):
        assert np.array_equal(getattr(back, name), getattr(arrays, name))
        assert getattr(back, name).dtype == np.int64
    with pytest.raises(FanError, match="too large"):
        LevelArrays(np.array([[2**31]]), small, small, small[None]).to_dict()


def test_version_1_files_are_still_read(tmp_path):
    """Version 1 stored every face-lattice array as int32 under the key "int32"."""
    path = tmp_path / "line.json.gz"
    cache.write_fan(path, line_fan(), {"note": "old"})

    def to_version_1(data):
        for level in data["faces"]:
            for item in level.values():
                raw = base64.b64decode(item.pop("base64"))
                wide = np.frombuffer(raw, dtype=item.pop("dtype")).astype("<i4")
                item["int32"] = base64.b64encode(wide.tobytes()).decode()

    rewrite(path, lambda h: h.update(version=1), to_version_1)
    record = cache.read_fan(path)
    assert record.fan == line_fan()
    assert [len(level) for level in record.fan.face_lattice().arrays] == [1, 3]


def test_unknown_version_or_dtype_is_an_error(tmp_path):
    path = tmp_path / "line.json.gz"
    cache.write_fan(path, line_fan(), {})
    rewrite(path, lambda h: h.update(version=99), lambda d: None)
    with pytest.raises(CacheError, match=r"version 99.*regenerate"):
        cache.read_fan(path)
    cache.write_fan(path, line_fan(), {})
    rewrite(path, lambda h: None, lambda d: d["faces"][1]["rays"].update(dtype="<f8"))
    with pytest.raises(CacheError, match="unknown dtype"):
        cache.read_fan(path)


def test_checksum_mismatch_is_an_error(tmp_path):
    path = tmp_path / "line.json.gz"
    cache.write_fan(path, line_fan(), {})
    raw = gzip.decompress(path.read_bytes())
    path.write_bytes(
        gzip.compress(raw.replace(b'"multiplicities":[1,1,1]', b'"multiplicities":[1,5,1]'))
    )
    with pytest.raises(CacheError, match="checksum"):
        cache.read_fan(path)
    header, _, payload = raw.partition(b"\n")
    path.write_bytes(
        gzip.compress(header.replace(b'"f_vector":[3]', b'"f_vector":[4]') + b"\n" + payload)
    )
    with pytest.raises(CacheError, match="checksum"):
        cache.read_header(path)


def test_truncated_file_is_an_error(tmp_path):
    path = tmp_path / "line.json.gz"
    cache.write_fan(path, line_fan(), {})
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(CacheError, match="corrupted or truncated"):
        cache.read_fan(path)


def test_garbage_and_wrong_format(tmp_path):
    path = tmp_path / "x.json.gz"
    path.write_bytes(b"not gzip at all")
    with pytest.raises(CacheError, match="corrupted"):
        cache.read_fan(path)
    path.write_bytes(gzip.compress(b'{"format": "something else"}\n{}'))
    with pytest.raises(CacheError, match="not a tropdeg fan cache"):
        cache.read_fan(path)
    with pytest.raises(CacheError, match="does not exist"):
        cache.read_fan(tmp_path / "missing.json.gz")


def test_failed_write_leaves_the_old_file(tmp_path):
    path = tmp_path / "line.json.gz"
    cache.write_fan(path, line_fan(), {"version": "old"})
    before = path.read_bytes()
    bad = Fan.create(
        3,
        [(1, 0, 0), (0, 1, 0), (0, 0, 1)],
        [(1, 1, 1)],
        [[0], [1], [2]],
        [1, 2, 1],
        Convention.MAX,
    )
    with pytest.raises(FanError):
        cache.write_fan(path, bad, {"version": "new"})
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["line.json.gz"]


def test_interrupted_write_leaves_no_partial_file(tmp_path, monkeypatch):
    path = tmp_path / "out.bin"

    def boom(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(cache.os, "replace", boom)
    with pytest.raises(KeyboardInterrupt):
        cache.atomic_write_bytes(path, b"data")
    assert list(tmp_path.iterdir()) == []


def test_user_cache_dir_follows_xdg(monkeypatch, tmp_path):
    monkeypatch.delenv("TROPDEG_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert cache.user_cache_dir() == tmp_path / "tropdeg"
    monkeypatch.setenv("TROPDEG_CACHE_DIR", str(tmp_path / "override"))
    h = "ab" * 32
    assert cache.user_fan_path(h) == tmp_path / "override" / "fans" / f"{h}.json.gz"
    for bad in ("abc", "../" * 10 + "etc/passwd", "AB" * 32, "g" * 64):  # not a sha256
        with pytest.raises(CacheError, match="not an ideal hash"):
            cache.user_fan_path(bad)
