"""kinverse.Model on hand-made trees: mimic couplings, chains cut from the tree, floating base,
and bad input. The judges are finite differences and the serial Robot of the same joints."""

import numpy as np
import pytest

from kinverse import InputError, Model, ModelError, Robot, URDFError
from kinverse.transforms import rpy_to_matrix, so3_exp, transform


def _joint(name, parent, child, kind="revolute", axis="0 0 1", xyz="0.1 0 0.2", extra=""):
    limit = '<limit lower="-2" upper="2" velocity="3"/>' if kind in ("revolute", "prismatic") else ""
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}" rpy="0.1 -0.2 0.3"/><axis xyz="{axis}"/>{limit}{extra}</joint>')


def _urdf(*joints, links=None):
    names = links or sorted({p for j in joints for p in _links_of(j)})
    return '<robot name="t">' + "".join(f'<link name="{n}"/>' for n in names) + "".join(joints) + "</robot>"


def _links_of(joint):
    return [joint.split(f'<{tag} link="')[1].split('"')[0] for tag in ("parent", "child")]


# base -> a -> b -> hand ; hand -> left (j_left), hand -> right (mimics j_left, -1),
# right -> tip (mimics right: a chain of mimics); base -> c (a second branch).
TREE = _urdf(
    _joint("j1", "base", "a"),
    _joint("j2", "a", "b", axis="0 1 0"),
    _joint("fixed", "b", "hand", kind="fixed"),
    _joint("j_left", "hand", "left", kind="prismatic", axis="0 1 0"),
    _joint("j_right", "hand", "right", kind="prismatic", axis="0 -1 0",
           extra='<mimic joint="j_left" multiplier="-1" offset="0.01"/>'),
    _joint("j_tip", "right", "tip", axis="1 0 0", extra='<mimic joint="j_right" multiplier="2" offset="0.1"/>'),
    _joint("j3", "base", "c", axis="1 0 0"),
)


def _numeric(model, q, frame, h=1e-6):
    J = np.zeros((6, model.dof))
    for i in range(model.dof):
        dq = np.zeros(model.dof)
        dq[i] = h
        Tp, Tm = model.fk(q + dq, frame), model.fk(q - dq, frame)
        J[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ model.fk(q, frame)[:3, :3].T
        J[3:, i] = W[2, 1], W[0, 2], W[1, 0]
    return J


def test_mimic_joints_are_not_coordinates_and_chains_of_mimics_fold():
    model = Model.from_urdf(TREE)
    assert model.joint_names == ("j1", "j3", "j2", "j_left")
    assert model.mimic["j_right"] == ("j_left", -1.0, 0.01)
    source, m, o = model.mimic["j_tip"]
    assert source == "j_left" and m == -2.0 and o == pytest.approx(2 * 0.01 + 0.1)
    assert set(model.frames) == {"base", "a", "b", "hand", "left", "right", "tip", "c"}


@pytest.mark.parametrize("frame", ["tip", "right", "left", "c", "b"])
def test_jacobians_match_finite_differences(frame, rng):
    model = Model.from_urdf(TREE)
    for q in rng.uniform(-1.5, 1.5, (3, model.dof)):
        np.testing.assert_allclose(model.jacobian(q, frame), _numeric(model, q, frame), atol=1e-7)


def test_chains_through_mimic_joints_equal_the_tree(rng):
    model = Model.from_urdf(TREE)
    tip = model.chain("tip")
    assert tip.joint_names == ("j1", "j2", "j_left") and len(tip.joints) == 4 and tip.compiled.coupled
    sub = model.chain("tip", base="hand")
    assert sub.joint_names == ("j_left",)
    q = rng.uniform(-1.5, 1.5, (5, model.dof))
    T, J = model.fk_jacobian(q, "tip")
    cols = [model.joint_names.index(n) for n in tip.joint_names]
    T_c, J_c = tip.fk_jacobian(q[:, cols])
    np.testing.assert_allclose(T_c, T, atol=1e-12)
    np.testing.assert_allclose(J_c, J[..., cols], atol=1e-12)
    np.testing.assert_allclose(tip.frames(q[0, cols])[-1], T[0], atol=1e-12)
    # The same chain from the serial reader, with its mimic joints on it.
    np.testing.assert_allclose(Robot.from_urdf(TREE, tip_link="tip").fk(q[:, cols]), T, atol=1e-12)
    locked = tip.lock({"j_left": 0.3})
    np.testing.assert_allclose(locked.fk(q[:, cols[:2]]),
                               tip.fk(np.column_stack([q[:, cols[:2]], np.full(5, 0.3)])), atol=1e-12)


def test_several_frames_at_once(rng):
    model = Model.from_urdf(TREE)
    q = rng.uniform(-1, 1, (2, 3, model.dof))
    T = model.fk(q, ["tip", "c"])
    assert T.shape == (2, 3, 2, 4, 4)
    np.testing.assert_allclose(T[..., 1, :, :], model.fk(q, "c"))
    assert model.fk(q).shape == (2, 3, len(model.frames), 4, 4)
    assert model.jacobian(q, ["tip", "c"]).shape == (2, 3, 2, 6, model.dof)



@pytest.mark.parametrize("axis", ["1 0 0", "-1 0 0", "0 1 0", "0 -1 0", "0 0 1", "0 0 -1", "0.6 0 -0.8"])
def test_each_joint_axis_turns_as_the_axis_angle_formula(axis, rng):
    # Coordinate axes take their own closed forms in the kernels; so3_exp is the judge for all.
    model = Model.from_urdf(_urdf(_joint("j", "base", "link", axis=axis)))
    q = rng.uniform(-2, 2, 1)
    u = np.array([float(x) for x in axis.split()])
    origin = transform(rpy_to_matrix(0.1, -0.2, 0.3), [0.1, 0, 0.2])
    np.testing.assert_allclose(model.fk(q, "link"), origin @ transform(so3_exp(u * q[0])), atol=1e-14)


@pytest.mark.parametrize("make", [
    lambda q: np.frombuffer(q.tobytes(), dtype=np.float64),  # read-only
    lambda q: np.repeat(q, 2)[::2],  # strided
    lambda q: np.frombuffer(b"\0" + q.tobytes(), dtype=np.float64, offset=1),  # unaligned
], ids=["read-only", "strided", "unaligned"])
def test_any_one_configuration_takes_the_compiled_path_without_a_new_compile(make, rng):
    from kinverse.model import _tree_kernels

    model = Model.from_urdf(TREE)
    q = rng.uniform(-1, 1, model.dof)
    calls = (lambda x: model.fk(x), lambda x: model.fk(x, ["tip", "c"]), lambda x: model.jacobian(x, "tip"),
             lambda x: model.fk_jacobian(x, ["tip", "left"]))
    expected = [call(q) for call in calls]
    kernels = _tree_kernels.one_q_kernels()
    counts = [len(k.signatures) for k in kernels]
    def flat(result):
        return np.concatenate([np.ravel(a) for a in result]) if isinstance(result, tuple) else np.ravel(result)

    for call, want in zip(calls, expected):
        np.testing.assert_array_equal(flat(call(make(q))), flat(want))
        # The batch kernels are the judge of the one-configuration ones.
        np.testing.assert_allclose(flat(call(q[np.newaxis])), flat(want), atol=1e-15)
    assert [len(k.signatures) for k in kernels] == counts
    with pytest.raises(InputError):
        model.fk(np.full(model.dof, np.nan))
    with pytest.raises(InputError):
        model.jacobian(np.zeros(model.dof + 1), "tip")

def test_floating_base_composes_with_the_fixed_tree(rng):
    fixed = Model.from_urdf(TREE)
    floating = Model.from_urdf(TREE, floating=True)
    assert floating.dof == fixed.dof + 6 and floating.joint_names[6:] == fixed.joint_names
    base = rng.uniform(-1, 1, 6)
    q = rng.uniform(-1, 1, fixed.dof)
    yaw, pitch, roll = base[3:]
    T_base = transform(rpy_to_matrix(roll, pitch, yaw), base[:3])
    np.testing.assert_allclose(floating.fk(np.concatenate([base, q])), T_base @ fixed.fk(q), atol=1e-12)
    qf = np.concatenate([base, q])
    np.testing.assert_allclose(floating.jacobian(qf, "tip"), _numeric(floating, qf, "tip"), atol=1e-7)


def test_unknown_frames_list_near_matches():
    model = Model.from_urdf(TREE)
    with pytest.raises(ModelError, match=r"'tpi' is not a frame.*did you mean 'tip'"):
        model.fk(np.zeros(model.dof), "tpi")
    with pytest.raises(ModelError, match="did you mean 'right'"):
        model.jacobian(np.zeros(model.dof), ["tip", "rigth"])
    with pytest.raises(ModelError, match="did you mean 'right'"):
        model.chain("rigth")
    with pytest.raises(InputError, match="shape"):
        model.fk(np.zeros(model.dof + 1), "tip")


@pytest.mark.parametrize("text, match", [
    (_urdf(_joint("j1", "a", "b"), _joint("j2", "b", "a")), "cycle"),
    (_urdf(_joint("j1", "a", "b"), _joint("j2", "c", "d")), "2 root links"),
    (_urdf(_joint("j1", "a", "b", extra='<mimic joint="j2"/>'), _joint("j2", "b", "c", extra='<mimic joint="j1"/>')),
     "mimic cycle: j1 -> j2 -> j1"),
    (_urdf(_joint("j1", "a", "b", extra='<mimic joint="j_1"/>')), "mimics a missing joint.*'j_1' is not a joint"),
    (_urdf(_joint("j1", "a", "b", extra='<mimic joint="j1"/>')), "mimics itself"),
    (_urdf(_joint("j1", "a", "b", kind="floating"), _joint("j2", "b", "c")), "floating=True"),
    (_urdf(_joint("j1", "a", "b"), _joint("j2", "b", "c", kind="planar")), "planar"),
])
def test_bad_trees_get_clear_errors(text, match):
    with pytest.raises(URDFError, match=match):
        Model.from_urdf(text)


def test_a_broken_mimic_off_the_chain_does_not_block_the_chain():
    text = _urdf(_joint("j1", "a", "b"), _joint("j2", "a", "c", extra='<mimic joint="nope"/>'))
    assert Robot.from_urdf(text, tip_link="b").joint_names == ("j1",)
    with pytest.raises(URDFError, match="nope"):
        Robot.from_urdf(text, tip_link="c")


def test_floating_joint_root_is_the_floating_base(rng):
    text = _urdf(_joint("free", "world", "a", kind="floating"), _joint("j1", "a", "b"))
    model = Model.from_urdf(text, floating=True)
    assert model.dof == 7
    q = rng.uniform(-1, 1, 7)
    np.testing.assert_allclose(model.jacobian(q, "b"), _numeric(model, q, "b"), atol=1e-7)


def test_the_solvers_take_a_chain_with_mimic_joints():
    import kinverse

    robot = Model.from_urdf(TREE).chain("tip")
    goal = robot.fk(np.array([0.3, -0.4, 0.2]))[:3, 3]
    result = kinverse.solve(robot, goal, task=kinverse.Task.position(), seed=0)
    assert result.success
    np.testing.assert_allclose(robot.fk(result.q)[:3, 3], goal, atol=1e-5)


def test_cli_lists_frames_joints_and_mimic_couplings_of_a_file(tmp_path, capsys):
    import json

    from kinverse.cli import main

    path = tmp_path / "tree.urdf"
    path.write_text(TREE)
    assert main(["robots", str(path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    model = Model.from_urdf(TREE)
    assert [j["name"] for j in data["joints"]] == list(model.joint_names)
    assert {m["joint"]: (m["source"], m["multiplier"]) for m in data["mimic"]} == {
        "j_right": ("j_left", -1.0), "j_tip": ("j_left", -2.0)}
    assert data["frames"] == list(model.frames)
    assert main(["robots", str(path)]) == 0
    assert "mimic: j_right = -1 * j_left + 0.01" in capsys.readouterr().out
    assert main(["robots", str(tmp_path / "missing.urdf")]) == 2
