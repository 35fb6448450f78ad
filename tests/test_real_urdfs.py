"""Every URDF of the example-robot-data package (real robots: arms, humanoids, quadrupeds,
grippers) against pinocchio, which parses the same files with urdfdom.

For each file, the chain from the root to each of (up to) four leaf links with moving
joints is built by kinverse and compared, at random joint values, with pinocchio's
placement of the leaf frame relative to the root frame, and with its Jacobian.
"""

import importlib.metadata

import numpy as np
import pytest

from kinverse import Robot, URDFError
from kinverse.model.tree import Model
from kinverse.model.urdf import read_urdf

pin = pytest.importorskip("pinocchio")


def _urdf_files():
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return []
    return sorted(str(dist.locate_file(f)) for f in dist.files or () if str(f).endswith(".urdf"))


FILES = _urdf_files()


def test_the_package_ships_urdfs():
    assert len(FILES) >= 50


def _tips(path):
    description = read_urdf(path)
    leaves = description.leaves(description.root())
    if len(leaves) == 1:
        Robot.from_urdf(path)  # the error a single leaf behind fixed joints gets
    return leaves


def _followers(robot):
    """(joint name, coordinate index, multiplier, offset) of every moving joint of the chain
    and of its sources: pinocchio (without mimic support) takes each as its own joint."""
    index = {name: i for i, name in enumerate(robot.joint_names)}
    c = robot.compiled
    rows = [(j.name, int(k), float(m), float(o)) for j, k, m, o in
            zip(robot.joints, c.coordinate, c.multiplier, c.offset)]
    return rows + [(name, index[name], 1.0, 0.0) for name in robot.joint_names
                   if name not in {r[0] for r in rows}]


def _pinocchio_q(model, robot, q):
    full = pin.neutral(model)
    for name, k, m, o in _followers(robot):
        value = m * q[k] + o
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 1:
            full[joint.idx_q] = value
        else:  # continuous joints are (cos, sin) in pinocchio
            full[joint.idx_q:joint.idx_q + 2] = np.cos(value), np.sin(value)
    return full


def _pinocchio_parses(path):
    try:
        pin.buildModelFromUrdf(path)
        return True
    except ValueError:
        return False


def test_file_pinocchio_refuses_gets_a_clear_error():
    """ur3.urdf is an empty <robot> (xacro output with no links): both refuse it."""
    refused = [p for p in FILES if not _pinocchio_parses(p)]
    assert len(refused) <= 2
    for path in refused:
        with pytest.raises(URDFError, match="no <link>"):
            Robot.from_urdf(path)


@pytest.mark.parametrize("path", [p for p in FILES if _pinocchio_parses(p)], ids=lambda p: p.split("/robots/")[-1])
def test_chain_matches_pinocchio(path, rng):
    model = pin.buildModelFromUrdf(path)
    data = model.createData()
    checked = 0
    try:
        tips = _tips(path)
    except URDFError as exc:  # a single leaf reached only through fixed joints
        assert model.nq == 0 and "no moving joints" in str(exc)
        return
    for tip in tips:
        if checked == 4:
            break
        try:
            robot = Robot.from_urdf(path, tip_link=tip)
        except URDFError as exc:
            # Sensor frames hang on fixed joints; gripper fingers mimic another joint.
            assert "no moving joints" in str(exc) or "mimic" in str(exc)
            continue
        base = model.getFrameId(robot.base_link)
        frame = model.getFrameId(tip)
        lower = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
        upper = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
        for q in rng.uniform(lower, upper, (3, robot.dof)):
            full = _pinocchio_q(model, robot, q)
            pin.computeJointJacobians(model, data, full)
            pin.updateFramePlacements(model, data)
            T_base = data.oMf[base].homogeneous
            expected = np.linalg.inv(T_base) @ data.oMf[frame].homogeneous
            T, J = robot.fk_jacobian(q)
            np.testing.assert_allclose(T, expected, atol=1e-12)
            J_pin = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
            J_sum = np.zeros((6, robot.dof))
            for name, k, m, _ in _followers(robot):
                J_sum[:, k] += m * J_pin[:, model.joints[model.getJointId(name)].idx_v]
            R = T_base[:3, :3].T  # both rows into the base-link frame
            J_ref = np.vstack([R @ J_sum[:3], R @ J_sum[3:]])
            np.testing.assert_allclose(J, J_ref, atol=1e-12)
        checked += 1
    assert checked >= 1 or model.nq == 0  # drones with rotors on fixed joints move nothing


# ---------------------------------------------------------------------- whole trees
def _model_or_error(path):
    try:
        return Model.from_urdf(path)
    except URDFError as exc:
        # Files with a broken mimic coupling (a source that is not a joint) are refused whole.
        assert "mimic" in str(exc) or "no links" in str(exc), str(exc)
        return None


def _pinocchio_tree_q(pmodel, model, q):
    """pinocchio's q (it reads no mimic tags: every joint is its own) for kinverse's q, and the
    list (pinocchio velocity index, kinverse column, multiplier) that maps its Jacobian."""
    full = pin.neutral(pmodel)
    columns = []
    index = {name: i for i, name in enumerate(model.joint_names)}
    locked = dict(model.locked)
    for joint_id in range(1, pmodel.njoints):
        name = pmodel.names[joint_id]
        joint = pmodel.joints[joint_id]
        if name in index:
            value, column, m = q[index[name]], index[name], 1.0
        elif name in model.mimic:
            source, m, o = model.mimic[name]
            value, column = m * q[index[source]] + o, index[source]
        else:
            value, column, m = locked[name], None, 0.0
        if joint.nq == 1:
            full[joint.idx_q] = value
        else:  # continuous joints are (cos, sin) in pinocchio
            full[joint.idx_q:joint.idx_q + 2] = np.cos(value), np.sin(value)
        if column is not None:
            columns.append((joint.idx_v, column, m))
    return full, columns


TREES = [p for p in FILES if _pinocchio_parses(p)]


@pytest.mark.parametrize("path", TREES, ids=lambda p: p.split("/robots/")[-1])
def test_whole_tree_matches_pinocchio_at_every_frame(path, rng):
    model = _model_or_error(path)
    if model is None:
        return
    pmodel = pin.buildModelFromUrdf(path)
    data = pmodel.createData()
    assert set(model.frames) == {f.name for f in pmodel.frames if f.type == pin.FrameType.BODY}
    assert model.dof + len(model.mimic) + len(model.locked) == sum(1 for j in pmodel.joints[1:] if j.nv == 1)
    lower = np.where(np.isfinite(model.lower), model.lower, -np.pi)
    upper = np.where(np.isfinite(model.upper), model.upper, np.pi)
    for q in rng.uniform(lower, upper, (2, model.dof)):
        full, columns = _pinocchio_tree_q(pmodel, model, q)
        pin.framesForwardKinematics(pmodel, data, full)
        T, J = model.fk_jacobian(q, list(model.frames))
        np.testing.assert_allclose(model.fk(q), T, atol=0)
        for k, name in enumerate(model.frames):
            frame = pmodel.getFrameId(name, pin.FrameType.BODY)
            np.testing.assert_allclose(T[k], data.oMf[frame].homogeneous, atol=1e-12, err_msg=name)
            J_pin = pin.computeFrameJacobian(pmodel, data, full, frame, pin.LOCAL_WORLD_ALIGNED)
            J_ref = np.zeros((6, model.dof))
            for v, column, m in columns:
                J_ref[:, column] += m * J_pin[:, v]
            np.testing.assert_allclose(J[k], J_ref, atol=1e-12, err_msg=name)


def test_every_example_robot_tree_is_read():
    """The trees the issue names are among those compared (none skipped)."""
    read = [p for p in TREES if _model_or_error(p) is not None]
    for name in ("talos_full", "baxter_description", "romeo_description", "solo_description",
                 "anymal_b_simple_description", "pr2_description"):
        assert any(name in p for p in read), name
