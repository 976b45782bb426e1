"""Atomic output: several files are written all or none, and a file that cannot be written
is bad input naming it."""

import os

import pytest

from semlayer.errors import InputError
from semlayer.io.atomic import write_all_atomic, write_atomic
from tests.conftest import full_disk_for


def test_write_atomic_replaces_the_whole_file_with_the_usual_mode(tmp_path):
    target = tmp_path / "a.svg"
    target.write_text("old")
    write_atomic(target, "new")
    assert target.read_text() == "new"
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.svg"]


def test_all_files_or_none(tmp_path, monkeypatch):
    full_disk_for(monkeypatch, "b.json")
    (tmp_path / "a.svg").write_text("old")
    with pytest.raises(InputError, match=r"cannot write .*b\.json: No space left on device"):
        write_all_atomic([(tmp_path / "a.svg", "new"), (tmp_path / "b.json", b"{}"), (tmp_path / "c.png", b"x")])
    assert (tmp_path / "a.svg").read_text() == "old"  # the first file was not replaced
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.svg"]  # no temporary file left


def test_a_folder_in_the_way_is_bad_input(tmp_path):
    (tmp_path / "out.svg").mkdir()
    with pytest.raises(InputError, match="cannot write .*out.svg: it is a folder"):
        write_all_atomic([(tmp_path / "x.json", "{}"), (tmp_path / "out.svg", "<svg/>")])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.svg"]


def test_make_folder_names_the_file_in_the_way(tmp_path):
    from semlayer.io.atomic import make_folder

    assert make_folder(tmp_path / "a" / "b") == tmp_path / "a" / "b" and (tmp_path / "a" / "b").is_dir()
    make_folder(tmp_path / "a" / "b")  # already there
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputError, match=r"output .*f exists and is not a folder"):
        make_folder(tmp_path / "f")
    with pytest.raises(InputError, match=r"cannot make the folder .*f/sub/deeper: .*f is a file"):
        make_folder(tmp_path / "f" / "sub" / "deeper")
