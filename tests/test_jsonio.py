"""User JSON files in and output files out, with one-line errors (tropdeg.jsonio)."""

from __future__ import annotations

import pytest

from tropdeg import jsonio
from tropdeg.errors import ConfigError, OutputError


def test_a_repeated_key_is_an_error_not_the_last_value(tmp_path):
    path = tmp_path / "c.json"
    path.write_text('{"sets": {"x13": [[0], [1]], "x13": [[0], [2]]}}')
    with pytest.raises(ConfigError, match="'x13' twice"):
        jsonio.read_json(path, "configuration file", ConfigError)
    assert jsonio.loads('{"a": {"b": 1}, "b": 2}') == {"a": {"b": 1}, "b": 2}


@pytest.mark.parametrize(
    "content, fragment",
    [(b"\xff\xfe{}", "not UTF-8"), (b"{", "not valid JSON"), (b"", "not valid JSON")],
)
def test_unreadable_files_are_one_line_errors(tmp_path, content, fragment):
    path = tmp_path / "c.json"
    path.write_bytes(content)
    with pytest.raises(ConfigError, match=fragment) as exc:
        jsonio.read_json(path, "configuration file", ConfigError)
    assert "\n" not in str(exc.value)
    with pytest.raises(ConfigError, match="check the path"):
        jsonio.read_json(tmp_path / "missing.json", "configuration file", ConfigError)
    with pytest.raises(ConfigError, match="check the path"):
        jsonio.read_json(tmp_path, "configuration file", ConfigError)


def test_deep_nesting_and_long_names_are_one_line_errors(tmp_path):
    path = tmp_path / "deep.json"
    path.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(ConfigError, match="nested too deeply"):
        jsonio.read_json(path, "configuration file", ConfigError)
    with pytest.raises(OutputError, match="too long"):
        jsonio.check_output(tmp_path / ("a" * 300 + ".json"), "certificate")
    (tmp_path / "file").write_text("")
    with pytest.raises(OutputError, match="is not a folder"):
        jsonio.check_output(tmp_path / "file" / "x.json", "certificate")


def test_outputs_need_an_existing_folder_and_a_file_name(tmp_path):
    with pytest.raises(OutputError, match="does not exist"):
        jsonio.write_output(tmp_path / "no" / "such" / "x.json", "{}", "certificate")
    assert list(tmp_path.iterdir()) == []  # no folder was made
    with pytest.raises(OutputError, match="is a folder"):
        jsonio.check_output(tmp_path, "certificate")
    jsonio.write_output(tmp_path / "x.json", "{}\n", "certificate")
    assert (tmp_path / "x.json").read_text() == "{}\n"
    assert [p.name for p in tmp_path.iterdir()] == ["x.json"]
