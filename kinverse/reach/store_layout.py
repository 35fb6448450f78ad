"""The layout of a reachability store and how kinverse knows its own: marker, identity, digests, lock.

See :mod:`kinverse.reach.store` for the layout and what is verified. This module says what
a folder is (absent, empty, kinverse's own store, or something else, with the files in it
kinverse did not write), computes the digests that identify a map and its chunks, and holds
the lock a writing run takes.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kinverse._version import __version__
from kinverse.exceptions import InputError
from kinverse.model.robot import Robot
from kinverse.reach.engine import Job

__all__ = ["FORMAT_KEY", "LOCK", "MARKER", "STORE_FORMAT", "Inspection", "StoreLock", "chunk_digest", "identity",
           "inspect", "metadata", "rotations_digest", "strays_in"]

STORE_FORMAT = 2
FORMAT_KEY = "kinverse_reach"
MARKER = "kinverse_reach.json"
LOCK = "kinverse_reach.lock"
MAGIC = "kinverse_reach_store"
IDENTITY_KEYS = ("format", "robot", "grid", "orientations", "solver", "chunk_voxels", "manipulability_rows",
                 "reach_bound")
VOXEL_ARRAYS = {"count": "int32", "manipulability": "float64", "joint_margin": "float64"}
CHUNK_ARRAYS = {"chunk_seconds": "float64", "done": "bool"}
ARRAYS = (*VOXEL_ARRAYS, *CHUNK_ARRAYS, "digest", "rotations")
OWN_ENTRIES = frozenset({"zarr.json", MARKER, LOCK, *ARRAYS})


# ---------------------------------------------------------------------- identity
def fingerprint(robot: Robot) -> str:
    h = hashlib.sha256()
    for arr in (*robot.compiled.packed_arrays, robot.lower, robot.upper, robot.home):
        h.update(np.ascontiguousarray(arr, dtype=float).tobytes())
    h.update(",".join(robot.joint_names).encode())
    return h.hexdigest()[:32]


def rotations_digest(rotations: NDArray[np.float64]) -> str:
    return hashlib.sha256(np.ascontiguousarray(rotations, dtype="<f8").tobytes()).hexdigest()[:32]


def metadata(job: Job) -> dict[str, Any]:
    """The settings that identify the map (JSON-safe: Python numbers only)."""
    return {
        "format": STORE_FORMAT,
        "robot": {"name": job.robot.name, "dof": job.robot.dof, "joints": list(job.robot.joint_names),
                  "fingerprint": fingerprint(job.robot)},
        "grid": job.grid.describe(),
        "orientations": {"mode": job.mode, "axis": job.axis, "count": job.orientations,
                         "digest": rotations_digest(job.rotations)},
        "solver": {**dict(job.solver), "seed": job.seed},
        "chunk_voxels": job.chunk_voxels,
        "manipulability_rows": list(job.rows),
        "reach_bound": {"centre": list(job.bound[0]),
                        "radius": job.bound[1] if math.isfinite(job.bound[1]) else None},
        "kinverse_version": __version__,
    }


def identity(meta: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps({k: meta.get(k) for k in IDENTITY_KEYS}, sort_keys=True).encode()).hexdigest()


def chunk_digest(token: str, chunk: int, count: NDArray[Any], manip: NDArray[Any], margin: NDArray[Any],
                 seconds: float) -> NDArray[np.uint8]:
    h = hashlib.sha256(token.encode())
    h.update(int(chunk).to_bytes(8, "little"))
    for values, dtype in ((count, "<i4"), (manip, "<f8"), (margin, "<f8"), (np.array([seconds]), "<f8")):
        h.update(np.ascontiguousarray(values, dtype=dtype).tobytes())
    return np.frombuffer(h.digest(), dtype=np.uint8)


# ---------------------------------------------------------------------- what a folder is
@dataclass(frozen=True)
class Inspection:
    """What is at a store path: ``kind`` "absent", "empty", "own" or "foreign"; for an own
    store its settings (None while being created) and the files kinverse did not write."""

    kind: str
    meta: dict[str, Any] | None = None
    strays: tuple[str, ...] = ()
    detail: str = ""


def read_json(path: str) -> Any:
    try:
        with open(path, "rb") as handle:
            return json.loads(handle.read(16 * 2**20))
    except (OSError, ValueError, RecursionError):
        return None


def strays_in(path: str, entries: list[str]) -> tuple[str, ...]:
    """Files under the store that kinverse did not write (chunk keys are digits under ``c/``)."""
    found = [e for e in entries if e not in OWN_ENTRIES]
    for name in ARRAYS:
        folder = os.path.join(path, name)
        if not os.path.isdir(folder) or os.path.islink(folder):
            if os.path.lexists(folder) and name in entries:
                found.append(name)
            continue
        for root, dirs, files in os.walk(folder):
            rel = os.path.relpath(root, folder).split(os.sep)
            for entry in dirs + files:
                parts = [] if rel == ["."] else rel
                full = os.path.join(root, entry)
                ok = (not parts and entry in ("zarr.json", "c")) or (parts and parts[0] == "c" and entry.isdigit())
                if not ok or os.path.islink(full):
                    found.append(os.path.join(name, *parts, entry))
    return tuple(sorted(found))


def inspect(path: str) -> Inspection:
    """Whether ``path`` is absent, an empty folder, kinverse's own store, or something else."""
    if not os.path.lexists(path):
        return Inspection("absent")
    if not os.path.isdir(path) or os.path.islink(path):
        return Inspection("foreign", detail="it is not a folder")
    try:
        entries = os.listdir(path)
    except OSError as exc:
        raise InputError(f"cannot read the store folder {path!r}: {exc.strerror or exc}") from None
    if not entries:
        return Inspection("empty")
    marker = read_json(os.path.join(path, MARKER))
    meta = None
    if isinstance(marker, dict) and marker.get(MAGIC) is not None and isinstance(marker.get("meta"), dict):
        meta = marker["meta"]
    else:
        root = read_json(os.path.join(path, "zarr.json"))
        attrs = root.get("attributes") if isinstance(root, dict) else None
        if isinstance(attrs, dict) and isinstance(attrs.get(FORMAT_KEY), dict):
            meta = attrs[FORMAT_KEY]  # a store of format 1, before the marker
        elif not (os.path.isfile(os.path.join(path, MARKER)) or set(entries) <= {LOCK}):
            return Inspection("foreign", detail="it holds no kinverse store marker")
    return Inspection("own", meta, strays_in(path, entries))


def foreign(path: str, detail: str) -> InputError:
    return InputError(f"{path!r} exists and is not a kinverse reachability store ({detail}); kinverse neither "
                      "resumes nor deletes it: choose another store path")


# ---------------------------------------------------------------------- the lock
@dataclass
class StoreLock:
    """An exclusive ``flock`` on the store's lock file, held while a run writes the store."""

    fd: int | None

    @classmethod
    def acquire(cls, path: str) -> StoreLock:
        """Lock the store folder ``path`` (which must exist).

        Raises:
            InputError: if another process holds the lock.
        """
        try:
            import fcntl
        except ImportError:  # no flock (Windows): one run per store is then the user's care
            return cls(None)
        name = os.path.join(path, LOCK)
        try:
            fd = os.open(name, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0), 0o666)
        except OSError as exc:
            raise InputError(f"cannot lock the store {path!r}: {exc.strerror or exc}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 64).decode(errors="replace").strip()
            os.close(fd)
            raise InputError(f"the store {path!r} is in use by another kinverse run"
                             f"{f' (process {holder})' if holder else ''}; wait for it to finish, "
                             "or choose another store path") from None
        except OSError:  # a file system without locks: proceed unlocked
            return cls(fd)
        os.ftruncate(fd, 0)
        os.write(fd, str(os.getpid()).encode())
        return cls(fd)

    def release(self) -> None:
        if self.fd is not None:
            os.close(self.fd)  # closing the descriptor releases the flock
            self.fd = None
