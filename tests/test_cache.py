"""Fan cache files: provenance, checksums, corruption, atomic writes (tropdeg.cache)."""

from __future__ import annotations

import gzip

import pytest

from tropdeg import cache
from tropdeg.errors import CacheError, FanError
from tropdeg.fan import Convention, Fan
from tropdeg.models import builtin_model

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
    assert cache.user_fan_path("abc") == tmp_path / "override" / "fans" / "abc.json.gz"
