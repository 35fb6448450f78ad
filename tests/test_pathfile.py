import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pathfile_reference import resample_per_sample

from kinverse import InputError
from kinverse.clik import pathfile
from kinverse.transforms import so3_exp, so3_log, transform

_CELLS = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.sampled_from(
    ["", "x", "t", "qw", " 1", "1e999", "-0", "0x10", "1_0", "nan", '"1"']))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(header=st.lists(st.sampled_from(["t", "x", "y", "z", "qw", "qx", "qy", "qz", "w", ""]), max_size=9),
       rows=st.lists(st.lists(_CELLS, max_size=9), max_size=6))
def test_path_files_are_read_or_refused_with_an_input_error(tmp_path_factory, header, rows):
    path = tmp_path_factory.mktemp("paths") / "path.csv"
    path.write_text("\n".join([",".join(header)] + [",".join(r) for r in rows]))
    try:
        t, xyz, quaternions = pathfile.read_path_file(path)
    except InputError as exc:
        assert str(exc).startswith("path file")
        return
    # Whatever is accepted is a clean path.
    assert t.ndim == 1 and t.size >= 2 and np.all(np.diff(t) > 0) and np.all(np.isfinite(t))
    assert xyz.shape == (t.size, 3) and np.all(np.abs(xyz) <= 1e3)
    if quaternions is not None:
        np.testing.assert_allclose(np.linalg.norm(quaternions, axis=1), 1.0, atol=1e-12)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.recursive(st.none() | st.booleans() | st.floats() | st.text(max_size=3),
                    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(
                        st.sampled_from(["t", "x", "y", "z", "qw", "qx", "qy", "qz", "k"]), inner, max_size=8),
                    max_leaves=20))
def test_json_path_files_are_read_or_refused(tmp_path_factory, document):
    path = tmp_path_factory.mktemp("paths") / "path.json"
    path.write_text(json.dumps(document))
    try:
        t, xyz, _ = pathfile.read_path_file(path)
    except InputError:
        return
    assert np.all(np.diff(t) > 0) and np.all(np.isfinite(xyz))


def test_resample_interpolates_positions_and_slerps_orientations():
    t = np.array([0.0, 1.0, 3.0])
    poses = np.stack([transform(so3_exp([0, 0, a]), [a, 2 * a, 0]) for a in (0.0, 0.5, 1.5)])
    times, out = pathfile.resample(t, poses, 0.25)
    np.testing.assert_allclose(times, np.arange(13) * 0.25)
    # Piecewise linear in both position and angle here: angle = position x.
    np.testing.assert_allclose(out[:, 0, 3], np.interp(times, t, [0.0, 0.5, 1.5]), atol=1e-12)
    angles = [so3_log(R)[2] for R in out[:, :3, :3]]
    np.testing.assert_allclose(angles, out[:, 0, 3], atol=1e-12)


def test_resample_refuses_huge_counts():
    with pytest.raises(InputError, match="2,000,000"):
        pathfile.resample(np.array([0.0, 1e4]), np.stack([np.eye(4)] * 2), 1e-3)


# ---------------------------------------------------------------------- values Python alone would accept
@pytest.mark.parametrize("cell", ["1_0", "0_5", "\u0661"])
def test_python_only_number_spellings_are_refused_in_csv(tmp_path, cell):
    path = tmp_path / "p.csv"
    path.write_text(f"t,x,y,z\n0,0,0,0\n{cell},0.1,0,0\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"path file .*line 3"):
        pathfile.read_path_file(path)


def test_an_integer_beyond_the_float_range_in_json(tmp_path):
    path = tmp_path / "p.json"
    path.write_text('[{"t": 0, "x": 0, "y": 0, "z": 0}, {"t": 1' + "0" * 400 + ', "x": 0, "y": 0, "z": 0}]')
    with pytest.raises(InputError, match="sample 2 has a t of 401 digits"):
        pathfile.read_path_file(path)
    path.write_text('[{"t": 0, "x": 0, "y": 0, "z": 0}, {"t": 1' + "0" * 5000 + ', "x": 0, "y": 0, "z": 0}]')
    with pytest.raises(InputError, match="not valid JSON"):
        pathfile.read_path_file(path)


def test_fast_and_careful_csv_readers_agree(tmp_path):
    """A clean file takes numpy's parser; a quoted one the csv module's: the same numbers."""
    rng = np.random.default_rng(3)
    data = np.column_stack([np.arange(50) * 0.01, rng.uniform(-1, 1, (50, 3))])
    plain = "t,x,y,z\n" + "\n".join(",".join(repr(v) for v in row) for row in data.tolist()) + "\n"
    quoted = "t,x,y,z\n" + "\n".join(",".join(f'"{v!r}"' for v in row) for row in data.tolist()) + "\n"
    (tmp_path / "a.csv").write_text(plain)
    (tmp_path / "b.csv").write_text(quoted)
    ta, xa, _ = pathfile.read_path_file(tmp_path / "a.csv")
    tb, xb, _ = pathfile.read_path_file(tmp_path / "b.csv")
    assert np.array_equal(ta, data[:, 0]) and np.array_equal(xa, data[:, 1:])
    assert np.array_equal(ta, tb) and np.array_equal(xa, xb)


# ---------------------------------------------------------------------- vectorized resampling
def test_resample_equals_the_per_sample_loop():
    rng = np.random.default_rng(11)
    t = np.cumsum(rng.uniform(0.05, 0.3, 40))
    axes = rng.normal(size=(40, 3))
    angles = rng.uniform(0, np.pi, 40)
    angles[5], angles[6], angles[7] = 1e-9, np.pi - 1e-6, np.pi  # tiny, near and at a half turn
    poses = np.stack([transform(so3_exp(a * w / np.linalg.norm(w)), rng.uniform(-1, 1, 3))
                      for a, w in zip(angles, axes)])
    times, out = pathfile.resample(t, poses, 0.01)
    ref_times, ref = resample_per_sample(t, poses, 0.01)
    assert np.array_equal(times, ref_times)
    np.testing.assert_allclose(out, ref, rtol=0, atol=1e-12)


def test_path_poses_equal_the_per_sample_quaternion_matrices(tmp_path):
    from kinverse.transforms import quaternion_to_matrix

    rng = np.random.default_rng(2)
    q = rng.normal(size=(30, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    xyz = rng.uniform(-1, 1, (30, 3))
    poses = pathfile.path_poses(xyz, q, np.eye(3))
    np.testing.assert_allclose(poses[:, :3, :3], np.stack([quaternion_to_matrix(v) for v in q]), rtol=0, atol=1e-15)
    assert np.array_equal(poses[:, :3, 3], xyz) and np.array_equal(poses[:, 3], np.tile([0, 0, 0, 1.0], (30, 1)))
    held = pathfile.path_poses(xyz, None, so3_exp([0.1, 0.2, 0.3]))
    assert np.array_equal(held[:, :3, :3], np.broadcast_to(so3_exp([0.1, 0.2, 0.3]), (30, 3, 3)))


@pytest.mark.parametrize("held", [np.eye(3), so3_exp([0.3, -1.2, 2.0])])
def test_a_held_orientation_is_kept_exactly_and_turns_at_no_rate(held):
    """The held-orientation shortcut of resample and sampled against the slerp of a rotation
    that differs from the held one by rounding only (so the general formulas run)."""
    from kinverse import trajectories

    t = np.array([0.0, 0.4, 1.0, 1.3])
    poses = np.stack([transform(held, [0.1 * k, 0.2, -0.05 * k]) for k in range(4)])
    times, out = pathfile.resample(t, poses, 0.05)
    assert np.array_equal(out[:, :3, :3], np.broadcast_to(held, (times.size, 3, 3)))
    nudged = poses.copy()
    nudged[2, :3, :3] = so3_exp(so3_log(held) * (1 + 1e-15)) if np.any(held != np.eye(3)) else so3_exp([1e-15, 0, 0])
    assert not np.array_equal(nudged, poses)
    _, general = pathfile.resample(t, nudged, 0.05)
    np.testing.assert_allclose(out, general, rtol=0, atol=1e-13)
    trajectory = trajectories.sampled(times, out)
    assert np.array_equal(trajectory.twists[:, 3:], np.zeros((times.size, 3)))
    np.testing.assert_allclose(trajectories.sampled(times, general).twists, trajectory.twists, rtol=0, atol=1e-12)
