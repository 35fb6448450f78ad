"""The reachability store: a Zarr folder kinverse can resume, verify and, when it is its own, replace.

Layout (format 2, constants in :mod:`kinverse.reach.store_layout`), all under the store folder:

- ``kinverse_reach.json``: the marker, written first: the map's settings (``meta``) and
  their digest (``identity``). A folder is kinverse's own store when it holds a valid
  marker (or, for a store of an older kinverse, the settings in the group's attributes)
  and nothing kinverse does not write.
- ``kinverse_reach.lock``: held (``flock``) by the one run that writes the store; another
  run finds the store in use and says so.
- ``zarr.json``: the Zarr group, its attributes the same settings (for other Zarr readers).
- arrays ``count``, ``manipulability``, ``joint_margin`` (per voxel, one Zarr chunk per map
  chunk), ``chunk_seconds``, ``done``, ``digest`` (per map chunk) and ``rotations``.

Integrity: each map chunk's data carries a SHA-256 digest of (identity, chunk index, its
count, manipulability, joint margin and seconds, little-endian). A chunk is done only when
its ``done`` flag is set, its data can be read and the digest matches; anything else
(a deleted, truncated, flipped or foreign chunk file, a deleted or resized array, garbage
metadata) is "not done": a resume recomputes it, and :func:`read_store` refuses the store
naming what is wrong. The rotations are checked against the digest in the settings.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kinverse._io import write_atomic
from kinverse.exceptions import InputError, require
from kinverse.reach.engine import ChunkResult, Job
from kinverse.reach.store_layout import (
    ARRAYS,
    CHUNK_ARRAYS,
    FORMAT_KEY,
    IDENTITY_KEYS,
    MAGIC,
    MARKER,
    STORE_FORMAT,
    VOXEL_ARRAYS,
    StoreLock,
    chunk_digest,
    foreign,
    identity,
    inspect,
    metadata,
    read_json,
    rotations_digest,
    strays_in,
)

__all__ = ["Store", "metadata", "read_store"]


# ---------------------------------------------------------------------- reading
Spec = tuple[tuple[int, ...], tuple[int, ...], str]  # shape, chunks, dtype


def _expected(job_chunks: int, voxels: int, chunk_voxels: int, orientations: int) -> dict[str, Spec]:
    specs: dict[str, Spec] = {name: ((voxels,), (chunk_voxels,), dtype) for name, dtype in VOXEL_ARRAYS.items()}
    specs.update({name: ((job_chunks,), (1,), dtype) for name, dtype in CHUNK_ARRAYS.items()})
    specs["digest"] = ((job_chunks, 32), (1, 32), "uint8")
    specs["rotations"] = ((orientations, 3, 3), (orientations, 3, 3), "float64")
    return specs


def _open_array(group: Any, name: str, spec: Spec) -> tuple[Any, str]:
    """(the array, "") or (None, what is wrong with it)."""
    shape, chunks, dtype = spec
    try:
        arr = group[name]
        got = (tuple(arr.shape), tuple(arr.chunks), str(arr.dtype))
    except Exception as exc:  # noqa: BLE001  # zarr raises KeyError, ValueError, JSON and codec errors
        return None, f"array {name!r} is missing or its metadata is unreadable ({type(exc).__name__})"
    if got != (shape, chunks, dtype):
        return None, (f"array {name!r} has shape {got[0]}, chunks {got[1]}, type {got[2]}; the map needs "
                      f"{shape}, {chunks}, {dtype}")
    return arr, ""


def _read_chunked(arr: Any, spans: list[tuple[int, int]], out: NDArray[Any]) -> NDArray[np.bool_]:
    """Read ``arr`` into ``out``; which spans (map chunks) could not be read."""
    bad = np.zeros(len(spans), dtype=bool)
    with contextlib.suppress(Exception):  # a damaged chunk: read the rest chunk by chunk
        out[...] = arr[...]
        return bad
    for c, (lo, hi) in enumerate(spans):
        try:
            out[lo:hi] = arr[lo:hi]
        except Exception:  # noqa: BLE001  # truncated, flipped, empty or not a file
            out[lo:hi] = 0
            bad[c] = True
    return bad


@dataclass
class _Contents:
    count: NDArray[np.int32]
    manip: NDArray[np.float64]
    margin: NDArray[np.float64]
    seconds: NDArray[np.float64]
    done: NDArray[np.bool_]
    rotations: NDArray[np.float64] | None
    problems: list[str] = field(default_factory=list)


def _load(group: Any, meta: dict[str, Any], token: str) -> _Contents:
    """Everything readable from the group; ``done`` only where the chunk verifies."""
    voxels = int(np.prod(meta["grid"]["shape"]))
    c = int(meta["chunk_voxels"])
    n_chunks = -(-voxels // c)
    spans = [(k * c, min(voxels, (k + 1) * c)) for k in range(n_chunks)]
    K = int(meta["orientations"]["count"])
    out = _Contents(np.zeros(voxels, np.int32), np.zeros(voxels), np.zeros(voxels), np.zeros(n_chunks),
                    np.zeros(n_chunks, bool), None)
    bad = np.zeros(n_chunks, dtype=bool)
    flags = np.zeros(n_chunks, dtype=bool)
    digests = np.zeros((n_chunks, 32), dtype=np.uint8)
    targets: dict[str, NDArray[Any]] = {"count": out.count, "manipulability": out.manip, "joint_margin": out.margin,
               "chunk_seconds": out.seconds, "done": flags, "digest": digests}
    unit = [(k, k + 1) for k in range(n_chunks)]
    for name, spec in _expected(n_chunks, voxels, c, K).items():
        arr, problem = _open_array(group, name, spec)
        if arr is None:
            out.problems.append(problem)
            if name != "rotations":
                bad[:] = True
            continue
        if name == "rotations":
            try:
                rotations = np.asarray(arr[...], dtype=float)
            except Exception:  # noqa: BLE001  # a damaged chunk
                out.problems.append("the rotations cannot be read (a damaged chunk)")
                continue
            if rotations_digest(rotations) != meta["orientations"]["digest"]:
                out.problems.append("the rotations do not match the map's settings (a damaged or replaced chunk)")
                continue
            out.rotations = rotations
            continue
        bad |= _read_chunked(arr, spans if name in VOXEL_ARRAYS else unit, targets[name])
    for k, (lo, hi) in enumerate(spans):
        if flags[k] and not bad[k]:
            expected = chunk_digest(token, k, out.count[lo:hi], out.manip[lo:hi], out.margin[lo:hi], out.seconds[k])
            out.done[k] = np.array_equal(expected, digests[k])
        if not out.done[k]:
            out.count[lo:hi] = 0
            out.manip[lo:hi] = 0.0
            out.margin[lo:hi] = 0.0
            out.seconds[k] = 0.0
    return out


def read_store(path: str) -> tuple[dict[str, Any], _Contents]:
    """The settings and arrays of a finished, intact store.

    Raises:
        InputError: naming the store and what is wrong: not a store, not a kinverse store,
            a store of another format, unreadable metadata, a missing, resized or damaged
            array, damaged rotations, or chunks missing or damaged.
    """
    zarr = require("zarr", "reach")
    state = inspect(path)
    if state.kind in ("absent", "empty"):
        raise InputError(f"{path!r} is not a kinverse reachability store ({'nothing there' if state.kind == 'absent' else 'an empty folder'})")
    if state.kind == "foreign":
        raise InputError(f"{path!r} is not a kinverse reachability store ({state.detail})")
    meta = state.meta
    if meta is None:
        raise InputError(f"the store {path!r} holds no map yet (a run is creating it, or stopped before it "
                         "began); run reachability() with its settings to make it")
    if meta.get("format") != STORE_FORMAT:
        raise InputError(f"the store {path!r} was written by another kinverse (store format {meta.get('format')!r}, "
                         f"this one reads {STORE_FORMAT}, with chunk digests); make it again with reachability()")
    root = read_json(os.path.join(path, "zarr.json"))
    if not (isinstance(root, dict) and root.get("node_type") == "group"):
        raise InputError(f"the store {path!r} is damaged: its group metadata (zarr.json) is unreadable; run "
                         "reachability() again with the same settings to repair it")
    try:
        group = zarr.open_group(path, mode="r")
    except Exception as exc:  # noqa: BLE001  # zarr raises several types for damaged metadata
        raise InputError(f"the store {path!r} is damaged: it cannot be opened as a Zarr group "
                         f"({type(exc).__name__}); run reachability() again with the same settings to repair it") from None
    contents = _load(group, meta, identity(meta))
    if contents.problems:
        raise InputError(f"the store {path!r} is damaged: {'; '.join(contents.problems)}; run reachability() "
                         "again with the same settings to repair it")
    missing = np.flatnonzero(~contents.done)
    if missing.size:
        listed = ", ".join(str(int(k)) for k in missing[:10]) + (", ..." if missing.size > 10 else "")
        raise InputError(f"the store {path!r} is incomplete: {missing.size} of {contents.done.size} chunks missing "
                         f"or damaged (chunk{'s' if missing.size > 1 else ''} {listed}); run reachability() again "
                         "with the same settings to compute them")
    return meta, contents


# ---------------------------------------------------------------------- writing
class Store:
    """A store opened for one run: locked, verified, repaired, and written chunk by chunk.

    Args:
        path: The store folder.
        job: The map's job.
        meta: Its settings (:func:`metadata`).
        overwrite: Replace an own store made for other settings (never a foreign folder,
            nor an own store that holds files kinverse did not write).

    Raises:
        InputError: for a foreign folder, a store in use by another run, one made for other
            settings (without ``overwrite``), or a folder that cannot be written.
    """

    def __init__(self, path: str, job: Job, meta: dict[str, Any], overwrite: bool) -> None:
        self.path, self.job, self.meta = path, job, meta
        self.token = identity(meta)
        state = inspect(path)
        if state.kind == "foreign":
            raise foreign(path, state.detail)
        try:
            os.makedirs(path, exist_ok=True)
        except OSError as exc:
            raise InputError(f"cannot create the store {path!r}: {exc.strerror or exc}") from None
        self.lock = StoreLock.acquire(path)
        try:
            self._prepare(overwrite)
        except BaseException:
            self.lock.release()
            raise

    def _prepare(self, overwrite: bool) -> None:
        path = self.path
        state = inspect(path)  # again, now that no other run can change it
        if state.kind == "foreign":
            raise foreign(path, state.detail)
        stored = state.meta
        if stored is not None and identity(stored) != self.token:
            differ = [k for k in IDENTITY_KEYS
                      if json.dumps(stored.get(k), sort_keys=True) != json.dumps(self.meta[k], sort_keys=True)]
            if not overwrite:
                details = "; ".join(f"{k}: store has {json.dumps(stored.get(k), sort_keys=True)[:200]}, this run has "
                                    f"{json.dumps(self.meta[k], sort_keys=True)[:200]}" for k in differ)
                raise InputError(f"the store {path!r} was written for another {', '.join(differ)} and cannot be "
                                 f"resumed by this run ({details}); use another path or overwrite=True "
                                 "(--overwrite) to replace it")
            if state.strays:
                raise InputError(f"the store {path!r} also holds files kinverse did not write "
                                 f"({', '.join(state.strays[:5])}{', ...' if len(state.strays) > 5 else ''}); "
                                 "it is not deleted: move them out, or choose another store path")
            for entry in (*ARRAYS, "zarr.json", MARKER):
                full = os.path.join(path, entry)
                if os.path.isdir(full) and not os.path.islink(full):
                    shutil.rmtree(full)
                elif os.path.lexists(full):
                    os.unlink(full)
        self._open_or_repair()

    def _open_or_repair(self) -> None:
        zarr = require("zarr", "reach")
        path, job, meta = self.path, self.job, self.meta
        write_atomic(os.path.join(path, MARKER), lambda tmp: _write_json(tmp, {
            MAGIC: STORE_FORMAT, "identity": self.token, "meta": meta}))
        root = read_json(os.path.join(path, "zarr.json"))
        attrs = root.get("attributes") if isinstance(root, dict) else None
        if not (isinstance(root, dict) and root.get("node_type") == "group" and root.get("zarr_format") == 3
                and isinstance(attrs, dict) and attrs.get(FORMAT_KEY) == meta):
            # The group's own metadata, as Zarr v3 writes it: repaired in place, arrays kept.
            write_atomic(os.path.join(path, "zarr.json"), lambda tmp: _write_json(tmp, {
                "attributes": {FORMAT_KEY: meta}, "zarr_format": 3, "consolidated_metadata": None,
                "node_type": "group"}))
        try:
            group = zarr.open_group(path, mode="r+")
        except Exception as exc:  # noqa: BLE001
            raise InputError(f"cannot open the store {path!r} for writing ({type(exc).__name__}: {exc})") from None
        specs = _expected(job.chunks, job.grid.size, job.chunk_voxels, job.orientations)
        created = set()
        for name, spec in specs.items():
            arr, _ = _open_array(group, name, spec)
            if arr is None:
                created.add(name)
                full = os.path.join(path, name)
                strays = [e for e in _array_strays(path, name)]
                if strays:
                    raise InputError(f"the store {path!r} needs its array {name!r} rebuilt, but that folder holds "
                                     f"files kinverse did not write ({', '.join(strays[:5])}); move them out, "
                                     "or choose another store path")
                if os.path.isdir(full) and not os.path.islink(full):
                    shutil.rmtree(full)
                elif os.path.lexists(full):
                    os.unlink(full)
                shape, chunks, dtype = spec
                group.create_array(name, shape=shape, chunks=chunks, dtype=dtype, fill_value=0)
        rotations = group["rotations"]
        try:
            ok = np.array_equal(np.asarray(rotations[...]), job.rotations)
        except Exception:  # noqa: BLE001  # a damaged chunk
            ok = False
        if not ok:
            self._clear_chunk_keys("rotations", None)
            rotations[...] = job.rotations
        self.group = group
        flags = os.path.join(path, "done", "c")
        if created & {"done", "digest"} or not (os.path.isdir(flags) and os.listdir(flags)):
            # Nothing can be done yet: no need to read thousands of absent chunks.
            self.count, self.manip = np.zeros(job.grid.size, np.int32), np.zeros(job.grid.size)
            self.margin, self.seconds = np.zeros(job.grid.size), np.zeros(job.chunks)
            self.done = np.zeros(job.chunks, dtype=bool)
            return
        contents = _load(group, meta, self.token)
        self.count, self.manip, self.margin = contents.count, contents.manip, contents.margin
        self.seconds, self.done = contents.seconds, contents.done
        for k in np.flatnonzero(~self.done):
            for name in (*VOXEL_ARRAYS, *CHUNK_ARRAYS, "digest"):
                self._clear_chunk_keys(name, int(k))

    def _clear_chunk_keys(self, name: str, chunk: int | None) -> None:
        """Remove what sits where a chunk file must be written but is no file (a folder)."""
        base = os.path.join(self.path, name, "c")
        keys = [os.path.join(base, str(chunk))] if chunk is not None else []
        if chunk is None and os.path.isdir(base):
            keys = [os.path.join(base, e) for e in os.listdir(base)]
        for key in keys:
            if chunk is not None and os.path.isdir(key) and not os.path.islink(key):
                shutil.rmtree(key)
            elif chunk is None and os.path.lexists(key):
                with contextlib.suppress(OSError):
                    shutil.rmtree(key) if os.path.isdir(key) else os.unlink(key)

    def write(self, result: ChunkResult) -> None:
        """Store one chunk's result; flagged done only once its data and digest are on disk."""
        chunk, count, manip, margin, seconds = result
        lo, hi = self.job.span(chunk)
        g = self.group
        try:
            g["count"][lo:hi] = count
            g["manipulability"][lo:hi] = manip
            g["joint_margin"][lo:hi] = margin
            g["chunk_seconds"][chunk] = seconds
            g["digest"][chunk] = chunk_digest(self.token, chunk, count, manip, margin, seconds)
            g["done"][chunk] = True
        except OSError as exc:
            raise InputError(f"cannot write chunk {chunk} to the store {self.path!r}: {exc.strerror or exc}") from None

    def close(self) -> None:
        self.lock.release()


def _array_strays(path: str, name: str) -> list[str]:
    return [e for e in strays_in(path, [name]) if e.startswith(name + os.sep) or e == name]


def _write_json(path: str, data: Any) -> None:
    with open(path, "w", encoding="utf-8") as handle:
        json.dump(data, handle, indent=2, sort_keys=True)
