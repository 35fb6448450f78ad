"""MJCF through MuJoCo: kinverse's tree against MuJoCo's own mj_kinematics, mj_jacBody and
mj_jacSite on the models that ship inside gymnasium, and untrusted files refused."""

import glob
import os

import numpy as np
import pytest

from kinverse import MJCFError, Model, Robot

mujoco = pytest.importorskip("mujoco")
gymnasium = pytest.importorskip("gymnasium")

ASSETS = sorted(glob.glob(os.path.join(os.path.dirname(gymnasium.__file__), "envs", "mujoco", "assets", "*.xml")))
HERE = os.path.dirname(__file__)
PUMA = os.path.join(HERE, "..", "examples", "data", "puma560_position.xml")


def test_gymnasium_ships_models():
    assert len(ASSETS) >= 10


def _mujoco_state(model, mm, q):
    """MuJoCo's qpos for kinverse's q, and (dof address, kinverse column, multiplier) per joint."""
    qpos = mm.qpos0.copy()
    columns = []
    index = {name: i for i, name in enumerate(model.joint_names)}
    for j in range(mm.njnt):
        name = mujoco.mj_id2name(mm, mujoco.mjtObj.mjOBJ_JOINT, j)
        if mm.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
            continue
        if name in index:
            value, column, m = q[index[name]], index[name], 1.0
        elif name in model.mimic:
            source, m, o = model.mimic[name]
            value, column = m * q[index[source]] + o, index[source]
        else:
            value, column, m = dict(model.locked)[name], None, 0.0
        qpos[mm.jnt_qposadr[j]] = value
        if column is not None:
            columns.append((mm.jnt_dofadr[j], column, m))
    return qpos, columns


def _compare(path, rng, floating=False):
    model = Model.from_mjcf(path, floating=floating)
    mm = mujoco.MjModel.from_xml_path(path)
    data = mujoco.MjData(mm)
    lower = np.where(np.isfinite(model.lower), model.lower, -np.pi)
    upper = np.where(np.isfinite(model.upper), model.upper, np.pi)
    # Unnamed bodies and sites are named by kind and index.
    bodies = [mujoco.mj_id2name(mm, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}" for b in range(mm.nbody)]
    sites = [mujoco.mj_id2name(mm, mujoco.mjtObj.mjOBJ_SITE, s) or f"site{s}" for s in range(mm.nsite)]
    assert set(bodies) | set(sites) == set(model.frames)
    for q in rng.uniform(lower, upper, (3, model.dof)):
        qpos, columns = _mujoco_state(model, mm, q)
        for j in range(mm.njnt):
            if mm.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
                body = int(mm.jnt_bodyid[j])
                T = model.fk(q, bodies[body])
                quat = np.empty(4)
                mujoco.mju_mat2Quat(quat, T[:3, :3].reshape(-1))
                qpos[mm.jnt_qposadr[j]:mm.jnt_qposadr[j] + 7] = np.concatenate([T[:3, 3], quat])
        data.qpos[:] = qpos
        mujoco.mj_kinematics(mm, data)
        mujoco.mj_comPos(mm, data)
        names = bodies + sites
        T, J = model.fk_jacobian(q, names)
        for k, name in enumerate(names):
            if k < len(bodies):
                pos, mat = data.xpos[k], data.xmat[k]
                jacp, jacr = np.zeros((3, mm.nv)), np.zeros((3, mm.nv))
                mujoco.mj_jacBody(mm, data, jacp, jacr, k)
            else:
                s = k - len(bodies)
                pos, mat = data.site_xpos[s], data.site_xmat[s]
                jacp, jacr = np.zeros((3, mm.nv)), np.zeros((3, mm.nv))
                mujoco.mj_jacSite(mm, data, jacp, jacr, s)
            np.testing.assert_allclose(T[k, :3, 3], pos, atol=1e-9, err_msg=name)
            np.testing.assert_allclose(T[k, :3, :3], mat.reshape(3, 3), atol=1e-9, err_msg=name)
            J_ref = np.zeros((6, model.dof))
            for v, column, m in columns:
                J_ref[:3, column] += m * jacp[:, v]
                J_ref[3:, column] += m * jacr[:, v]
            skip = 6 if floating else 0  # the floating base's columns are derivatives by x, y, z, rpy
            np.testing.assert_allclose(J[k][:, skip:], J_ref[:, skip:], atol=1e-9, err_msg=name)
    return model


@pytest.mark.parametrize("path", ASSETS, ids=os.path.basename)
def test_gymnasium_models_match_mujoco(path, rng):
    mm = mujoco.MjModel.from_xml_path(path)
    types = set(mm.jnt_type.tolist())
    if mujoco.mjtJoint.mjJNT_BALL in types:
        with pytest.raises(MJCFError, match="ball joint"):
            Model.from_mjcf(path)
        return
    floating = mujoco.mjtJoint.mjJNT_FREE in types
    if floating:
        with pytest.raises(MJCFError, match="floating=True"):
            Model.from_mjcf(path)
    _compare(path, rng, floating)


def test_puma_example_model_matches_and_its_chain_matches_the_tree(rng):
    model = _compare(PUMA, rng)
    robot = Robot.from_mjcf(PUMA, tip_link="tool")
    assert robot.joint_names == model.joint_names
    q = rng.uniform(model.lower, model.upper, (4, model.dof))
    T, J = model.fk_jacobian(q, "tool")
    T_r, J_r = robot.fk_jacobian(q)
    np.testing.assert_allclose(T_r, T, atol=1e-12)
    np.testing.assert_allclose(J_r, J, atol=1e-12)


ARM = """<mujoco model="m">
  <worldbody>
    <body name="a" pos="0 0 0.1">
      <joint name="j1" type="hinge" axis="0 0 1" range="-2 2" ref="0.3"/><geom size="0.02"/>
      <body name="b" pos="0.2 0 0">
        <joint name="j2" type="hinge" axis="0 1 0" pos="0.05 0 0" range="-1 1"/>
        <joint name="j3" type="slide" axis="1 0 0" range="-0.1 0.2" ref="0.05"/><geom size="0.02"/>
        <site name="tip" pos="0.1 0 0.02"/>
        <body name="c" pos="0.1 0 0"><joint name="j4" type="hinge" axis="1 0 0"/><geom size="0.02"/></body>
      </body>
    </body>
  </worldbody>
  {equality}
</mujoco>"""


def test_linear_joint_equality_is_a_mimic_coupling(rng):
    text = ARM.format(equality='<equality><joint joint1="j4" joint2="j2" polycoef="0.1 -2 0 0 0"/></equality>')
    model = Model.from_mjcf(text)
    assert model.joint_names == ("j1", "j2", "j3")
    source, m, o = model.mimic["j4"]
    assert source == "j2" and m == -2.0 and o == pytest.approx(0.1)
    # Finite differences of the coupled tree.
    q = rng.uniform(-0.5, 0.5, 3)
    J = model.jacobian(q, "c")
    h = 1e-6
    for i in range(3):
        dq = np.zeros(3)
        dq[i] = h
        dT = (model.fk(q + dq, "c") - model.fk(q - dq, "c")) / (2 * h)
        np.testing.assert_allclose(J[:3, i], dT[:3, 3], atol=1e-7)


def test_nonlinear_coupling_ball_and_free_joints_are_refused():
    with pytest.raises(MJCFError, match="linear"):
        Model.from_mjcf(ARM.format(equality='<equality><joint joint1="j4" joint2="j2" polycoef="0 1 1 0 0"/></equality>'))
    with pytest.raises(MJCFError, match="ball"):
        Model.from_mjcf(ARM.replace('type="slide" axis="1 0 0" range="-0.1 0.2" ref="0.05"', 'type="ball"')
                        .format(equality=""))
    free = ARM.replace('<joint name="j1" type="hinge" axis="0 0 1" range="-2 2" ref="0.3"/>',
                       '<freejoint name="root"/><geom size="0.02"/>').format(equality="")
    with pytest.raises(MJCFError, match="floating"):
        Model.from_mjcf(free)
    with pytest.raises(MJCFError, match="free"):
        Robot.from_mjcf(free, tip_link="c")
    assert Model.from_mjcf(free, floating=True).joint_names[:6] == (
        "floating_x", "floating_y", "floating_z", "floating_yaw", "floating_pitch", "floating_roll")


@pytest.mark.parametrize("text, match", [
    ('<!DOCTYPE m [<!ENTITY e "x">]><mujoco model="&e;"/>', "unsafe"),
    ('<mujoco><include file="/etc/passwd"/></mujoco>', "cannot include"),
    ("<mujoco><worldbody><body><joint/></body>", "malformed"),
    (('<mujoco><worldbody><body name="a"><joint type="hinge" range="1 0" limited="true"/>'
      '<geom size="1"/></body></worldbody></mujoco>'), "MuJoCo refused"),
    ("<robot/>", "<mujoco>"),
])
def test_untrusted_text_is_refused_before_mujoco(text, match):
    with pytest.raises(MJCFError, match=match):
        Model.from_mjcf(text)


def test_includes_and_assets_stay_inside_the_folder(tmp_path):
    inner = tmp_path / "model"
    inner.mkdir()
    (tmp_path / "outside.xml").write_text('<mujoco><worldbody/></mujoco>')
    (inner / "part.xml").write_text('<mujoco><worldbody><body name="p"><joint name="j" type="hinge"/>'
                                    '<geom size="0.1"/></body></worldbody></mujoco>')
    good = inner / "good.xml"
    good.write_text('<mujoco model="g"><include file="part.xml"/></mujoco>')
    assert Model.from_mjcf(good).joint_names == ("j",)
    bad = inner / "bad.xml"
    bad.write_text('<mujoco><include file="../outside.xml"/></mujoco>')
    with pytest.raises(MJCFError, match="outside"):
        Model.from_mjcf(bad)
    mesh = inner / "mesh.xml"
    mesh.write_text('<mujoco><asset><mesh name="m" file="../../x.stl"/></asset></mujoco>')
    with pytest.raises(MJCFError, match="outside"):
        Model.from_mjcf(mesh)
    entity = inner / "entity.xml"
    entity.write_text('<!DOCTYPE m [<!ENTITY e SYSTEM "file:///etc/passwd">]><mujoco model="&e;"/>')
    with pytest.raises(MJCFError, match="unsafe"):
        Model.from_mjcf(entity)
    os.mkfifo(inner / "fifo.xml")
    with pytest.raises(MJCFError, match="regular file"):
        Model.from_mjcf(inner / "fifo.xml")
