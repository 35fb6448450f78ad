"""The one rule for every file kinverse reads (kinverse._io.read_file): regular files only,
bounded reads, never a hang on a FIFO nor an endless read of a device.

Each special-file case runs the read in a daemon thread with a deadline, so a regression
fails the test instead of hanging the suite; a FIFO left blocking is released by opening
its other end.
"""

from __future__ import annotations

import os
import threading

import pytest

from kinverse import InputError, KinverseError, URDFError
from kinverse._io import parse_number, read_file, read_text
from kinverse.clik import pathfile
from kinverse.model.robot import Robot

DEADLINE = 20.0


def _within_deadline(call, fifo=None):
    """Run ``call()`` in a thread; its exception (or None) after at most DEADLINE seconds."""
    outcome: list[BaseException | None] = []

    def run() -> None:
        try:
            call()
            outcome.append(None)
        except BaseException as exc:  # noqa: BLE001  # handed to the test
            outcome.append(exc)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(DEADLINE)
    if thread.is_alive():
        if fifo is not None:  # release the blocked reader
            os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
            thread.join(5)
        pytest.fail(f"the read did not return within {DEADLINE} s")
    return outcome[0]


def _mjcf(path):
    pytest.importorskip("mujoco")
    return Robot.from_mjcf(path)


READERS = {
    "path file": lambda p: pathfile.read_path_file(p),
    "URDF": lambda p: Robot.from_urdf(p),
    "MJCF": _mjcf,
}
SUFFIX = {"path file": "p.csv", "URDF": "robot.urdf", "MJCF": "robot.xml"}


@pytest.fixture
def fifo(tmp_path):
    path = tmp_path / "p.csv"
    os.mkfifo(path)
    return path


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this system")
@pytest.mark.parametrize("reader", list(READERS))
def test_a_fifo_is_refused_without_blocking(fifo, reader):
    target = fifo.with_name(SUFFIX[reader])
    os.rename(fifo, target)
    exc = _within_deadline(lambda: READERS[reader](target), fifo=target)
    if isinstance(exc, pytest.skip.Exception):
        raise exc
    assert isinstance(exc, KinverseError), exc
    assert "FIFO" in str(exc) and "not a regular file" in str(exc)


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="no /dev/zero on this system")
@pytest.mark.parametrize("reader", list(READERS))
def test_a_link_to_dev_zero_is_refused_without_reading(tmp_path, reader):
    link = tmp_path / SUFFIX[reader]
    os.symlink("/dev/zero", link)
    assert os.stat(link).st_size == 0  # why a size cap from stat() alone cannot work
    exc = _within_deadline(lambda: READERS[reader](link))
    if isinstance(exc, pytest.skip.Exception):
        raise exc
    assert isinstance(exc, KinverseError), exc
    assert "character device" in str(exc)


def test_a_fifo_swapped_in_after_the_first_look_does_not_block(tmp_path, monkeypatch):
    """The descriptor is checked again with fstat: the stat-then-open race cannot block."""
    path = tmp_path / "p.csv"
    os.mkfifo(path)
    real_stat = os.stat

    def regular_first(name, *args, **kwargs):  # the first look sees a regular file
        if os.fspath(name) == str(path):
            return real_stat(__file__)
        return real_stat(name, *args, **kwargs)

    monkeypatch.setattr(os, "stat", regular_first)
    exc = _within_deadline(lambda: read_file(path, 100, "path file"), fifo=path)
    assert isinstance(exc, InputError) and "FIFO" in str(exc)


def test_folders_missing_files_and_sizes(tmp_path):
    with pytest.raises(InputError, match="is a folder, not a regular file"):
        read_file(tmp_path, 100, "path file")
    with pytest.raises(InputError, match="cannot read path file .*missing"):
        read_file(tmp_path / "missing.csv", 100, "path file")
    with pytest.raises(InputError, match="cannot read path file"):
        read_file("a\0b", 100, "path file")
    big = tmp_path / "big.csv"
    big.write_bytes(b"x" * 101)
    with pytest.raises(InputError, match="101 bytes, above the limit of 100"):
        read_file(big, 100, "path file")
    assert read_file(big, 101, "path file") == b"x" * 101
    (tmp_path / "bom.csv").write_bytes(b"\xef\xbb\xbft,x")
    assert read_text(tmp_path / "bom.csv", 100, "path file") == "t,x"
    (tmp_path / "bad.csv").write_bytes(b"t,\xff")
    with pytest.raises(InputError, match="not UTF-8"):
        read_text(tmp_path / "bad.csv", 100, "path file")


def test_a_file_that_grows_while_read_is_cut_at_the_limit(tmp_path, monkeypatch):
    path = tmp_path / "p.csv"
    path.write_bytes(b"x" * 10)
    real_read = os.read
    monkeypatch.setattr(os, "read", lambda fd, n: real_read(fd, n) or b"y" * n)  # never ends
    with pytest.raises(InputError, match="more than 50 bytes"):
        read_file(path, 50, "path file")


@pytest.mark.parametrize("text, value", [("1", 1.0), ("-1.5", -1.5), (" 2e-3 ", 2e-3), (".5", 0.5),
                                         ("5.", 5.0), ("-0", 0.0), ("inf", float("inf"))])
def test_numbers_in_plain_decimal_notation(text, value):
    assert parse_number(text) == value


@pytest.mark.parametrize("text", ["1_0", "1_000.5", "\u0661\u0662", "0x10", "1e", "", "+-1", "1.5.2", "1d3"])
def test_python_only_number_spellings_are_refused(text):
    float(text) if text in ("1_0", "1_000.5", "\u0661\u0662") else None  # Python itself would take these
    with pytest.raises(ValueError):
        parse_number(text)


URDF = """<robot name="r"><link name="a"/><link name="b"/>
<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
<origin xyz="0 0 {z}"/><limit lower="-1" upper="{upper}" effort="1" velocity="1"/></joint></robot>"""


@pytest.mark.parametrize("field", ["upper", "z"])
def test_urdf_numbers_with_underscores_are_refused(field):
    values = {"upper": "1", "z": "0.1", field: "1_0"}
    assert Robot.from_urdf(URDF.format(upper="1", z="0.1")).dof == 1
    with pytest.raises(URDFError, match="1_0"):
        Robot.from_urdf(URDF.format(**values))
