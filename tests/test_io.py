import errno
import io
import json
import os
import signal

import pytest

from kinverse import InputError
from kinverse._io import prepare_folder, progress, write_atomic
from kinverse._outputs import MANIFEST, OutputSet, _sigint_held, check_outputs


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


# ---------------------------------------------------------------------------- output sets
def _write_run(folder, contents, force=False):
    outputs = OutputSet(folder, list(contents), force=force)
    with outputs:
        for name, text in contents.items():
            outputs.write(name, lambda tmp, t=text: open(tmp, "w").write(t))
    return outputs


def test_output_set_writes_files_and_a_manifest_last(tmp_path):
    outputs = _write_run(tmp_path, {"a.csv": "1,2\n", "b.json": "{}"})
    assert outputs.names == ["a.csv", "b.json", MANIFEST]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "b.json", MANIFEST]
    assert check_outputs(tmp_path) == ["a.csv", "b.json"]
    manifest = json.loads((tmp_path / MANIFEST).read_text())
    assert manifest["files"]["a.csv"]["size"] == 4
    (tmp_path / "a.csv").write_text("9,9\n")  # same size, other content
    with pytest.raises(InputError, match="a.csv differs"):
        check_outputs(tmp_path)
    (tmp_path / "a.csv").write_text("1,2\n")
    assert check_outputs(tmp_path) == ["a.csv", "b.json"]
    (tmp_path / "b.json").unlink()
    with pytest.raises(InputError, match="b.json is missing"):
        check_outputs(tmp_path)
    (tmp_path / MANIFEST).unlink()
    with pytest.raises(InputError, match="no complete run"):
        check_outputs(tmp_path)


@pytest.mark.parametrize("failure", [KeyboardInterrupt(), OSError(errno.ENOSPC, "No space left on device")])
def test_a_failed_run_leaves_the_old_run_as_it_was(tmp_path, failure):
    _write_run(tmp_path, {"a.csv": "old a", "b.png": "old b"})
    (tmp_path / "notes.txt").write_text("the user's own file")
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    outputs = OutputSet(tmp_path, ["a.csv", "b.png"], force=True)

    def fail(tmp):
        open(tmp, "w").write("half")
        raise failure

    with pytest.raises(type(failure)) as caught:
        with outputs:
            outputs.write("a.csv", lambda tmp: open(tmp, "w").write("new a"))
            outputs.write("b.png", fail)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before  # no staging folder either
    assert check_outputs(tmp_path) == ["a.csv", "b.png"]
    if isinstance(failure, OSError):
        assert caught.value.errno == errno.ENOSPC
        assert str(tmp_path / "b.png") in str(caught.value)  # the message names the file


def test_a_new_run_replaces_the_old_set_and_only_it(tmp_path):
    _write_run(tmp_path, {"a.csv": "old", "gif.gif": "old animation"})
    (tmp_path / "notes.txt").write_text("keep")
    with pytest.raises(InputError, match="--force"):
        OutputSet(tmp_path, ["a.csv"], force=False)
    _write_run(tmp_path, {"a.csv": "new"}, force=True)
    # The old run's animation is not left beside the new run; a file no run wrote stays.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", MANIFEST, "notes.txt"]
    assert (tmp_path / "a.csv").read_text() == "new"
    assert check_outputs(tmp_path) == ["a.csv"]


def test_output_set_refuses_names_that_are_not_plain_and_unannounced_files(tmp_path):
    for bad in ("../x", "sub/x", "", ".."):
        with pytest.raises(InputError, match="plain names"):
            OutputSet(tmp_path / "o", [bad], force=False)
    outputs = OutputSet(tmp_path / "o", ["a"], force=False)
    with pytest.raises(InputError, match="announced"):
        with outputs:
            outputs.write("b", lambda tmp: open(tmp, "w").write("x"))
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == []


def test_ctrl_c_is_held_back_until_the_commit_is_done():
    done = []
    with pytest.raises(KeyboardInterrupt):
        with _sigint_held():
            os.kill(os.getpid(), signal.SIGINT)
            done.append("renamed everything")
    assert done == ["renamed everything"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_an_output_path_that_is_a_file_is_named_as_such(tmp_path):
    file = tmp_path / "afile"
    file.write_text("keep")
    with pytest.raises(InputError, match="output path '.*afile' exists and is not a folder"):
        prepare_folder(file, ["a.png"], force=False)
    with pytest.raises(InputError, match="output path '.*afile' exists and is not a folder"):
        OutputSet(file, ["q.csv"], force=True)
    assert file.read_text() == "keep"
