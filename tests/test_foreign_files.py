"""What robot files written by others (simulators' data packages, exporters, hand edits) contain
and kinverse must read, or refuse with a message that names the element and the reason.

Each case is a small description written here in our own words, reduced from what a sweep of
pybullet_data, robosuite, gymnasium-robotics and dm_control files found; the judges are
pinocchio (urdfdom) and MuJoCo, which read the same text.
"""

import numpy as np
import pytest

from kinverse import Model, Robot, URDFError

ARM = """<?xml version="1.0"?>
<robot name="two_link">
  <link name="base"/><link name="upper"/><link name="fore"/><link name="hand"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0.3" rpy="0.1 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="elbow" type="continuous"><parent link="upper"/><child link="fore"/>
    <origin xyz="0.4 0 0" rpy="0 0 0.2"/><axis xyz="0 0 1"/></joint>
  <joint name="wrist" type="fixed"><parent link="fore"/><child link="hand"/><origin xyz="0.25 0 0"/></joint>
</robot>
"""


def _pinocchio_poses(text, frames, q):
    pin = pytest.importorskip("pinocchio")
    pm = pin.buildModelFromXML(text)
    pd = pm.createData()
    full = pin.neutral(pm)
    for name, value in q.items():
        joint = pm.joints[pm.getJointId(name)]
        if joint.nq == 1:
            full[joint.idx_q] = value
        else:  # a continuous joint is (cos, sin) in pinocchio
            full[joint.idx_q:joint.idx_q + 2] = np.cos(value), np.sin(value)
    pin.forwardKinematics(pm, pd, full)
    pin.updateFramePlacements(pm, pd)
    return np.array([pd.oMf[pm.getFrameId(f, pin.BODY)].homogeneous for f in frames])


@pytest.mark.parametrize("form", ["text", "bytes", "file"])
def test_blank_lines_before_the_declaration_and_a_trailing_nul_are_read(form, tmp_path):
    """Files that start with blank lines before ``<?xml ...?>`` or end in a NUL byte (both in
    pybullet_data) load in urdfdom and pybullet; expat alone refused them as malformed XML."""
    messy = "\n\n\n" + ARM + "\x00"
    source = {"text": messy, "bytes": messy.encode(), "file": tmp_path / "arm.urdf"}[form]
    if form == "file":
        source.write_bytes(messy.encode())
    model = Model.from_urdf(source)
    q = np.array([0.7, -1.1])
    expected = _pinocchio_poses("\n\n\n" + ARM, model.frames, dict(zip(model.joint_names, q)))
    np.testing.assert_allclose(model.fk(q), expected, atol=1e-12)
    np.testing.assert_allclose(Robot.from_urdf(source).fk(q), expected[-1], atol=1e-12)


def test_utf16_text_keeps_its_nul_bytes():
    """The tidying leaves UTF-16 alone: its NUL bytes are halves of characters."""
    text = ARM.replace('<?xml version="1.0"?>', '<?xml version="1.0" encoding="UTF-16"?>')
    model = Model.from_urdf(text.encode("utf-16"))
    assert model.joint_names == ("shoulder", "elbow")


@pytest.mark.parametrize("attribute, value, words", [
    ('xyz="0.4 0 0"', 'xyz="0.4, 0, 0"', ["origin xyz of joint 'elbow'", "separated by spaces", "'0.4, 0, 0'"]),
    ('rpy="0 0 0.2"', 'rpy="0 0 0.2 0"', ["origin rpy of joint 'elbow'", "3 finite numbers, got 4"]),
    ('xyz="0.4 0 0"', 'xyz="${length} 0 0"', ["origin xyz of joint 'elbow'", "unexpanded xacro", "run xacro"]),
    ('upper="2"', 'upper="$(arg top)"', ["limit of joint 'shoulder'", "'upper'", "unexpanded xacro"]),
    ('lower="-2" upper="2"', 'lower="1" upper="-1"', ["joint 'shoulder'", "exceeds", "leave out lower and upper"]),
])
def test_what_other_parsers_tolerate_gets_a_message_naming_the_element(attribute, value, words):
    """Commas between numbers, a fourth angle, xacro left unexpanded (all seen in pybullet_data,
    which its own parser reads loosely; urdfdom refuses them too), and pybullet's lower > upper
    for "no limits" (which urdfdom keeps as given): a URDFError that says where and what."""
    text = ARM.replace(attribute, value, 1)
    assert text != ARM
    with pytest.raises(URDFError) as info:
        Model.from_urdf(text)
    for word in words:
        assert word in str(info.value)


MJCF = """<?xml version="1.0"?>
<mujoco model="swing">
  <worldbody>
    <body name="upper" pos="0 0 0.5" quat="0.9 0.1 0 0.2">
      <joint name="hip" type="hinge" axis="0 1 0" pos="0 0 0.1"/><geom size="0.05"/>
      <body name="lower" pos="0.3 0 0"><joint name="knee" type="slide" axis="1 0 0"/><geom size="0.05"/>
        <site name="toe" pos="0.1 0 0"/></body>
    </body>
  </worldbody>
</mujoco>
"""


def test_mjcf_with_blank_lines_before_the_declaration_is_read(tmp_path):
    """MuJoCo (tinyxml) loads such a file; kinverse's safety parse had refused it."""
    mujoco = pytest.importorskip("mujoco")
    path = tmp_path / "swing.xml"
    path.write_text("\n\n" + MJCF)
    model = Model.from_mjcf(path)
    mm = mujoco.MjModel.from_xml_path(str(path))
    md = mujoco.MjData(mm)
    md.qpos[:] = (0.4, 0.05)
    mujoco.mj_kinematics(mm, md)
    T = model.fk(np.array([0.4, 0.05]), ["lower", "toe"])
    np.testing.assert_allclose(T[0, :3, 3], md.xpos[2], atol=1e-12)
    np.testing.assert_allclose(T[1, :3, 3], md.site_xpos[0], atol=1e-12)
    np.testing.assert_allclose(T[1, :3, :3], md.site_xmat[0].reshape(3, 3), atol=1e-12)
