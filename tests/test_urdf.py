import math
import os
import pathlib
import time

import numpy as np
import pytest
from helpers import random_q

from kinverse import ModelError, Robot, URDFError, robots
from kinverse.model.urdf import MAX_URDF_BYTES

DATA = pathlib.Path(__file__).parent / "data"
PACKAGE_DATA = pathlib.Path(__file__).parent.parent / "kinverse" / "model" / "robot_data"


@pytest.mark.parametrize("name", ["puma560", "stanford", "dexter"])
def test_same_robot_as_dh_and_as_urdf(name, rng):
    """The hand-derived URDFs in tests/data against the DH tables of the built-in robots."""
    dh = robots.load(name)
    urdf = Robot.from_urdf(DATA / f"{name}.urdf")
    np.testing.assert_allclose(urdf.lower, dh.lower, atol=1e-12)
    np.testing.assert_allclose(urdf.upper, dh.upper, atol=1e-12)
    assert urdf.joint_kinds == dh.joint_kinds
    Q = random_q(dh, rng, 100)
    T_dh, J_dh = dh.fk_jacobian(Q)
    T_urdf, J_urdf = urdf.fk_jacobian(Q)
    np.testing.assert_allclose(T_urdf, T_dh, atol=1e-12)
    np.testing.assert_allclose(J_urdf, J_dh, atol=1e-12)


@pytest.mark.parametrize("name, tip", [("panda", "panda_link8"), ("iiwa14", "lbr_iiwa_link_7"), ("ur5", "tool0")])
def test_against_pinocchio(name, tip, rng):
    """pinocchio parses the same file independently; FK and LOCAL_WORLD_ALIGNED Jacobian agree."""
    pin = pytest.importorskip("pinocchio")
    path = str(PACKAGE_DATA / f"{name}.urdf")
    model = pin.buildModelFromUrdf(path)
    data = model.createData()
    frame = model.getFrameId(tip)
    robot = robots.load(name)
    assert robot.joint_names == tuple(model.names[1:])
    np.testing.assert_allclose(robot.lower, model.lowerPositionLimit)
    np.testing.assert_allclose(robot.upper, model.upperPositionLimit)
    np.testing.assert_allclose(robot.velocity_limits, model.velocityLimit)
    for q in random_q(robot, rng, 50):
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        expected = data.oMf[frame].homogeneous
        J = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
        T, Jk = robot.fk_jacobian(q)
        np.testing.assert_allclose(T, expected, atol=1e-12)
        np.testing.assert_allclose(Jk, J, atol=1e-12)


def urdf(body, name="r"):
    return f'<robot name="{name}">{body}</robot>'


LINKS = '<link name="a"/><link name="b"/><link name="c"/>'
REVOLUTE = ('<joint name="{n}" type="{t}"><parent link="{p}"/><child link="{c}"/>'
            '<origin xyz="0 0 0.5" rpy="0 0 0"/><axis xyz="0 0 1"/>'
            '<limit lower="-1" upper="1" velocity="2" effort="1"/></joint>')


def chain(t1="revolute", t2="revolute"):
    return urdf(LINKS + REVOLUTE.format(n="j1", t=t1, p="a", c="b") + REVOLUTE.format(n="j2", t=t2, p="b", c="c"))


def test_small_chain_and_defaults():
    robot = Robot.from_urdf(chain())
    assert robot.joint_names == ("j1", "j2") and robot.base_link == "a" and robot.tip_link == "c"
    np.testing.assert_allclose(robot.fk([0.3, -0.2])[:3, 3], [0, 0, 1.0])
    np.testing.assert_allclose(robot.velocity_limits, [2, 2])


def test_continuous_has_no_limits():
    robot = Robot.from_urdf(chain(t2="continuous"))
    assert robot.upper[1] == math.inf and robot.lower[1] == -math.inf
    assert robot.joint_kinds == ("revolute", "revolute")


def test_fixed_joints_fold_into_origin_and_tool():
    text = urdf('<link name="w"/><link name="a"/><link name="b"/><link name="t"/>'
                '<joint name="f0" type="fixed"><parent link="w"/><child link="a"/><origin xyz="1 0 0"/></joint>'
                + REVOLUTE.format(n="j1", t="prismatic", p="a", c="b")
                + '<joint name="f1" type="fixed"><parent link="b"/><child link="t"/>'
                  '<origin xyz="0 0 0.25" rpy="0 1.5707963267948966 0"/></joint>')
    robot = Robot.from_urdf(text)
    assert robot.dof == 1 and robot.joint_kinds == ("prismatic",)
    T = robot.fk([0.1])
    np.testing.assert_allclose(T[:3, 3], [1, 0, 0.5 + 0.1 + 0.25], atol=1e-15)
    np.testing.assert_allclose(T[:3, 2], [1, 0, 0], atol=1e-15)


def test_axis_default_and_normalization():
    text = urdf('<link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/>'
                '<child link="b"/><axis xyz="0 0 2"/><limit lower="-1" upper="1" velocity="1"/></joint>')
    np.testing.assert_allclose(Robot.from_urdf(text).joints[0].axis, [0, 0, 1])
    text = text.replace('<axis xyz="0 0 2"/>', "")
    np.testing.assert_allclose(Robot.from_urdf(text).joints[0].axis, [1, 0, 0])  # the URDF default


def test_explicit_base_and_tip_and_ambiguous_tip():
    branch = urdf(LINKS + '<link name="d"/>' + REVOLUTE.format(n="j1", t="revolute", p="a", c="b")
                  + REVOLUTE.format(n="j2", t="revolute", p="b", c="c")
                  + REVOLUTE.format(n="j3", t="revolute", p="b", c="d"))
    with pytest.raises(URDFError, match=r"\['c', 'd'\]"):
        Robot.from_urdf(branch)
    assert Robot.from_urdf(branch, tip_link="d").joint_names == ("j1", "j3")
    assert Robot.from_urdf(branch, base_link="b", tip_link="c").joint_names == ("j2",)
    with pytest.raises(URDFError, match="does not descend"):
        Robot.from_urdf(branch, base_link="c", tip_link="d")
    with pytest.raises(URDFError, match="not a link"):
        Robot.from_urdf(branch, tip_link="zz")


def test_off_chain_mimic_and_floating_are_ignored():
    text = urdf(LINKS + '<link name="d"/><link name="e"/>' + REVOLUTE.format(n="j1", t="revolute", p="a", c="b")
                + REVOLUTE.format(n="j2", t="revolute", p="b", c="c")
                + REVOLUTE.format(n="j3", t="revolute", p="b", c="d").replace("</joint>", '<mimic joint="j2"/></joint>')
                + '<joint name="j4" type="floating"><parent link="a"/><child link="e"/></joint>')
    assert Robot.from_urdf(text, tip_link="c").dof == 2


BAD_URDFS = [
    ("<notrobot/>", "root element"),
    ("<robot", "malformed"),
    (urdf(""), "no <link>"),
    (urdf('<link/>'), "no 'name'"),
    (urdf('<link name="a"/><link name="a"/>'), "defined twice"),
    (urdf(LINKS + '<joint type="revolute"/>'), "no 'name'"),
    (urdf(LINKS + '<joint name="j"><parent link="a"/><child link="b"/></joint>'), "no 'type'"),
    (urdf(LINKS + REVOLUTE.format(n="j", t="spherical", p="a", c="b")), "unknown type 'spherical'"),
    (urdf(LINKS + REVOLUTE.format(n="j", t="revolute", p="a", c="zz")), "not a <link>"),
    (urdf(LINKS + '<joint name="j" type="revolute"><child link="b"/></joint>'), "parent"),
    (urdf(LINKS + REVOLUTE.format(n="j1", t="revolute", p="a", c="b")
          + REVOLUTE.format(n="j2", t="revolute", p="c", c="b")), "two parents"),
    (urdf(LINKS + REVOLUTE.format(n="j1", t="revolute", p="b", c="c")
          + REVOLUTE.format(n="j2", t="revolute", p="c", c="b")), "cycle"),
    (urdf(LINKS + REVOLUTE.format(n="j1", t="revolute", p="a", c="b")
          + REVOLUTE.format(n="j1", t="revolute", p="b", c="c")), "defined twice"),
    (chain().replace('xyz="0 0 0.5"', 'xyz="0 0 abc"', 1), "origin xyz of joint 'j1'"),
    (chain().replace('xyz="0 0 0.5"', 'xyz="0 0"', 1), "3 finite numbers"),
    (chain().replace('xyz="0 0 0.5"', 'xyz="0 0 nan"', 1), "finite"),
    (chain().replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>', 1), "zero axis"),
    (chain().replace('lower="-1" upper="1"', 'lower="2" upper="1"', 1), "exceeds"),
    (chain().replace('lower="-1"', 'lower="x"', 1), "must be a number"),
    (chain().replace('<limit lower="-1" upper="1" velocity="2" effort="1"/>', "", 1), "needs a <limit>"),
    (chain(t1="floating"), "floating"),
    (chain(t1="planar"), "planar"),
    (chain().replace("</joint>", '<mimic joint="j9"/></joint>', 1), "mimic"),
    (urdf('<link name="a"/><link name="b"/><joint name="f" type="fixed"><parent link="a"/><child link="b"/></joint>'), "no moving joints"),
    (urdf(LINKS + REVOLUTE.format(n="j1", t="revolute", p="a", c="b")), r"2 root links \['a', 'c'\]"),
]


@pytest.mark.parametrize("text, match", BAD_URDFS)
def test_bad_urdf(text, match):
    with pytest.raises(URDFError, match=match):
        Robot.from_urdf(text)


def test_urdf_errors_are_model_errors_and_value_errors():
    with pytest.raises(ModelError):
        Robot.from_urdf("<robot")
    with pytest.raises(ValueError):
        Robot.from_urdf("<robot")


BILLION_LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE lolz [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
<!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
<!ENTITY lol4 "&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;">
<!ENTITY lol9 "&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;">]>
<robot name="&lol9;"><link name="a"/></robot>"""
EXTERNAL_FILE = """<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]>
<robot name="r"><link name="&x;"/></robot>"""
EXTERNAL_URL = """<?xml version="1.0"?><!DOCTYPE r SYSTEM "http://example.invalid/robot.dtd">
<robot name="r"><link name="a"/></robot>"""
PLAIN_DTD = """<?xml version="1.0"?><!DOCTYPE robot><robot name="r"><link name="a"/></robot>"""


@pytest.mark.parametrize("text", [BILLION_LAUGHS, EXTERNAL_FILE, EXTERNAL_URL, PLAIN_DTD])
def test_hostile_xml_refused_quickly(text):
    start = time.perf_counter()
    with pytest.raises(URDFError, match="unsafe XML"):
        Robot.from_urdf(text)
    assert time.perf_counter() - start < 1.0


def test_oversized_file_refused(tmp_path):
    path = tmp_path / "huge.urdf"
    with open(path, "wb") as handle:
        handle.truncate(MAX_URDF_BYTES + 1)
    with pytest.raises(URDFError, match="above the limit"):
        Robot.from_urdf(path)
    with pytest.raises(URDFError, match="above the limit"):
        Robot.from_urdf("<" + " " * MAX_URDF_BYTES)


def test_missing_file_and_wrong_type(tmp_path):
    with pytest.raises(URDFError, match="cannot read"):
        Robot.from_urdf(tmp_path / "missing.urdf")
    with pytest.raises(URDFError, match="path or the URDF text"):
        Robot.from_urdf(42)  # type: ignore[arg-type]


def test_special_files_refused_without_blocking(tmp_path):
    fifo = tmp_path / "pipe.urdf"
    os.mkfifo(fifo)
    start = time.perf_counter()
    with pytest.raises(URDFError, match="not a regular file"):
        Robot.from_urdf(fifo)
    assert time.perf_counter() - start < 1.0
    with pytest.raises(URDFError, match="not a regular file"):
        Robot.from_urdf(tmp_path)


def _joint(name, kind, parent, child, mimic=None, axis="0 0 1"):
    limit = "" if kind == "continuous" else '<limit lower="-1" upper="1" velocity="2" effort="1"/>'
    extra = f'<mimic joint="{mimic}" multiplier="0.5" offset="0.1"/>' if mimic else ""
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="0.1 0 0.3" rpy="0 0.2 0"/><axis xyz="{axis}"/>{limit}{extra}</joint>')


@pytest.mark.parametrize("joints, tip, kinds", [
    # a prismatic coordinate, then a continuous one with its mimic on the chain
    ([("j1", "prismatic", "a", "b"), ("j2", "continuous", "b", "c"), ("j3", "revolute", "c", "d", "j2"),
      ("j4", "revolute", "d", "e")], "e", ["prismatic", "revolute", "revolute"]),
    # a mimic first on the chain, following a prismatic joint off the chain
    ([("j1", "revolute", "a", "b", "j5"), ("j2", "revolute", "b", "c"), ("j3", "continuous", "c", "d"),
      ("j4", "revolute", "d", "e"), ("j5", "prismatic", "a", "f")], "e", ["revolute", "revolute", "revolute", "prismatic"]),
])
def test_the_solvers_read_each_coordinates_kind_from_the_packed_chain(joints, tip, kinds):
    """The kernels' per-coordinate prismatic mask (restart windows, whole-turn folding) equals the
    robot's, also in the coupled layout, where the packed joint rows are not the coordinates."""
    from kinverse.model._layout import coordinate_prismatic

    links = "".join(f'<link name="{n}"/>' for n in "abcdef")
    robot = Robot.from_urdf(urdf(links + "".join(_joint(*j) for j in joints)), base_link="a", tip_link=tip)
    assert robot.compiled.coupled and list(robot.joint_kinds) == kinds
    out = np.empty(robot.dof, dtype=np.bool_)
    coordinate_prismatic(robot.packed, out)
    assert out.tolist() == robot.prismatic.tolist() == [k == "prismatic" for k in kinds]
    plain = robots.load("stanford")  # RRPRRR: the plain layout
    out = np.empty(plain.dof, dtype=np.bool_)
    coordinate_prismatic(plain.packed, out)
    assert out.tolist() == plain.prismatic.tolist() and out.sum() == 1
