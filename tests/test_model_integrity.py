"""Model-package items of the house and integrity issues: each test failed before its fix."""

import ast
import math
import pathlib

import numpy as np
import pytest

import kinverse
from kinverse import InputError, Joint, ModelError, Robot, URDFError, robots
from kinverse.model import _kernels, _single
from kinverse.transforms import transform

MODEL = pathlib.Path(kinverse.__file__).parent / "model"


def _imports(path):
    """Every kinverse module a file imports, at module level or inside functions."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("kinverse"):
            found.add(node.module)
            found.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith("kinverse"))
    return found


def test_model_package_imports_flow_one_way():
    modules = {f"kinverse.model.{p.stem}": p for p in MODEL.glob("*.py") if p.stem != "__init__"}
    graph = {name: {m for m in _imports(path) if m in modules and m != name} for name, path in modules.items()}
    order = []
    while graph:
        ready = sorted(name for name, deps in graph.items() if not deps & set(graph))
        assert ready, f"import circle among {sorted(graph)}"
        order += ready
        for name in ready:
            del graph[name]
    assert "kinverse.model.robot" not in _imports(MODEL / "urdf.py")


@pytest.mark.parametrize("path", sorted(MODEL.glob("*.py")), ids=lambda p: p.name)
def test_model_modules_stay_small(path):
    assert len(path.read_text().splitlines()) <= 400


def test_private_state_is_declared_and_the_old_names_still_work():
    robot = robots.load("panda")
    fields = Robot.__dataclass_fields__
    assert "compiled" in fields and not fields["compiled"].init
    assert robot.packed is robot.compiled.packed
    assert not any(hasattr(robot, old) for old in ("_packed", "_limit_pairs", "_origins"))  # one name each
    np.testing.assert_array_equal(robot.compiled.limits, np.stack([robot.lower, robot.upper]))


def _arm(locked_value=None):
    joints = [Joint(f"j{i}", "revolute", transform(position=(0.0, 0.0, 0.3)), (0, 1, 0) if i % 2 else (0, 0, 1),
                    -2.0, 2.0) for i in range(5)]
    if locked_value is not None:
        joints[2] = joints[2].replace(lower=locked_value, upper=locked_value)
    return Robot(tuple(joints), tool=transform(position=(0.1, 0.0, 0.2)))


def test_equal_limits_lock_the_joint(rng):
    free = _arm()
    held = _arm(0.7)
    assert held.dof == 4 and held.locked == (("j2", 0.7),)
    assert "j2" not in held.joint_names and "locked" in repr(held)
    locked = free.lock({"j2": 0.7})
    q = rng.uniform(-2, 2, (5, 4))
    np.testing.assert_allclose(held.fk(q), locked.fk(q), atol=1e-14)
    np.testing.assert_allclose(held.jacobian(q), locked.jacobian(q), atol=1e-14)


def test_equal_limits_in_a_urdf_lock_and_placeholders_do_not():
    joint = ('<joint name="{n}" type="revolute"><parent link="{p}"/><child link="{c}"/><axis xyz="0 0 1"/>'
             '<origin xyz="0 0 0.2"/><limit {lim}/></joint>')
    text = ('<robot name="r"><link name="a"/><link name="b"/><link name="c"/>'
            + joint.format(n="j1", p="a", c="b", lim='lower="0.4" upper="0.4" velocity="1"')
            + joint.format(n="j2", p="b", c="c", lim='lower="0" upper="0" velocity="0" effort="0"') + "</robot>")
    robot = Robot.from_urdf(text)
    assert robot.joint_names == ("j2",) and robot.locked == (("j1", 0.4),)
    assert robot.lower[0] == -math.inf


@pytest.mark.parametrize("make", [
    lambda q: np.asfortranarray(np.tile(q, (3, 1))),
    lambda q: np.repeat(q, 2)[::2],
    lambda q: np.tile(q, (4, 2))[:, ::2],
    lambda q: np.frombuffer(q.tobytes(), dtype=np.float64),
    lambda q: np.frombuffer(b"\0" + q.tobytes(), dtype=np.float64, offset=1),
], ids=["fortran", "strided", "strided-batch", "read-only", "unaligned"])
def test_unusual_layouts_are_converted_before_the_kernels(make):
    robot = robots.load("ur5")
    q = np.array(robot.home) + 0.1
    robot.fk_jacobian(q)
    robot.fk_jacobian(np.tile(q, (2, 1)))
    robot.fk(np.tile(q, (2, 1)))
    robot.frames(q)
    kernels = (_kernels.fk_batch, _kernels.fk_jacobian_batch, _kernels.frames, _single.fk_kernel(False), _single.fk_jacobian_kernel(False))
    counts = [len(k.signatures) for k in kernels]
    arr = make(q)
    T, _ = robot.fk_jacobian(arr)
    np.testing.assert_allclose(T, np.broadcast_to(robot.fk(q), T.shape), atol=1e-14)
    np.testing.assert_allclose(robot.fk(arr), T, atol=1e-14)
    np.testing.assert_allclose(robot.jacobian(arr), robot.fk_jacobian(np.array(arr))[1], atol=1e-14)
    robot.frames(arr)
    assert [len(k.signatures) for k in kernels] == counts


def test_read_only_home_takes_the_compiled_path():
    robot = robots.load("panda")
    np.testing.assert_allclose(robot.fk(robot.home), robot.fk(np.array(robot.home)))


def test_masked_arrays_are_refused():
    robot = robots.load("panda")
    q = np.ma.masked_array(robot.home, mask=[0, 1, 0, 0, 0, 0, 0])
    for call in (robot.fk, robot.jacobian, robot.fk_jacobian, robot.check_q):
        with pytest.raises(InputError, match="masked"):
            call(q)


def test_ten_thousand_leaves_give_a_short_message():
    joints = "".join(f'<link name="leaf{i}"/><joint name="j{i}" type="revolute"><parent link="root"/>'
                     f'<child link="leaf{i}"/><limit lower="-1" upper="1"/></joint>' for i in range(10_000))
    with pytest.raises(URDFError) as info:
        Robot.from_urdf(f'<robot name="star"><link name="root"/>{joints}</robot>')
    message = str(info.value)
    assert len(message) < 500 and "10000" in message and "leaf0" in message and "9992 more" in message


def test_limits_print_as_plain_numbers():
    with pytest.raises(ModelError) as info:
        Joint("j", "revolute", lower=np.float64(2.5), upper=np.float64(1.5))
    assert "np.float64" not in str(info.value) and "2.5" in str(info.value)
    with pytest.raises(ModelError) as info:
        robots.load("panda").lock({"panda_joint1": np.float64(9.0)})
    assert "np.float64" not in str(info.value)


def test_iiwa14_limits_are_the_datasheet_degrees():
    robot = robots.load("iiwa14")
    stops = np.deg2rad([170, 120, 170, 120, 170, 120, 175])
    np.testing.assert_array_equal(robot.upper, stops)
    np.testing.assert_array_equal(robot.lower, -stops)
    assert robot.within_limits(stops) and robot.within_limits(-stops)


@pytest.mark.parametrize("value", ["1_0", "0x1p0", "nan", "1,5", "١"])
def test_urdf_numbers_are_decimal_only(value):
    text = ('<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/>'
            f'<child link="b"/><limit lower="-1" upper="{value}"/></joint></robot>')
    with pytest.raises(URDFError, match="decimal"):
        Robot.from_urdf(text)


def test_kernel_caches_are_stamped_with_the_files_they_inline(monkeypatch):
    # numba checks a cache against its function's own file; the loop kernels inline _kernels.
    from kinverse import _numba_cache
    from kinverse.clik import _loop_kernels

    kernel = next(v for v in vars(_loop_kernels).values() if hasattr(v, "py_func"))
    locator = _numba_cache.KinverseCacheLocator(kernel.py_func, kernel.py_func.__code__.co_filename)
    assert _kernels.__file__ in _numba_cache._sources(_loop_kernels.__name__)
    before = locator.get_source_stamp()
    real = _numba_cache._file_hash
    monkeypatch.setattr(_numba_cache, "_file_hash", lambda p: "edited" if p == _kernels.__file__ else real(p))
    assert locator.get_source_stamp() != before
