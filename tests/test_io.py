import io
import os

import pytest

from kinverse import InputError
from kinverse._io import prepare_folder, progress, write_atomic


def test_write_atomic_leaves_no_partial_file_on_failure(tmp_path):
    target = tmp_path / "out.csv"

    def failing(temporary):
        with open(temporary, "w") as handle:
            handle.write("half a file")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_atomic(target, failing)
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []


def test_write_atomic_writes_with_the_usual_mode(tmp_path):
    target = write_atomic(tmp_path / "a.txt", lambda p: open(p, "w").write("done"))
    assert target.read_text() == "done"
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    assert target.stat().st_mode & 0o777 == plain.stat().st_mode & 0o777


def test_prepare_folder_refuses_to_overwrite(tmp_path):
    (tmp_path / "a.csv").write_text("x")
    with pytest.raises(InputError, match="--force"):
        prepare_folder(tmp_path, ["a.csv", "b.csv"], force=False)
    assert prepare_folder(tmp_path, ["a.csv"], force=True) == tmp_path
    assert prepare_folder(tmp_path / "new" / "deep", ["a.csv"], force=False).is_dir()


def test_prepare_folder_unwritable(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(InputError, match="cannot create|not a folder"):
        prepare_folder(blocker / "sub", [], force=False)
    if os.geteuid() != 0:  # root can write anywhere
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        with pytest.raises(InputError, match="not writable"):
            prepare_folder(locked, [], force=False)


def test_progress_only_on_terminals():
    stream = io.StringIO()
    assert list(progress(range(3), 3, "x", stream=stream)) == [0, 1, 2]
    assert stream.getvalue() == ""
    stream = io.StringIO()
    list(progress(range(3), 3, "runs", stream=stream, enabled=True))
    assert "runs" in stream.getvalue() and "3/3" in stream.getvalue()
