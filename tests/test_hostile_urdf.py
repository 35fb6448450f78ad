"""Hostile URDF input: only kinverse errors come out, quickly, and never a hang.

Random element trees, random bytes, truncated and mutated real files, XML attacks
(entity bombs, external entities, DTDs, XInclude), oversized, deeply nested and long
files, odd encodings; and a replay of the coverage-guided fuzzer's corpus (fuzz/).
"""

from __future__ import annotations

import math
import pathlib
import sys
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import urdf_trees

from kinverse import KinverseError, ModelError, Robot, URDFError
from kinverse.model.urdf import MAX_URDF_BYTES

ROOT = pathlib.Path(__file__).parent.parent
SHIPPED = sorted((ROOT / "kinverse" / "model" / "robot_data").glob("*.urdf")) + sorted((ROOT / "tests" / "data").glob("*.urdf"))
CORPUS = ROOT / "fuzz" / "corpus" / "urdf"
SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
QUICK = 10.0  # [s] generous bound for any single refusal on a loaded machine (an expansion attack takes minutes)


def parse_or_refuse(source, **kwargs):
    """Parse; a KinverseError is fine; any other exception, a slow answer or a robot
    whose home pose is not finite fails the test."""
    start = time.perf_counter()
    try:
        robot = Robot.from_urdf(source, **kwargs)
    except KinverseError as exc:
        assert str(exc), "an error without a message"
        robot, error = None, exc
    # Timed before any forward kinematics: a first call may compile a kernel.
    assert time.perf_counter() - start < QUICK
    if robot is not None:
        error = None
        assert np.all(np.isfinite(robot.home)) and np.all(np.isfinite(robot.fk(robot.home)))
    return robot, error


def chain_urdf(n, extra=""):
    links = "".join(f'<link name="l{i}"/>' for i in range(n + 1))
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
        f'<origin xyz="0 0 0.1"/><axis xyz="0 1 0"/><limit lower="-1" upper="1"/></joint>'
        for i in range(n))
    return f'<robot name="chain">{extra}{links}{joints}</robot>'


# ---------------------------------------------------------------------- generated input
@settings(SETTINGS, max_examples=80)
@given(text=urdf_trees())
def test_random_element_trees(text):
    parse_or_refuse(text)
    parse_or_refuse(text.encode("utf-8"))


@SETTINGS
@given(data=st.binary(max_size=512))
def test_random_bytes(data):
    parse_or_refuse(data)
    parse_or_refuse(b"<robot>" + data)


@SETTINGS
@given(path=st.sampled_from(SHIPPED), cut=st.floats(0, 1))
def test_truncated_real_files(path, cut):
    data = path.read_bytes()
    robot, error = parse_or_refuse(data[: int(cut * len(data))])
    assert robot is None or cut > 0.9  # a real file cut short is malformed


@SETTINGS
@given(path=st.sampled_from(SHIPPED), data=st.data())
def test_mutated_real_files(path, data):
    raw = bytearray(path.read_bytes())
    for _ in range(data.draw(st.integers(1, 8))):
        kind = data.draw(st.sampled_from(["flip", "insert", "delete", "number"]))
        i = data.draw(st.integers(0, len(raw) - 1))
        if kind == "flip":
            raw[i] = data.draw(st.integers(0, 255))
        elif kind == "insert":
            raw[i:i] = data.draw(st.sampled_from([b"<", b">", b'"', b"&", b"nan", b"inf", b"-", b"1e999",
                                                  b"<joint>", b"</link>", b"\x00", b"\xff"]))
        elif kind == "delete":
            del raw[i: i + data.draw(st.integers(1, 40))]
        else:
            raw[i:i] = data.draw(st.sampled_from([b"1e308 ", b"-1e308 ", b"0 ", b"9" * 400]))
    parse_or_refuse(bytes(raw))


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_files_parse_from_path_text_and_bytes(path):
    robots = [parse_or_refuse(src)[0] for src in (path, str(path), path.read_text(), path.read_bytes())]
    assert all(r is not None for r in robots)
    assert len({r.dof for r in robots}) == 1


# ---------------------------------------------------------------------- XML attacks
BILLION_LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE lolz [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
<!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
<!ENTITY lol4 "&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;">
<!ENTITY lol5 "&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;">
<!ENTITY lol6 "&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;">
<!ENTITY lol7 "&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;">
<!ENTITY lol8 "&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;">
<!ENTITY lol9 "&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;">]>
<robot name="&lol9;"><link name="a"/></robot>"""

QUADRATIC = ('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "' + "x" * 50_000 + '">]>'
             '<robot name="r"><link name="' + "&a;" * 5_000 + '"/></robot>')

UNSAFE = {
    "billion laughs": BILLION_LAUGHS,
    "quadratic blowup": QUADRATIC,
    "external entity, local file": '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
                                   '<robot name="&x;"><link name="a"/></robot>',
    "external entity, URL": '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x SYSTEM "http://127.0.0.1:9/x">]>'
                            '<robot name="&x;"><link name="a"/></robot>',
    "parameter entity": '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY % p SYSTEM "http://127.0.0.1:9/p.dtd"> %p;]>'
                        '<robot name="r"/>',
    "external DTD": '<?xml version="1.0"?><!DOCTYPE robot SYSTEM "http://127.0.0.1:9/robot.dtd"><robot/>',
    "internal DTD": '<?xml version="1.0"?><!DOCTYPE robot [<!ELEMENT robot ANY>]><robot name="r"><link name="a"/></robot>',
}


@pytest.mark.parametrize("case", sorted(UNSAFE))
@pytest.mark.parametrize("as_bytes", [False, True])
def test_unsafe_xml_refused_quickly(case, as_bytes):
    text = UNSAFE[case]
    start = time.perf_counter()
    with pytest.raises(URDFError, match="unsafe XML refused|DTD|entit"):
        Robot.from_urdf(text.encode() if as_bytes else text)
    assert time.perf_counter() - start < QUICK


def test_xinclude_and_processing_instructions_are_inert(tmp_path):
    """XInclude is not processed and processing instructions are ignored: the included
    file's extra link would make the chain ambiguous (two leaves) if it were read."""
    other = tmp_path / "other.urdf"
    other.write_text('<link name="extra"/><joint name="je" type="fixed"><parent link="l0"/>'
                     '<child link="extra"/></joint>')
    text = chain_urdf(2).replace(
        '<robot name="chain">',
        f'<?xml version="1.0"?><?xml-stylesheet href="file:///etc/passwd"?>'
        f'<robot name="chain" xmlns:xi="http://www.w3.org/2001/XInclude">'
        f'<xi:include href="{other}" parse="xml"/><?php system("x"); ?>')
    robot, error = parse_or_refuse(text)
    assert error is None and robot.dof == 2 and robot.tip_link == "l2"


def test_oversized_text_bytes_and_file_refused(tmp_path):
    big = chain_urdf(1).replace("</robot>", "<!--" + " " * MAX_URDF_BYTES + "--></robot>")
    for source in (big, big.encode()):
        start = time.perf_counter()
        with pytest.raises(URDFError, match="above the limit"):
            Robot.from_urdf(source)
        assert time.perf_counter() - start < QUICK
    path = tmp_path / "big.urdf"
    path.write_text(big)
    with pytest.raises(URDFError, match="above the limit"):
        Robot.from_urdf(path)


@pytest.mark.parametrize("depth", [100_000])
def test_deeply_nested_elements(depth):
    text = "<robot>" + "<a>" * depth + "</a>" * depth + "</robot>"
    _, error = parse_or_refuse(text)
    assert isinstance(error, URDFError)
    text = chain_urdf(1).replace("</robot>", "<a>" * depth + "</a>" * depth + "</robot>")
    robot, error = parse_or_refuse(text)
    assert error is None and robot.dof == 1


def test_long_chains_parse_in_linear_time():
    """Four times the joints take about four times as long (a quadratic cycle check or
    list lookup made 12,000 joints take 10+ s, sixteen times 3,000)."""
    times = {}
    for n in (3_000, 12_000):
        text = chain_urdf(n)
        start = time.perf_counter()
        robot = Robot.from_urdf(text)
        times[n] = time.perf_counter() - start
        assert robot.dof == n
    np.testing.assert_allclose(robot.fk(np.zeros(12_000))[:3, 3], [0, 0, 1200.0], rtol=1e-12)
    assert times[12_000] < 8.0 * times[3_000] + 0.5, times
    assert times[12_000] < 10.0, times


def test_many_leaves_listed_quickly():
    n = 6_000
    links = '<link name="base"/>' + "".join(f'<link name="l{i}"/>' for i in range(n))
    joints = "".join(f'<joint name="j{i}" type="fixed"><parent link="base"/><child link="l{i}"/></joint>'
                     for i in range(n))
    start = time.perf_counter()
    with pytest.raises(URDFError, match="several leaf links"):
        Robot.from_urdf(f"<robot>{links}{joints}</robot>")
    assert time.perf_counter() - start < QUICK


# ---------------------------------------------------------------------- encodings and sources
def test_byte_order_mark_is_accepted():
    text = chain_urdf(2)
    for source in ("\ufeff" + text, b"\xef\xbb\xbf" + text.encode(), "\ufeff  \n" + text):
        robot, error = parse_or_refuse(source)
        assert error is None and robot.dof == 2


def test_utf16_with_bom_and_declared_latin1_are_parsed():
    text = chain_urdf(1).replace('name="chain"', 'name="caf\u00e9"')
    assert Robot.from_urdf(text.encode("utf-16")).name == "caf\u00e9"
    latin = ('<?xml version="1.0" encoding="ISO-8859-1"?>' + text).encode("latin-1")
    assert Robot.from_urdf(latin).name == "caf\u00e9"


@pytest.mark.parametrize("data", [
    b"<robot name='\xe9\xff'><link name='a'/></robot>",  # not UTF-8
    b"<?xml version='1.0' encoding='no-such-codec'?><robot/>",
    b"<?xml version='1.0' encoding='utf-32'?><robot/>",
    b"\xff\xfe\x00\x00garbage",
    b"\x00" * 64,
    b"",
], ids=["latin1-undeclared", "unknown-encoding", "wrong-declared", "utf32-bom-garbage", "nul", "empty"])
def test_undecodable_bytes_refused(data):
    _, error = parse_or_refuse(data)
    assert isinstance(error, URDFError)


@pytest.mark.parametrize("source", ["no/such/file.urdf", "nul\x00byte.urdf", "x" * 5000, "", "/"],
                         ids=["missing", "nul-byte", "too-long", "empty", "directory"])
def test_unreadable_paths_refused(source):
    with pytest.raises(URDFError, match="cannot read URDF file|malformed|not a regular file"):
        Robot.from_urdf(source)


@pytest.mark.parametrize("bad", [None, 3, 2.5, ["<robot/>"], object()], ids=repr)
def test_wrong_source_types_refused(bad):
    with pytest.raises(URDFError, match="URDF must be a path or the URDF text"):
        Robot.from_urdf(bad)


@pytest.mark.parametrize("key", ["base_link", "tip_link"])
@pytest.mark.parametrize("bad", [[], 3, {"a": 1}, b"l0"], ids=repr)
def test_wrong_link_argument_types_name_the_argument(key, bad):
    with pytest.raises(URDFError, match=key):
        Robot.from_urdf(chain_urdf(2), **{key: bad})


# ---------------------------------------------------------------------- hostile numbers
def test_overflowing_axis_is_normalized_without_warnings():
    text = chain_urdf(1).replace('<axis xyz="0 1 0"/>', '<axis xyz="1e200 1e200 0"/>')
    robot = Robot.from_urdf(text)
    np.testing.assert_allclose(robot.joints[0].axis, [math.sqrt(0.5), math.sqrt(0.5), 0], atol=1e-15)
    tiny = chain_urdf(1).replace('<axis xyz="0 1 0"/>', '<axis xyz="1e-200 0 0"/>')
    with pytest.raises(URDFError, match="zero axis"):
        Robot.from_urdf(tiny)


@pytest.mark.parametrize("limits", ['lower="inf" upper="inf"', 'lower="-inf" upper="-inf"',
                                    'lower="1e999" upper="1e999"'])
def test_limits_without_a_finite_position_refused(limits):
    text = chain_urdf(1).replace('lower="-1" upper="1"', limits)
    with pytest.raises(URDFError, match="no finite position"):
        Robot.from_urdf(text)


def test_joint_limits_without_a_finite_position_refused_in_the_model():
    from kinverse import Joint

    for lower, upper in ((math.inf, math.inf), (-math.inf, -math.inf)):
        with pytest.raises(ModelError, match="no finite position"):
            Joint("j", "revolute", lower=lower, upper=upper)


# ---------------------------------------------------------------------- the fuzzer's corpus
def test_fuzz_corpus_replays():
    """Every file the coverage-guided fuzzer kept (fuzz/corpus/urdf) goes through the
    harness's own input handling (fuzz/_urdf_input.py: bytes, text, base/tip links picked by
    the first byte) with nothing but kinverse errors; the whole replay stays short."""
    sys.path.insert(0, str(CORPUS.parent.parent))
    try:
        from _urdf_input import run_input
    finally:
        sys.path.pop(0)
    files = sorted(CORPUS.iterdir())
    assert len(files) >= 6  # at least the seeds
    start = time.perf_counter()
    for path in files:
        run_input(path.read_bytes())
    assert time.perf_counter() - start < 10.0
