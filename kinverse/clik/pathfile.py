"""Timed paths of tool poses read from CSV or JSON files, for ``kinverse track --path``.

A path file lists samples of a desired tool path: times [s] strictly increasing,
positions [m] and optionally unit quaternions (order wxyz). Files come from outside, so
every value is checked and every problem named with its line or sample.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import pathlib
import warnings

import numpy as np

from kinverse._io import read_text
from kinverse.exceptions import InputError
from kinverse.transforms import so3_exp_batch, so3_log_batch

__all__ = ["MAX_COORDINATE", "MAX_PATH_BYTES", "path_poses", "read_path_file", "resample"]

#: Largest coordinate accepted in a path file [m]: beyond it the file is not a robot path.
MAX_COORDINATE = 1.0e3
#: Largest path file read [bytes].
MAX_PATH_BYTES = 64 * 2**20
_PATH_COLUMNS = ("t", "x", "y", "z")
_QUATERNION_COLUMNS = ("qw", "qx", "qy", "qz")


def read_path_file(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Read a timed path of tool positions (and optional orientations) from CSV or JSON.

    CSV: a header line naming the columns ``t,x,y,z`` and optionally ``qw,qx,qy,qz`` (a
    quaternion, order wxyz), in any order, then one sample per line. JSON: a list of
    objects with the same keys, one per sample. Times [s] strictly increase; positions [m].

    Args:
        path: A ``.csv`` or ``.json`` file.

    Returns:
        ``(t, xyz, quaternions)``: times (N,), positions (N, 3) and unit quaternions
        (N, 4) wxyz, or ``None`` when the file has no orientation columns.

    Raises:
        InputError: for an unreadable file or one that is not a regular file (a FIFO, a
            device), an unknown format, wrong or missing columns, non-numbers (including
            Python-only spellings such as ``1_0``), NaN or infinite values, coordinates
            beyond 1 km, quaternions far from unit norm, fewer than two samples, or times
            that do not increase.
    """
    p = pathlib.Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".csv", ".json"):
        raise InputError(f"path file {str(p)!r}: expected a .csv or .json file, "
                         f"got {suffix or 'no extension'!r}")
    text = read_text(p, MAX_PATH_BYTES, "path file")
    where = f"path file {str(p)!r}"
    if suffix == ".csv":
        columns, data = _csv_rows(text, where)
    else:
        columns, data = _json_rows(text, where)
    expected = set(_PATH_COLUMNS)
    with_quaternion = expected | set(_QUATERNION_COLUMNS)
    if set(columns) not in (expected, with_quaternion) or len(set(columns)) != len(columns):
        raise InputError(f"{where}: columns must be t,x,y,z or t,x,y,z,qw,qx,qy,qz; got {','.join(columns)}")
    data = data.reshape(len(data), len(columns))
    if len(data) < 2:
        raise InputError(f"{where}: needs at least two samples, got {len(data)}")
    bad = np.argwhere(~np.isfinite(data))
    if bad.size:
        row, col = bad[0]
        raise InputError(f"{where}: sample {row + 1} has a non-finite {columns[col]} ({data[row, col]})")
    index = {name: i for i, name in enumerate(columns)}
    t = data[:, index["t"]]
    xyz = data[:, [index["x"], index["y"], index["z"]]]
    huge = np.argwhere(np.abs(xyz) > MAX_COORDINATE)
    if huge.size:
        row, col = huge[0]
        raise InputError(f"{where}: sample {row + 1} has {'xyz'[col]} = {xyz[row, col]:g} m, beyond "
                         f"{MAX_COORDINATE:g} m: not a robot path (positions are in metres)")
    if abs(t).max() > 1e7:
        raise InputError(f"{where}: times must be in seconds, within 1e7 s, got {abs(t).max():g}")
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0])
        raise InputError(f"{where}: times must strictly increase; sample {k + 2} has t = {t[k + 1]:g} "
                         f"after t = {t[k]:g}")
    quaternions = None
    if len(columns) == 8:
        quaternions = data[:, [index[c] for c in _QUATERNION_COLUMNS]]
        norms = np.linalg.norm(quaternions, axis=1)
        off = np.flatnonzero(np.abs(norms - 1.0) > 1e-3)
        if off.size:
            raise InputError(f"{where}: sample {off[0] + 1} has a quaternion of norm {norms[off[0]]:.6g}; "
                             "expected unit quaternions (qw, qx, qy, qz)")
        quaternions = quaternions / norms[:, None]
    return t, xyz, quaternions


def _line_of(text: str, position: int) -> int:
    return text.count("\n", 0, position) + 1


def _csv_rows(text: str, where: str) -> tuple[list[str], np.ndarray]:
    # Python's float() also reads "1_0" as 10 and non-ASCII digits; no spreadsheet writes
    # either, so both are refused here, once, for the whole file.
    if "_" in text:
        raise InputError(f"{where}: line {_line_of(text, text.index('_'))} has an underscore; numbers are "
                         "written in plain decimal notation (1_0 is not 10)")
    if not text.isascii():
        first = next(i for i, ch in enumerate(text) if not ch.isascii())
        raise InputError(f"{where}: line {_line_of(text, first)} has a non-ASCII character {text[first]!r}; "
                         "a path file holds a header and plain decimal numbers")
    header_line, _, body = text.partition("\n")
    if '"' not in header_line and body.strip():
        # numpy's parser reads a clean file several times faster than the csv module; any
        # irregularity (quotes, a wrong field count, a non-number) goes to the careful
        # reader below, which names the line.
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                data = np.loadtxt(io.StringIO(body), delimiter=",", comments=None, ndmin=2, dtype=float)
        except (ValueError, UserWarning):
            pass
        else:
            columns = [c.strip().lower() for c in header_line.split(",")]
            if data.shape[1] == len(columns):
                return columns, data
    return _csv_rows_careful(text, where)


def _csv_rows_careful(text: str, where: str) -> tuple[list[str], np.ndarray]:
    reader = csv.reader(io.StringIO(text))
    try:
        header = next(reader)
    except StopIteration:
        raise InputError(f"{where} is empty; expected a header line t,x,y,z[,qw,qx,qy,qz]") from None
    except csv.Error as exc:
        raise InputError(f"{where}: not a CSV file ({exc})") from None
    columns = [c.strip().lower() for c in header]
    rows: list[list[float]] = []
    try:
        for line_number, fields in enumerate(reader, start=2):
            if not fields or all(not f.strip() for f in fields):
                continue
            if len(fields) != len(columns):
                raise InputError(f"{where}: line {line_number} has {len(fields)} fields, "
                                 f"the header {len(columns)}")
            try:
                rows.append([float(f) for f in fields])
            except ValueError:
                raise InputError(f"{where}: line {line_number} has a field that is not a number: "
                                 f"{','.join(fields)[:80]!r}") from None
    except csv.Error as exc:
        raise InputError(f"{where}: not a CSV file ({exc})") from None
    return columns, np.array(rows, dtype=float).reshape(len(rows), len(columns))


def _json_rows(text: str, where: str) -> tuple[list[str], np.ndarray]:
    try:
        samples = json.loads(text)
    except (ValueError, RecursionError) as exc:  # ValueError: also an integer of more than 4300 digits
        raise InputError(f"{where}: not valid JSON ({str(exc)[:80]})") from None
    if not isinstance(samples, list) or not samples or not all(isinstance(s, dict) for s in samples):
        raise InputError(f"{where}: expected a JSON list of objects with keys t, x, y, z "
                         "[, qw, qx, qy, qz], one per sample")
    columns = list(samples[0])
    rows = []
    for k, sample in enumerate(samples, start=1):
        if set(sample) != set(columns):
            raise InputError(f"{where}: sample {k} has keys {sorted(sample)}, sample 1 has {sorted(columns)}")
        row = []
        for name in columns:
            value = sample[name]
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(f"{where}: sample {k} has a {name} that is not a number: "
                                 f"{str(value)[:40]!r}")
            try:
                row.append(float(value))
            except OverflowError:  # an integer beyond the float range
                raise InputError(f"{where}: sample {k} has a {name} of {len(str(abs(value)))} digits, "
                                 "beyond the range of a float") from None
        rows.append(row)
    return [c.lower() for c in columns], np.array(rows, dtype=float).reshape(len(rows), len(columns))


def path_poses(xyz: np.ndarray, quaternions: np.ndarray | None, rotation: np.ndarray) -> np.ndarray:
    """Poses (N, 4, 4) of a path read by :func:`read_path_file`, all at once.

    Args:
        xyz: Positions (N, 3) [m].
        quaternions: Unit quaternions (N, 4) wxyz, or None to hold ``rotation``.
        rotation: The tool rotation (3, 3) held where the file gives no orientation.
    """
    poses = np.zeros((len(xyz), 4, 4))
    poses[:, 3, 3] = 1.0
    poses[:, :3, 3] = xyz
    if quaternions is None:
        poses[:, :3, :3] = rotation
        return poses
    w, x, y, z = (quaternions / np.linalg.norm(quaternions, axis=1, keepdims=True)).T
    # The matrix of kinverse.transforms.quaternion_to_matrix, for every sample.
    poses[:, :3, :3] = np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=-2)
    return poses


def resample(t: np.ndarray, poses: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Samples every dt from t[0] to t[-1]: positions linearly, orientations by slerp.

    Args:
        t: Times (N,) [s], strictly increasing.
        poses: Poses (N, 4, 4) at those times.
        dt: Step [s] of the result.

    Returns:
        ``(times, poses)``: times (M,) from 0 and the poses (M, 4, 4) at them.

    Raises:
        InputError: when the result would have more than 2,000,000 samples.
    """

    span = float(t[-1] - t[0])
    if not span >= dt:
        raise InputError(f"the path lasts {span:g} s, shorter than one step of {dt:g} s")
    count = math.floor(span / dt + 1e-9) + 1
    if count > 2_000_000:
        raise InputError(f"the path lasts {span:g} s: at --dt {dt:g} s that is {count} steps, over the "
                         "limit of 2,000,000; use a larger --dt")
    times = t[0] + dt * np.arange(count)
    if times[-1] < t[-1] - 1e-9 * max(1.0, span):
        times = np.append(times, t[-1])
    out = np.zeros((times.size, 4, 4))
    out[:, 3, 3] = 1.0
    for axis in range(3):
        out[:, axis, 3] = np.interp(times, t, poses[:, axis, 3])
    R = poses[:, :3, :3]
    if np.array_equal(R, np.broadcast_to(R[0], R.shape)):
        out[:, :3, :3] = R[0]  # a held orientation (a file of positions): nothing to slerp
        return times - t[0], out
    segment = np.clip(np.searchsorted(t, times, side="right") - 1, 0, t.size - 2)
    s = (times - t[segment]) / (t[segment + 1] - t[segment])
    # R(s) = R_k exp(s log(R_k^T R_k+1)) on segment k, every sample at once.
    logs = so3_log_batch(np.swapaxes(R[:-1], 1, 2) @ R[1:])
    out[:, :3, :3] = R[segment] @ so3_exp_batch(s[:, None] * logs[segment])
    return times - t[0], out
