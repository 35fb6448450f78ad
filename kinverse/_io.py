"""Files read and written safely, and a progress display for long runs.

Reading: every file kinverse reads (path files, URDF, MJCF) goes through
:func:`read_file`: regular files only (a FIFO would block forever, a device such as
``/dev/zero`` would never end), opened without blocking and checked again with ``fstat``
on the open descriptor (so a path swapped for a FIFO after the first check cannot block
either), and read with a size cap counted in bytes actually read, not trusted from
``stat``. Numbers in text files are read by :func:`parse_number`: plain ASCII decimal
notation only (Python's ``float`` would also take ``"1_0"`` as 10 and Arabic-Indic digits).

Writing: every output file is written to a temporary name in its folder and renamed when
complete, so an interrupted run never leaves a truncated file that looks complete; an
existing file is replaced only when the caller says so (``force``).
"""

from __future__ import annotations

import os
import pathlib
import re
import stat
import sys
import time
import uuid
from collections.abc import Callable, Iterable, Iterator
from typing import TextIO, TypeVar

from kinverse.exceptions import InputError

__all__ = ["parse_number", "prepare_folder", "progress", "read_file", "read_text", "write_atomic"]

T = TypeVar("T")

_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))
# Decimal notation as a spreadsheet or a C program writes it, plus inf/nan words (refused
# later as non-finite with a clearer message); ASCII digits only.
_NUMBER = re.compile(r"\s*[+-]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|inf|infinity|nan)\s*", re.ASCII | re.IGNORECASE)


def _kind(mode: int) -> str:
    return next((text for test, text in _KINDS if test(mode)), "of another kind")


def read_file(path: str | os.PathLike[str], limit: int, what: str,
              error: type[Exception] = InputError) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes, or a clear ``error``.

    Args:
        path: The file; symbolic links are followed, but what they lead to must be a
            regular file.
        limit: Largest size accepted [bytes].
        what: What the file is, for messages ("path file", "URDF file").
        error: The kinverse exception class to raise.

    Raises:
        error: if the file does not exist or cannot be read, is a folder, a FIFO, a device
            or a socket, or is larger than ``limit`` bytes.
    """
    name = os.fspath(path)
    if isinstance(name, bytes):
        name = os.fsdecode(name)
    try:
        # A first look without opening: opening some devices has effects of its own.
        mode = os.stat(name).st_mode
    except (OSError, ValueError) as exc:  # ValueError: a NUL character in the path
        raise error(f"cannot read {what} {name!r}: {getattr(exc, 'strerror', None) or exc}") from None
    if not stat.S_ISREG(mode):
        raise error(f"cannot read {what} {name!r}: it is {_kind(mode)}, not a regular file")
    try:
        # O_NONBLOCK: should the path have become a FIFO since, opening it does not wait for a writer.
        fd = os.open(name, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
                     | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise error(f"cannot read {what} {name!r}: {exc.strerror or exc}") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise error(f"cannot read {what} {name!r}: it is {_kind(info.st_mode)}, not a regular file")
        if info.st_size > limit:
            raise error(f"{what} {name!r} is {info.st_size} bytes, above the limit of {limit}")
        chunks = []
        total = 0
        try:
            while total <= limit:
                block = os.read(fd, min(1 << 20, limit + 1 - total))
                if not block:
                    break
                chunks.append(block)
                total += len(block)
        except OSError as exc:
            raise error(f"cannot read {what} {name!r}: {exc.strerror or exc}") from None
        if total > limit:  # it grew while being read
            raise error(f"{what} {name!r} is more than {limit} bytes, above the limit of {limit}")
        return b"".join(chunks)
    finally:
        os.close(fd)


def read_text(path: str | os.PathLike[str], limit: int, what: str, error: type[Exception] = InputError) -> str:
    """:func:`read_file` decoded as UTF-8 (a leading byte-order mark, as spreadsheets write, dropped).

    Raises:
        error: as :func:`read_file`, or if the file is not UTF-8 text.
    """
    data = read_file(path, limit, what, error)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"{what} {os.fspath(path)!r} is not UTF-8 text (byte {exc.start})") from None


def parse_number(text: str) -> float:
    """A number written in a text file, as a float.

    Plain decimal notation with ASCII digits (``-1.5``, ``2e-3``, ``.5``, ``inf``, ``nan``);
    Python's ``float`` would also accept ``"1_0"`` (as 10), non-ASCII digits and other
    forms no file format kinverse reads uses, so those are refused.

    Raises:
        ValueError: if ``text`` is not such a number.
    """
    if not _NUMBER.fullmatch(text):
        raise ValueError(f"not a number: {text[:40]!r}")
    return float(text)


def prepare_folder(folder: str | os.PathLike[str], names: Iterable[str], force: bool) -> pathlib.Path:
    """Create ``folder`` if needed and check that the files to be written may be written.

    Args:
        folder: Output folder.
        names: File names (inside the folder) the run will write.
        force: Allow replacing existing files.

    Raises:
        InputError: if the folder cannot be created or written, or a file exists and
            ``force`` is false.
    """
    path = pathlib.Path(folder)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise InputError(f"output path {str(path)!r} exists and is not a folder") from None
    except OSError as exc:
        raise InputError(f"cannot create output folder {str(path)!r}: {exc.strerror or exc}") from None
    if not path.is_dir():
        raise InputError(f"output path {str(path)!r} is not a folder")
    if not os.access(path, os.W_OK | os.X_OK):
        raise InputError(f"output folder {str(path)!r} is not writable")
    existing = sorted(name for name in names if (path / name).exists())
    if existing and not force:
        raise InputError(f"{len(existing)} output files already exist in {str(path)!r} "
                         f"({', '.join(existing[:4])}{', ...' if len(existing) > 4 else ''}); "
                         "use --force (force=True) to replace them")
    return path


def write_atomic(path: str | os.PathLike[str], write: Callable[[str], None]) -> pathlib.Path:
    """Write a file through ``write(temporary_path)``, then rename it into place.

    Args:
        path: Final file path.
        write: Called with a temporary path in the same folder; it writes the content.

    Returns:
        The final path.
    """
    final = pathlib.Path(path)
    # A unique name created exclusively, with the mode (0666 less the umask) any new file
    # gets; mkstemp would leave the result readable by its owner only.
    temporary = str(final.parent / f".{final.name}.{uuid.uuid4().hex}.part")
    os.close(os.open(temporary, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666))
    try:
        write(temporary)
        os.replace(temporary, final)
    except BaseException:
        try:
            os.unlink(temporary)
        except OSError:
            pass
        raise
    return final


def progress(items: Iterable[T], total: int, label: str, stream: TextIO | None = None,
             enabled: bool | None = None) -> Iterator[T]:
    """Yield ``items`` while drawing a one-line progress bar on a terminal.

    The bar is drawn only when ``stream`` (stderr by default) is a terminal, unless
    ``enabled`` says otherwise, so logs and pipes get no control characters.
    """
    stream = sys.stderr if stream is None else stream
    show = stream.isatty() if enabled is None else enabled
    start = time.perf_counter()
    done = 0
    for item in items:
        yield item
        done += 1
        if show:
            width = 30
            filled = int(width * done / max(total, 1))
            elapsed = time.perf_counter() - start
            stream.write(f"\r{label} [{'#' * filled}{'.' * (width - filled)}] {done}/{total} {elapsed:5.1f} s")
            stream.flush()
    if show:
        stream.write("\n")
        stream.flush()
