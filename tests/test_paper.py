"""The paper's claims (Section 3, Figs. 3.2 and 3.3) as regression tests, with stated margins."""

import json

import numpy as np
import pytest

from kinverse import InputError, paper, robots
from kinverse.cli import main


@pytest.fixture(scope="module")
def report():
    return paper.run(paper.Settings(sweep=False))


def test_set1_error_considerably_smaller_with_gain_adjusting(report):
    plain, adjusted = report.get("set1", "plain"), report.get("set1", "adjusted")
    assert plain.max_error / adjusted.max_error >= 2.0  # margin stated in the issue
    assert plain.rms_error > adjusted.rms_error


def test_set1_shoulder_joint_anticipates_its_motion(report):
    plain, adjusted = report.get("set1", "plain"), report.get("set1", "adjusted")
    assert adjusted.waist_rise_time is not None and plain.waist_rise_time is not None
    assert adjusted.waist_rise_time < plain.waist_rise_time
    assert adjusted.waist_rise_time < adjusted.closest_time  # it rises before the closest approach


def test_set2_error_improves_and_sliding_joint_slows(report):
    plain, adjusted = report.get("set2", "plain"), report.get("set2", "adjusted")
    assert plain.max_error / adjusted.max_error >= 1.2
    assert adjusted.peak_rates[0] < plain.peak_rates[0]
    assert all(claim["holds"] for claim in report.claims)


def test_both_schemes_start_with_the_same_gains(report):
    for set_name in ("set1", "set2"):
        plain, adjusted = report.get(set_name, "plain"), report.get(set_name, "adjusted")
        np.testing.assert_allclose(adjusted.result.gains[0], plain.result.gains[0], rtol=1e-12)
        np.testing.assert_array_equal(adjusted.result.q[0], plain.result.q[0])
        np.testing.assert_array_equal(adjusted.result.t, plain.result.t)


def test_start_configuration_is_on_the_line(report):
    run = report.get("set1", "plain")
    np.testing.assert_allclose(run.result.robot.fk(run.result.q[0])[:3, 3], [-0.4, 0.15, 0.2], atol=1e-12)
    run = report.get("set2", "plain")
    np.testing.assert_allclose(robots.load("dexter").fk(run.result.q[0])[:3, 3], [-0.3, 0.3, 0.2], atol=1e-12)


@pytest.mark.parametrize("gain", [25.0, 100.0])
def test_claims_hold_at_other_gain_levels(gain):
    report = paper.run(paper.Settings(gain=gain, sweep=False, context=False))
    ratio = report.get("set1", "plain").max_error / report.get("set1", "adjusted").max_error
    assert ratio >= 2.0
    assert report.get("set2", "adjusted").max_error < report.get("set2", "plain").max_error


def test_sweep_shows_where_it_helps():
    report = paper.run(paper.Settings(sweep_distances=(0.1, 0.3), sweep_gains=(50.0,), context=False))
    by_distance = {p.distance: p for p in report.sweep}
    assert by_distance[0.1].ratio >= 2.0
    assert by_distance[0.3].ratio < by_distance[0.1].ratio  # the benefit fades far from the axis


def test_outputs_written_and_consistent(tmp_path, report):
    matplotlib = pytest.importorskip("matplotlib")
    files = paper.write_outputs(report, tmp_path / "out")
    names = {f.split("/")[-1] for f in files}
    assert {"fig3_2.png", "fig3_2.svg", "fig3_3.png", "table.csv", "summary.json", "context.png"} <= names
    image = matplotlib.image.imread(tmp_path / "out" / "fig3_2.png")
    assert image.std() > 0.05  # a drawn figure, not a blank canvas
    data = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert data["runs"][0]["max_error_m"] == report.runs[0].max_error
    assert "h" in data["assumed_dexter_dimensions"]
    rows = (tmp_path / "out" / "table.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + len(report.runs)
    with pytest.raises(InputError, match="--force"):
        paper.write_outputs(report, tmp_path / "out")
    assert not list((tmp_path / "out").glob("*.part"))


@pytest.mark.parametrize(
    "kwargs, match",
    [(dict(distance=-0.1), "distance"), (dict(distance=0.9), "leaves the workspace"), (dict(dt=0.0), "dt"),
     (dict(gain=float("nan")), "gain"), (dict(speed=-1.0), "speed"), (dict(sweep_distances=(0.1, -1.0)), "sweep"),
     (dict(height=1.2), "workspace")],
)
def test_bad_settings(kwargs, match):
    with pytest.raises(InputError, match=match):
        paper.Settings(**kwargs)


def test_cli(tmp_path, capsys):
    out = tmp_path / "p"
    assert main(["paper", "--out", str(out), "--no-sweep", "--no-context", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {c["holds"] for c in data["claims"]} == {True}
    assert main(["paper", "--out", str(out), "--no-sweep", "--no-context"]) == 2
    assert "--force" in capsys.readouterr().err
    assert main(["paper", "--out", str(out), "--no-sweep", "--no-context", "--force"]) == 0
    text = capsys.readouterr().out
    assert "ASSUMED" in text and "Eq. (2.3)" in text and "[holds]" in text
    assert main(["paper", "--distance", "-1", "--out", str(tmp_path / "q")]) == 2
    assert "distance" in capsys.readouterr().err
    assert not (tmp_path / "q").exists()


def test_an_interrupted_rewrite_keeps_the_old_run(tmp_path, report, monkeypatch):
    pytest.importorskip("matplotlib")
    from kinverse._outputs import check_outputs
    from kinverse.paper import report as paper_report

    folder = tmp_path / "out"
    paper.write_outputs(report, folder)
    before = {p.name: p.read_bytes() for p in folder.iterdir()}

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(paper_report, "figure_context", interrupted)
    with pytest.raises(KeyboardInterrupt):
        paper.write_outputs(report, folder, force=True)
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before
    assert "summary.json" in check_outputs(folder)


def test_settings_messages_show_plain_numbers():
    with pytest.raises(InputError) as caught:
        paper.Settings(dt=np.float64(-0.5))
    assert "got -0.5" in str(caught.value) and "np.float64" not in str(caught.value)


# ---------------------------------------------------------------------------- beyond the figures
def test_gain_bound_along_the_line_against_numpy(report):
    design = report.gain_bound
    s = report.settings
    arm = robots.load("dexter").lock({"q1_rail": 0.0})
    q0 = paper.arm_configuration([-s.half_length, s.distance, s.height])
    shared = s.gain * np.maximum(np.linalg.norm(arm.jacobian(q0)[:3], axis=0), s.threshold)
    for i in (0, len(design.x) // 3, len(design.x) // 2, len(design.x) - 1):
        q = paper.arm_configuration([design.x[i], s.distance, s.height])
        J = arm.jacobian(q)[:3]
        plain = 2.0 / (s.dt * np.linalg.eigvalsh(J @ J.T).max())  # k* of K = k I
        normalized = shared / np.maximum(np.linalg.norm(J, axis=0), s.threshold)
        adjusted = 2.0 / (s.dt * np.abs(np.linalg.eigvals((J * normalized) @ J.T)).max()) * s.gain
        assert design.plain[i] == pytest.approx(plain, rel=1e-9)
        assert design.adjusted[i] == pytest.approx(adjusted, rel=1e-9)
    # The design-tool argument: the adjusted bound varies less along the line.
    assert design.adjusted.max() / design.adjusted.min() < design.plain.max() / design.plain.min()


def test_runs_below_the_bound_converge_and_above_it_oscillate(report):
    for scheme in ("plain", "adjusted"):
        below = report.gain_bound.runs[scheme, 0.9].error_norm
        above = report.gain_bound.runs[scheme, 1.1].error_norm
        assert np.nanmax(below) < 5e-3  # metres: tracks the line
        assert np.nanmax(above) > 100 * np.nanmax(below)


def test_set2_rail_run_is_free_of_the_stop_and_the_original_is_not(report):
    for scheme in ("plain", "adjusted"):
        original, free = report.get("set2", scheme), report.get("set2_rail", scheme)
        assert any(e.kind == "clamped" and e.joint == 0 for e in original.result.events)
        assert not any(e.kind == "clamped" for e in free.result.events)
        assert np.abs(free.result.q[:, 0]).max() <= report.settings.rail_range
        assert np.abs(free.result.q[:, 0]).max() > 0.5  # it would have passed the assumed stop
        assert free.result.robot.upper[0] == report.settings.rail_range
    assert all(c["holds"] for c in report.claims if c["set"] == "set2_rail")


def test_feed_forward_like_for_like_and_an_active_dls(report):
    for set_name in ("set1", "set2"):
        names = {r.scheme for r in report.runs if r.set == set_name}
        assert {"plain", "adjusted", "plain_ff", "adjusted_ff", "pinv", "dls", "dls_active", "pinv_noff",
                "dls_noff"} <= names
    # Without its feed-forward the pseudo-inverse loop lags by speed / k (first order, cruise).
    assert report.get("set1", "pinv_noff").max_error == pytest.approx(report.settings.speed / report.settings.gain,
                                                                       rel=0.02)
    assert report.get("set1", "pinv").max_error < 1e-2 * report.get("set1", "pinv_noff").max_error
    # The feed-forward lowers the transpose schemes' error; the adjustment still helps with it.
    assert report.get("set1", "adjusted_ff").max_error < report.get("set1", "plain_ff").max_error
    # The active DLS damps where sigma_min of the position Jacobian drops below its threshold.
    run = report.get("set1", "dls_active")
    J = run.result.robot.fk_jacobian(run.result.q)[1][:, :3, :]
    sigma_min = np.linalg.svd(J, compute_uv=False)[:, -1]
    assert 0.1 < np.mean(sigma_min < 0.2) < 0.9
    assert run.max_error > 10 * report.get("set1", "dls").max_error  # damping costs accuracy


def test_summary_has_the_gain_bound_and_the_vocabulary(report):
    data = json.loads(json.dumps(paper.summary(report)))
    bound = data["gain_bound"]
    assert bound["plain"]["min"] == pytest.approx(report.gain_bound.plain.min())
    assert [r["multiplier"] for r in bound["adjusted"]["runs"]] == [0.9, 1.1]
    assert data["joint_vocabulary"]["q2_waist"] == "shoulder joint q2"
    assert "read as its peak" in " ".join(c["claim"] for c in data["claims"])
    assert "mean" in data["claims"][3]["measure"]


def test_the_sweep_says_worse_when_adjusting_makes_it_worse(report):
    import dataclasses

    worse = dataclasses.replace(report, sweep=(paper.SweepPoint(0.03, 100.0, 0.01, 0.02),
                                               paper.SweepPoint(0.2, 100.0, 0.02, 0.01)))
    text = paper.describe(worse)
    assert "Worse with adjusting (ratio below 1) at 3 cm with k = 100 (0.50x)" in text
    assert "no help" not in text.lower()


def test_context_figure_shows_a_curve_equal_to_another_dashed_and_named(report):
    pytest.importorskip("matplotlib")
    from kinverse.plotting.paper import figure_context

    figure = figure_context(report)
    axis = figure.axes[0]  # set 1
    labels = {line.get_label(): line for line in axis.get_lines()}
    # Undamped DLS equals the pseudo-inverse on these lines: it is drawn on top, dashed, and says so.
    np.testing.assert_allclose(report.get("set1", "dls").result.error_norm,
                               report.get("set1", "pinv").result.error_norm, rtol=1e-6, atol=1e-12)
    assert labels["dls (= pinv)"].get_linestyle() != labels["pinv"].get_linestyle()
    assert "plain" in labels and "adjusted" in labels  # distinct curves keep their own names
