"""Atomic output files get the mode a plain open() would give them under the current umask."""

from __future__ import annotations

import os
import stat

import numpy as np
import pytest

from formation_mj.record.files import atomic_write_text, write_json, write_npz


@pytest.fixture(params=[0o022, 0o077, 0o002, 0o000], ids=lambda m: f"umask{m:03o}")
def umask(request):
    old = os.umask(request.param)
    try:
        yield request.param
    finally:
        os.umask(old)


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def test_atomic_files_follow_the_umask_like_open(tmp_path, umask):
    plain = tmp_path / "plain.txt"
    with open(plain, "w") as f:
        f.write("x")
    assert _mode(plain) == 0o666 & ~umask
    written = [atomic_write_text(tmp_path / "a.txt", "x"), write_json(tmp_path / "m.json", {"a": 1.0}),
               write_npz(tmp_path / "t.npz", {"t": np.arange(3.0)})]
    for path in written:
        assert _mode(path) == _mode(plain), path.name
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "m.json", "plain.txt", "t.npz"]  # no temporaries left


def test_a_failed_write_leaves_neither_file_nor_temporary(tmp_path):
    def boom(f):
        f.write(b"partial")
        raise RuntimeError("boom")

    from formation_mj.record.files import atomic_write

    with pytest.raises(RuntimeError):
        atomic_write(tmp_path / "x.bin", boom)
    assert list(tmp_path.iterdir()) == []


def test_a_recording_that_cannot_be_written_is_a_write_error_naming_it(tmp_path):
    """The recording's own writer failing (here: its folder is a file) is the one-line WriteError
    every output gives, naming the file, not the writer's traceback."""
    from formation_mj.outcome import write_files
    from formation_mj.record.files import WriteError
    from formation_mj.runner import run

    res = run("triangle_line", plant="nominal", duration=0.1)
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("")
    with pytest.raises(WriteError, match=r"cannot write .*not_a_folder/run\.rrd"):
        write_files(res, rerun=blocker / "run.rrd")
