"""Integrity of the reachability store: every way of damaging it either resumes to the clean
map, bit for bit, or is refused by a kinverse error naming the store; kinverse deletes only
what it identifies as its own store.

The damage cases here are the figures quoted in docs/reliability.md.
"""

from __future__ import annotations

import json
import os
import shutil

import numpy as np
import pytest
import zarr

from kinverse import robots
from kinverse.exceptions import InputError, KinverseError
from kinverse.reach import ReachabilityMap, reachability

BOX = [[0.2, -0.3, 0.2], [0.7, 0.3, 0.7]]
KWARGS = {"region": BOX, "voxel": 0.2, "orientations": 6, "chunk_voxels": 5, "scheduler": "in-process"}
CHUNK = 1  # a chunk with reached voxels (count > 0), so that losing its data changes the map


@pytest.fixture(scope="module")
def panda():
    return robots.load("panda")


@pytest.fixture(scope="module")
def clean(panda, tmp_path_factory):
    """A finished store (kept pristine; each test damages a copy) and its map."""
    path = tmp_path_factory.mktemp("clean") / "clean.zarr"
    rmap = reachability(panda, **KWARGS, store=str(path))
    assert rmap.count.ravel()[5 * CHUNK:5 * CHUNK + 5].sum() > 0
    return path, rmap


@pytest.fixture(scope="module")
def other(panda, tmp_path_factory):
    """A finished store of the same grid made with other solver tolerances."""
    path = tmp_path_factory.mktemp("other") / "other.zarr"
    rmap = reachability(panda, **{**KWARGS, "position_tolerance": 1e-3, "orientation_tolerance": 1e-2},
                        store=str(path))
    return path, rmap


def _same(a: ReachabilityMap, b: ReachabilityMap) -> None:
    for name in ("count", "manipulability", "joint_margin", "rotations"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def _copy(clean, tmp_path):
    path = tmp_path / "damaged.zarr"
    shutil.copytree(clean[0], path)
    return path


def _chunk(path, array, index=CHUNK):
    return path / array / "c" / str(index)


def _delete_chunk(path, other):
    _chunk(path, "count").unlink()


def _delete_rotations(path, other):
    shutil.rmtree(path / "rotations" / "c")


def _copy_foreign_chunk(path, other):
    # The best manipulability differs with the tolerances; a copied count might be equal by chance.
    assert _chunk(other, "manipulability").read_bytes() != _chunk(path, "manipulability").read_bytes()
    shutil.copy(_chunk(other, "manipulability"), _chunk(path, "manipulability"))


def _copy_foreign_chunks_and_flags(path, other):
    for name in ("count", "manipulability", "joint_margin", "chunk_seconds", "done"):
        for chunk in (path / name / "c").iterdir():
            shutil.copy(other / name / "c" / chunk.name, chunk)


def _truncate_chunk(path, other):
    f = _chunk(path, "manipulability")
    f.write_bytes(f.read_bytes()[:7])


def _flip_chunk(path, other):
    f = _chunk(path, "count")
    data = bytearray(f.read_bytes())
    data[len(data) // 2] ^= 0xFF
    f.write_bytes(bytes(data))


def _flip_rotations(path, other):
    f = next((path / "rotations" / "c").rglob("*"))
    while f.is_dir():
        f = next(f.iterdir())
    data = bytearray(f.read_bytes())
    data[-3] ^= 0x01
    f.write_bytes(bytes(data))


def _delete_array(path, other):
    shutil.rmtree(path / "joint_margin")


def _delete_done(path, other):
    shutil.rmtree(path / "done")


def _garbage_array_metadata(path, other):
    (path / "count" / "zarr.json").write_bytes(b"\xff\xfe garbage")


def _garbage_root_metadata(path, other):
    (path / "zarr.json").write_bytes(b"\xff\xfe garbage \x00")


def _resize_array(path, other):
    meta = json.loads((path / "count" / "zarr.json").read_text())
    meta["shape"] = [meta["shape"][0] - 3]
    (path / "count" / "zarr.json").write_text(json.dumps(meta))


def _retype_array(path, other):
    meta = json.loads((path / "manipulability" / "zarr.json").read_text())
    meta["data_type"] = "float32"
    (path / "manipulability" / "zarr.json").write_text(json.dumps(meta))


def _empty_chunk_file(path, other):
    _chunk(path, "joint_margin").write_bytes(b"")


def _chunk_replaced_by_folder(path, other):
    f = _chunk(path, "count")
    f.unlink()
    f.mkdir()


DAMAGE = {f.__name__.lstrip("_"): f for f in (
    _delete_chunk, _delete_rotations, _copy_foreign_chunk, _copy_foreign_chunks_and_flags, _truncate_chunk,
    _flip_chunk, _flip_rotations, _delete_array, _delete_done, _garbage_array_metadata, _garbage_root_metadata,
    _resize_array, _retype_array, _empty_chunk_file, _chunk_replaced_by_folder)}


METADATA_ONLY = ("delete_rotations", "flip_rotations", "garbage_root_metadata")


@pytest.mark.parametrize("damage", list(DAMAGE))
def test_a_damaged_store_is_refused_on_open(clean, other, tmp_path, damage):
    path = _copy(clean, tmp_path)
    DAMAGE[damage](path, other[0])
    with pytest.raises(InputError) as info:
        ReachabilityMap.open(path)
    assert str(path) in str(info.value)


@pytest.mark.parametrize("damage", list(DAMAGE))
def test_a_damaged_store_resumes_to_the_clean_map(panda, clean, other, tmp_path, damage):
    path = _copy(clean, tmp_path)
    DAMAGE[damage](path, other[0])
    resumed = reachability(panda, **KWARGS, store=str(path))
    _same(resumed, clean[1])
    if damage in METADATA_ONLY:  # repaired in place: no chunk data was lost
        assert resumed.chunks_computed == 0
    else:
        assert 1 <= resumed.chunks_computed <= resumed.chunks
    reopened = ReachabilityMap.open(path)  # repaired on disk too
    _same(reopened, clean[1])
    assert reachability(panda, **KWARGS, store=str(path)).chunks_computed == 0


def test_only_the_damaged_chunk_is_recomputed(panda, clean, other, tmp_path):
    path = _copy(clean, tmp_path)
    _delete_chunk(path, other[0])
    with pytest.raises(InputError, match=rf"1 of 6 chunks .*\b{CHUNK}\b"):
        ReachabilityMap.open(path)
    assert reachability(panda, **KWARGS, store=str(path)).chunks_computed == 1


# ---------------------------------------------------------------------- what --overwrite may delete
def test_overwrite_never_deletes_a_foreign_zarr_dataset(panda, tmp_path):
    path = tmp_path / "climate.zarr"
    g = zarr.open_group(str(path), mode="w")
    g.create_array("temperature", shape=(4,), dtype="float64")[:] = [1.0, 2.0, 3.0, 4.0]
    for overwrite in (False, True):
        with pytest.raises(InputError) as info:
            reachability(panda, **KWARGS, store=str(path), overwrite=overwrite)
        assert "overwrite" not in str(info.value).replace(str(path), "").lower()
    assert zarr.open_group(str(path), mode="r")["temperature"][:].tolist() == [1.0, 2.0, 3.0, 4.0]


def test_overwrite_never_deletes_a_folder_with_a_stray_zarr_json(panda, tmp_path):
    path = tmp_path / "project"
    (path / "src").mkdir(parents=True)
    (path / "src" / "work.py").write_text("years of work")
    (path / "zarr.json").write_text('{"zarr_format": 3, "node_type": "group", "attributes": {}}')
    with pytest.raises(InputError) as info:
        reachability(panda, **KWARGS, store=str(path), overwrite=True)
    assert "overwrite" not in str(info.value).replace(str(path), "").lower()
    assert (path / "src" / "work.py").read_text() == "years of work"


def test_overwrite_keeps_a_store_holding_files_kinverse_did_not_write(panda, clean, tmp_path):
    path = _copy(clean, tmp_path)
    (path / "notes.txt").write_text("mine")
    (path / "count" / "c" / "extra.npy").write_bytes(b"mine too")
    with pytest.raises(InputError, match="notes.txt"):
        reachability(panda, **{**KWARGS, "max_restarts": 1}, store=str(path), overwrite=True)
    assert (path / "notes.txt").read_text() == "mine"
    assert (path / "count" / "c" / "extra.npy").exists()


def test_overwrite_replaces_its_own_store(panda, clean, tmp_path):
    path = _copy(clean, tmp_path)
    changed = {**KWARGS, "max_restarts": 0, "max_iterations": 3}  # nothing reached: chunks of zeros
    with pytest.raises(InputError, match="overwrite"):
        reachability(panda, **changed, store=str(path))
    replaced = reachability(panda, **changed, store=str(path), overwrite=True)
    assert replaced.chunks_computed == replaced.chunks
    _same(ReachabilityMap.open(path), replaced)


def test_a_store_in_use_by_another_run_is_not_called_foreign(panda, tmp_path):
    """Another run holds the store (here: this test, through the store's lock)."""
    from kinverse.reach.store_layout import StoreLock

    path = tmp_path / "busy.zarr"
    path.mkdir()
    lock = StoreLock.acquire(str(path))
    try:
        for overwrite in (False, True):
            with pytest.raises(InputError, match="in use by another") as info:
                reachability(panda, **KWARGS, store=str(path), overwrite=overwrite)
            assert "not a kinverse" not in str(info.value) and "--overwrite" not in str(info.value)
    finally:
        lock.release()
    assert reachability(panda, **KWARGS, store=str(path)).chunks_computed == 6


def test_a_half_created_store_left_by_a_stopped_run_is_finished(panda, clean, tmp_path):
    """A run stopped while creating the store (arrays made, identity not yet written)."""
    path = _copy(clean, tmp_path)
    root = json.loads((path / "zarr.json").read_text())
    root["attributes"] = {}
    (path / "zarr.json").write_text(json.dumps(root))
    resumed = reachability(panda, **KWARGS, store=str(path))
    _same(resumed, clean[1])


# ---------------------------------------------------------------------- values from numpy
def test_numpy_scalars_in_the_settings(panda, clean, tmp_path):
    path = _copy(clean, tmp_path)
    again = reachability(panda, **{**KWARGS, "voxel": np.float64(0.2), "orientations": np.int64(6),
                                   "chunk_voxels": np.int32(5)},
                         max_restarts=np.int64(30), max_iterations=np.int32(5000), seed=np.uint8(0),
                         position_tolerance=np.float64(1e-6), orientation_tolerance=np.float64(1e-5),
                         store=str(path))
    assert again.chunks_computed == 0
    fresh = tmp_path / "fresh.zarr"
    made = reachability(panda, **KWARGS, max_restarts=np.int64(30), position_tolerance=np.float64(1e-6),
                        store=str(fresh))
    _same(made, clean[1])
    assert reachability(panda, **KWARGS, store=str(fresh)).chunks_computed == 0


@pytest.mark.parametrize("name, value", [("max_restarts", np.float64(1.5)), ("max_iterations", np.int64(0)),
                                         ("position_tolerance", np.float64(np.nan)),
                                         ("orientation_tolerance", np.complex128(1e-5))])
def test_bad_numpy_settings_are_refused_before_a_store_is_made(panda, tmp_path, name, value):
    path = tmp_path / "never.zarr"
    with pytest.raises(KinverseError, match=name):
        reachability(panda, **KWARGS, **{name: value}, store=str(path))
    assert not path.exists() or not any(path.iterdir())


def test_error_classes_are_kinverse_errors_not_internal(clean, tmp_path):
    path = _copy(clean, tmp_path)
    _flip_chunk(path, None)
    try:
        ReachabilityMap.open(path)
    except KinverseError:
        pass
    else:
        pytest.fail("a flipped chunk was read as a map")
    assert not os.path.exists(tmp_path / "none") and pytest.raises(InputError, ReachabilityMap.open, tmp_path / "none")


def test_repairing_an_array_never_deletes_files_kinverse_did_not_write(panda, clean, tmp_path):
    path = _copy(clean, tmp_path)
    _garbage_array_metadata(path, None)
    (path / "count" / "mine.txt").write_text("mine")
    with pytest.raises(InputError, match="mine.txt"):
        reachability(panda, **KWARGS, store=str(path))
    assert (path / "count" / "mine.txt").read_text() == "mine"
