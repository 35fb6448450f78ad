import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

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
