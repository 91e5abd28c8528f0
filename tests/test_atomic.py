"""Atomic writes: a reader sees the old file or the new one, and a failed write says why."""

import os

import pytest

from throwplan._atomic import write_bytes_atomic, write_text_atomic
from throwplan.errors import InputError


def test_a_write_replaces_the_file_whole_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "plan.json"
    write_text_atomic(path, "old")
    write_bytes_atomic(path, b"new")
    assert path.read_bytes() == b"new" and os.listdir(tmp_path) == ["plan.json"]


def test_a_failed_write_keeps_the_old_file_and_names_the_path(tmp_path, monkeypatch):
    path = tmp_path / "plan.json"
    write_text_atomic(path, "old")

    def full_disk(*_args):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", full_disk)
    with pytest.raises(InputError, match="cannot write .*plan.json.*No space left"):
        write_text_atomic(path, "new")
    assert path.read_text() == "old" and os.listdir(tmp_path) == ["plan.json"]


@pytest.mark.parametrize("where", ["folder", "missing folder"])
def test_a_folder_or_a_missing_folder_is_refused_before_writing(tmp_path, where):
    path = tmp_path if where == "folder" else tmp_path / "missing" / "plan.json"
    with pytest.raises(InputError, match="it is a folder" if where == "folder"
                       else "does not exist"):
        write_text_atomic(path, "x")
    assert os.listdir(tmp_path) == []
