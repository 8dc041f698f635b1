"""The output layer's path and manifest checks, each refusal's whole message written out:
an empty --out, paths read from a file that climb out or name a drive, a listed file
without its digest, a file name that is not UTF-8."""

import os

import pytest

from casadi_wake.runs.outputs import (OutputError, _checked_files, _files, check_out_path,
                                      contained)


def test_an_empty_out_is_refused():
    for out in ("", "   ", None):
        with pytest.raises(OutputError) as err:
            check_out_path(out)
        assert str(err.value) == "--out is empty: name a folder"


@pytest.mark.parametrize("rel, bad", [
    ("a/../b", "leaves the folder or is not a plain path (it has '..', '.' or '//')"),
    ("..", "leaves the folder or is not a plain path (it has '..', '.' or '//')"),
    ("a/./b", "leaves the folder or is not a plain path (it has '..', '.' or '//')"),
    ("a//b", "leaves the folder or is not a plain path (it has '..', '.' or '//')"),
    ("C:", "is an absolute path"),
    ("C:/x", "is an absolute path"),
    ("/etc/passwd", "is an absolute path"),
    ("a\\b", "is not a plain relative path"),
])
def test_a_path_read_from_a_file_stays_inside(tmp_path, rel, bad):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").write_text("x")
    with pytest.raises(OutputError) as err:
        contained(tmp_path, rel, "manifest.json")
    assert str(err.value) == (f"--out {tmp_path}: manifest.json lists {rel}, which {bad}; a "
                              f"path read from a file must name a file inside --out: nothing "
                              f"was changed; move the folder away or choose another --out")
    assert contained(tmp_path, "a/c.csv", "manifest.json") == tmp_path / "a" / "c.csv"


def test_a_listed_file_without_its_digest_is_named(tmp_path):
    with pytest.raises(OutputError) as err:
        _checked_files(tmp_path, {"table.csv": "abc"}, "manifest.json")
    assert str(err.value) == (f"--out {tmp_path}: manifest.json lists table.csv without its "
                              f"sha256 (got abc); this package records one for every file it "
                              f"writes: move the folder away or choose another --out")
    ok = {"table.csv": "0" * 64}
    assert _checked_files(tmp_path, ok, "manifest.json") is ok


def test_a_file_name_that_is_not_utf8_is_named(tmp_path):
    name = os.fsdecode(b"bad\xff.csv")
    try:
        (tmp_path / name).write_text("x")
    except (OSError, UnicodeEncodeError):
        pytest.skip("the file system refuses names that are not UTF-8")
    with pytest.raises(OutputError) as err:
        _files(tmp_path)
    assert str(err.value) == (f"{tmp_path}: bad\\udcff.csv has a name that is not UTF-8 text; "
                              f"rename or move it")
    with pytest.raises(OutputError) as err:
        _files(tmp_path, where="--out x")
    assert str(err.value).startswith("--out x: bad")
