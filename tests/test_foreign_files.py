"""What robot files written by others (simulators' data packages, exporters, hand edits) contain
and kinverse must read, or refuse with a message that names the element and the reason.

Each case is a small description written here in our own words, reduced from what a sweep of
pybullet_data, robosuite, gymnasium-robotics and dm_control files found; the judges are
pinocchio (urdfdom) and MuJoCo, which read the same text.
"""

import numpy as np
import pytest

from kinverse import MJCFError, Model, Robot, URDFError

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


@pytest.mark.parametrize("form", ["text", "bytes", "bom", "file"])
def test_blank_lines_before_the_declaration_and_a_trailing_nul_are_read(form, tmp_path):
    """Files that start with blank lines before ``<?xml ...?>`` or end in a NUL byte (both in
    pybullet_data) load in urdfdom and pybullet; expat alone refused them as malformed XML."""
    messy = "\n\n\n" + ARM + "\x00"
    source = {"text": messy, "bytes": messy.encode(), "bom": b"\xef\xbb\xbf" + messy.encode(),
              "file": tmp_path / "arm.urdf"}[form]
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
    ('name="elbow" type="continuous"', 'name="elbow" type="spherical"', ["joint 'elbow'", "'spherical'", "ball joint"]),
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


# ---------------------------------------------------------------- MJCF files beside the model's folder

def _tetrahedron_stl(path):
    """A binary STL (80-byte header, count, 50 bytes a facet) of a small tetrahedron."""
    import struct
    v = [(0, 0, 0), (0.05, 0, 0), (0, 0.05, 0), (0, 0, 0.05)]
    faces = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    data = b"\0" * 80 + struct.pack("<I", len(faces))
    for face in faces:
        data += struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *v[i]) for i in face) + b"\0\0"
    path.write_bytes(data)


def _package(tmp_path, compiler_in_include):
    """pkg/models/arm.xml with its mesh in pkg/meshes/, the layout of robosuite and gymnasium-robotics;
    the compiler's meshdir stands in the model file or in the file it includes."""
    models, meshes = tmp_path / "pkg" / "models", tmp_path / "pkg" / "meshes"
    models.mkdir(parents=True)
    meshes.mkdir()
    _tetrahedron_stl(meshes / "part.stl")
    compiler = '<compiler meshdir="../meshes"/>'
    (models / "settings.xml").write_text(
        f'<mujoco>{compiler if compiler_in_include else ""}<asset><mesh name="part" file="part.stl"/></asset></mujoco>')
    (models / "arm.xml").write_text(f"""<mujoco model="arm">{"" if compiler_in_include else compiler}
  <include file="settings.xml"/>
  <worldbody><body name="link" pos="0.1 0 0.2"><joint name="j" axis="0 0 1"/><geom type="mesh" mesh="part"/>
    <site name="tip" pos="0.3 0 0"/></body></worldbody>
</mujoco>""")
    return models / "arm.xml", tmp_path / "pkg"


@pytest.mark.parametrize("compiler_in_include", [False, True])
def test_mjcf_files_are_checked_where_mujoco_reads_them(tmp_path, compiler_in_include):
    """The mesh of an included file resolves through the main file's meshdir, and a compiler in
    an included file holds for the main file: both used to be checked against the model's folder
    alone, so a file MuJoCo reads from outside it passed the check. Now it is refused, with the
    way to allow it (``file_root``), and read with it, as MuJoCo reads it."""
    mujoco = pytest.importorskip("mujoco")
    path, package = _package(tmp_path, compiler_in_include)
    for build in (lambda **k: Model.from_mjcf(path, **k), lambda **k: Robot.from_mjcf(path, tip_link="tip", **k)):
        with pytest.raises(MJCFError, match=r"mesh file 'part.stl' \(through meshdir '../meshes'\) resolves to .*file_root"):
            build()
    model = Model.from_mjcf(path, file_root=package)
    robot = Robot.from_mjcf(path, tip_link="tip", file_root=package)
    mm = mujoco.MjModel.from_xml_path(str(path))
    md = mujoco.MjData(mm)
    md.qpos[0] = 0.8
    mujoco.mj_kinematics(mm, md)
    q = np.array([0.8])
    np.testing.assert_allclose(model.fk(q, "tip")[:3, 3], md.site_xpos[0], atol=1e-12)
    np.testing.assert_allclose(robot.fk(q)[:3, :3], md.site_xmat[0].reshape(3, 3), atol=1e-12)
    with pytest.raises(MJCFError, match="resolves to"):
        Model.from_mjcf(path, file_root=path.parent.parent / "meshes")  # a root the model file is outside of


@pytest.mark.parametrize("compiler, element", [
    # Height fields are looked up through meshdir (not texturedir).
    ('meshdir="../outside" texturedir="."', '<hfield name="h" file="ground.bin" size="1 1 0.1 0.1"/>'),
    # A cube texture names its six faces in fileup, filedown, ... (not in file).
    ('texturedir="../outside"', '<texture name="sky" type="skybox" ' + " ".join(
        f'file{side}="side.png"' for side in ("up", "down", "left", "right", "front", "back")) + "/>"),
])
def test_every_file_attribute_is_checked(tmp_path, compiler, element):
    (tmp_path / "m").mkdir()
    path = tmp_path / "m" / "scene.xml"
    path.write_text(f'<mujoco><compiler {compiler}/><asset>{element}</asset>'
                    '<worldbody><body><joint axis="0 0 1"/><geom size="0.1"/></body></worldbody></mujoco>')
    with pytest.raises(MJCFError, match="outside the folder"):
        Model.from_mjcf(path)


def test_the_command_line_takes_a_file_root(tmp_path, capsys):
    import json

    from kinverse.cli import main
    path, package = _package(tmp_path, compiler_in_include=False)
    assert main(["fk", str(path), "--frame", "tip", "0.8", "--json"]) == 2
    assert "--file-root" in capsys.readouterr().err
    assert main(["fk", str(path), "--file-root", str(package), "--frame", "tip", "0.8", "--json"]) == 0
    printed = np.array(json.loads(capsys.readouterr().out)["frames"]["tip"]["matrix"])
    np.testing.assert_allclose(printed, Model.from_mjcf(path, file_root=package).fk(np.array([0.8]), "tip"),
                               atol=1e-12)
    assert main(["fk", str(path), "--file-root", str(package), "--tip-link", "tip", "0.8"]) == 0


SCENE = """<mujoco model="scene">
  <worldbody>
    <body name="arm" pos="0 0 0.1"><joint name="turn" axis="0 0 1"/><geom size="0.05"/>
      <body name="hand" pos="0.4 0 0"><joint name="bend" axis="0 1 0"/><geom size="0.05"/></body></body>
    <body name="box" pos="1 0 0"><freejoint name="box_free"/><geom type="box" size="0.1 0.1 0.1"/></body>
    {second}
  </worldbody>
</mujoco>
"""


@pytest.mark.parametrize("second", ["", '<body name="ball" pos="0 1 0"><freejoint name="ball_free"/><geom size="0.1"/></body>'])
def test_a_scene_with_loose_objects_names_them_and_the_chain_way(second):
    """A fixed robot beside free bodies (gymnasium-robotics' Fetch and Shadow hand scenes): the
    Model's refusal names the free joints and their bodies and points to the robot's chain,
    which reads the same as MuJoCo."""
    mujoco = pytest.importorskip("mujoco")
    text = SCENE.format(second=second)
    with pytest.raises(MJCFError) as info:
        Model.from_mjcf(text)
    for word in ["box_free", "'box'", "Robot.from_mjcf(file, tip_link=...)"] + (["ball_free", "one floating base"] if second else ["floating=True"]):
        assert word in str(info.value)
    robot = Robot.from_mjcf(text, tip_link="hand")
    mm = mujoco.MjModel.from_xml_string(text)
    md = mujoco.MjData(mm)
    md.qpos[:2] = (0.3, -0.6)
    mujoco.mj_kinematics(mm, md)
    T = robot.fk(np.array([0.3, -0.6]))
    np.testing.assert_allclose(T[:3, 3], md.xpos[2], atol=1e-12)
    np.testing.assert_allclose(T[:3, :3], md.xmat[2].reshape(3, 3), atol=1e-12)


FLOATING_URDF = ARM.replace('<link name="base"/>', '<link name="world"/><link name="base"/>').replace(
    "<joint name=\"shoulder\"", '<joint name="free" type="floating"><parent link="world"/><child link="base"/></joint>\n'
    '  <joint name="shoulder"', 1)


def test_robots_lists_a_floating_file_and_a_file_root(tmp_path, capsys):
    """``kinverse robots FILE`` read every file without ``--floating`` (a floating base could not
    be listed) and without ``--file-root``."""
    import json

    from kinverse.cli import main
    path = tmp_path / "free.urdf"
    path.write_text(FLOATING_URDF)
    assert main(["robots", str(path)]) == 2
    assert "--floating" in capsys.readouterr().err
    assert main(["robots", str(path), "--floating", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert tuple(j["name"] for j in listed["joints"]) == Model.from_urdf(path, floating=True).joint_names
    assert listed["joints"][0]["name"] == "floating_x" and listed["dof"] == 8
    pytest.importorskip("mujoco")
    arm, package = _package(tmp_path, compiler_in_include=True)
    assert main(["robots", str(arm)]) == 2
    assert "--file-root" in capsys.readouterr().err
    assert main(["robots", str(arm), "--file-root", str(package), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["frames"] == list(Model.from_mjcf(arm, file_root=package).frames)


XACRO = """<?xml version="1.0"?>
<robot name="pair" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="reach" value="0.4"/>
  <xacro:macro name="arm" params="side">
    <link name="${side}_upper"/>
    <joint name="${side}_shoulder" type="continuous"><parent link="table"/><child link="${side}_upper"/></joint>
  </xacro:macro>
  <link name="table"/>
  <xacro:arm side="left"/>
  <xacro:arm side="right"/>
</robot>
"""


@pytest.mark.parametrize("text", [XACRO, XACRO.replace('  <link name="table"/>\n', ""),
                                  XACRO.replace(' xmlns:xacro="http://www.ros.org/wiki/xacro"', "")])
def test_a_xacro_file_is_refused_not_read_in_part(text):
    """A xacro file (robotics-toolbox's data ships sixty) read as URDF kept only its top-level
    links: one with a plain <link> beside its macro calls loaded as a robot with no joints."""
    with pytest.raises(URDFError, match="xacro"):
        Model.from_urdf(text)
    with pytest.raises(URDFError, match="xacro"):
        Robot.from_urdf(text)


def test_an_expanded_file_that_keeps_the_xacro_namespace_is_read():
    """xacro's output often keeps ``xmlns:xacro`` on <robot>; with no xacro element left it is URDF."""
    text = ARM.replace('<robot name="two_link">', '<robot name="two_link" xmlns:xacro="http://www.ros.org/wiki/xacro">')
    assert Model.from_urdf(text).joint_names == ("shoulder", "elbow")


def test_the_viewer_takes_a_file_root(tmp_path):
    """The viewer compiles the model once more for its geoms: the same rule, the same way out."""
    pytest.importorskip("mujoco")
    pytest.importorskip("viser")
    pytest.importorskip("trimesh")
    from kinverse.viewer.server import load_model, load_robot
    path, package = _package(tmp_path, compiler_in_include=True)
    for load in (lambda **k: load_model(str(path), **k), lambda **k: load_robot(str(path), tip_link="tip", **k)):
        with pytest.raises(MJCFError, match="file_root"):
            load()
    model = load_model(str(path), file_root=package)[0]
    robot = load_robot(str(path), tip_link="tip", file_root=package)[0]
    q = np.array([0.4])
    np.testing.assert_allclose(robot.fk(q), model.fk(q, "tip"), atol=1e-12)
    np.testing.assert_allclose(model.fk(q, "tip"), Model.from_mjcf(path, file_root=package).fk(q, "tip"), atol=1e-12)
