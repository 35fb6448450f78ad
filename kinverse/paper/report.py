"""What a run of the experiments reports: the table, the summary (``--json``), the text, the files."""

from __future__ import annotations

import csv
import json
import os
import pathlib
from dataclasses import asdict
from typing import Any

from kinverse._outputs import OutputSet
from kinverse.exceptions import require
from kinverse.paper.design import gain_bound_summary
from kinverse.paper.runs import RAIL_SET, Report, Run
from kinverse.paper.settings import JOINT_VOCABULARY, OUTPUTS, Settings
from kinverse.plotting.paper import figure_context, figure_gain_bound, figure_pair, figure_sweep

__all__ = ["describe", "output_names", "summary", "write_outputs"]


_TABLE_HEADER = ["set", "scheme", "max_error_m", "rms_error_m", "peak_time_s", "peak_qdot",
                 "max_error_ratio_plain_over_this", "limits_clamped"]


def _clamped(r: Run) -> str:
    """Joints the loop clamped at a position limit, with the first time it happened."""
    names = r.result.robot.joint_names
    first: dict[int, float] = {}
    for event in r.result.events:
        if event.kind == "clamped" and event.joint not in first:
            first[event.joint] = float(r.result.t[event.step])
    return " ".join(f"{names[j]}@{t:.2f}s" for j, t in sorted(first.items()))


def _table_rows(report: Report) -> list[list[Any]]:
    rows = []
    for r in report.runs:
        plain = report.get(r.set, "plain").max_error
        rows.append([r.set, r.scheme, f"{r.max_error:.6g}", f"{r.rms_error:.6g}", f"{r.peak_time:.4f}",
                     " ".join(f"{v:.4g}" for v in r.peak_rates), f"{plain / r.max_error:.3f}", _clamped(r)])
    return rows


def summary(report: Report) -> dict[str, Any]:
    """The machine-readable summary (what ``--json`` prints)."""
    return {
        "settings": asdict(report.settings),
        "assumed_dexter_dimensions": dict(report.assumed),
        "gain_rule": report.gain_rule,
        "runs": [{"set": r.set, "scheme": r.scheme, "controller": r.controller, "max_error_m": r.max_error,
                  "rms_error_m": r.rms_error, "peak_time_s": r.peak_time, "peak_qdot": r.peak_rates.tolist(),
                  "waist_rise_time_s": r.waist_rise_time, "closest_time_s": r.closest_time,
                  "status": r.result.status, "joints": list(r.result.robot.joint_names)} for r in report.runs],
        "sweep": [{"distance_m": p.distance, "gain": p.gain, "plain_max_error_m": p.plain,
                   "adjusted_max_error_m": p.adjusted, "ratio": p.ratio} for p in report.sweep],
        "claims": list(report.claims),
        "joint_vocabulary": {model: paper for model, paper in JOINT_VOCABULARY},
        "gain_bound": None if report.gain_bound is None else gain_bound_summary(report.gain_bound),
    }


def describe(report: Report) -> str:
    """The printed explanation: what ran, the assumptions, the table, the claims, the sweep."""
    s = report.settings
    lines = [
        "kinverse paper: Chiacchio and Siciliano, Section 3 (DEXTER), Figs. 3.2 and 3.3",
        "Robot: DEXTER-like arm, sliding joint q1 (rail along x) + PUMA-like q2, q3, q4. Joint names, the "
        "paper's against the model's: " + "; ".join(f"{paper} = {model}" for model, paper in JOINT_VOCABULARY)
        + " (the paper's shoulder joint q2 turns about the vertical axis a PUMA manual calls the waist).",
        "ASSUMED dimensions (the paper gives none): " + "; ".join(f"{k} = {v}" for k, v in report.assumed),
        f"Set 1: q1 blocked at 0; line x = {-s.half_length:g} -> {s.half_length:g} m at y = {s.distance:g} m, "
        f"z = {s.height:g} m ({s.distance * 100:g} cm from the q2 axis), {s.speed:g} m/s.",
        f"Set 2: q1 free; line (-0.3, 0.3, {s.height:g}) -> (0.3, -0.3, {s.height:g}) m, crossing the q1-q2 plane; "
        f"run twice: with the assumed rail travel +-0.5 m (set2, the rail reaches its stop near the end) and with "
        f"the rail travel stated as +-{s.rail_range:g} m ({RAIL_SET}, free of the stop).",
        f"Scheme: Jacobian transpose (Fig. 2.1), Euler, T = {s.dt:g} s; curve 1 without, curve 2 with the "
        f"gain adjustment k_i / max(||j_i||, eps) of Eq. (2.3).",
        f"Gains: {report.gain_rule}.",
        "",
        f"{'set':9s} {'scheme':11s} {'max err [mm]':>12s} {'rms [mm]':>9s} {'t peak [s]':>10s} "
        f"{'vs plain':>9s}  {'peak |qdot_i| [m/s, rad/s]':28s} clamped at a limit",
    ]
    for row in _table_rows(report):
        lines.append(f"{row[0]:9s} {row[1]:11s} {float(row[2]) * 1e3:12.3f} {float(row[3]) * 1e3:9.3f} "
                     f"{float(row[4]):10.3f} {float(row[6]):8.2f}x  {row[5]:28s} {row[7] or '-'}")
    lines.append("")
    lines.append("The paper's claims:")
    for c in report.claims:
        lines.append(f"  [{'holds' if c['holds'] else 'FAILS'}] {c['claim']}: {c['measure']}")
    if report.sweep:
        lines.append("")
        lines.append("Beyond the paper: peak error without / with gain adjusting, by line distance and gain")
        distances = sorted({p.distance for p in report.sweep})
        gains = sorted({p.gain for p in report.sweep})
        lines.append("  k [1/s] " + " ".join(f"{d * 100:6.1f}cm" for d in distances))
        for g in gains:
            ratios = {p.distance: p.ratio for p in report.sweep if p.gain == g}
            lines.append(f"  {g:7g} " + " ".join(f"{ratios[d]:8.2f}" for d in distances))
        best = max(report.sweep, key=lambda p: p.ratio)
        lines.append(f"  Largest gain from adjusting: {best.ratio:.2f}x at {best.distance * 100:g} cm, k = {best.gain:g}.")
        helps = sorted({p.distance for p in report.sweep if p.ratio >= 2.0})
        if helps:
            lines.append(f"  At least 2x for some gain at distances {', '.join(f'{d * 100:g}' for d in helps)} cm.")
        worse = sorted((p for p in report.sweep if p.ratio < 1.0), key=lambda p: p.ratio)
        if worse:
            lines.append("  Worse with adjusting (ratio below 1) at " + ", ".join(
                f"{p.distance * 100:g} cm with k = {p.gain:g} ({p.ratio:.2f}x)" for p in worse) + ".")
        lost = sorted({p.distance for p in report.sweep if p.ratio < 1.1 and min(p.plain, p.adjusted) > p.distance})
        if lost:
            lines.append(f"  Where the ratio is below 1.1 and both peak errors exceed the line's distance from the "
                         f"axis ({', '.join(f'{d * 100:g}' for d in lost)} cm for some gains) both schemes lose the "
                         "line: the waist would have to turn half a revolution while the tool passes the axis. "
                         "Inside eps of the axis the adjusted gain saturates at k_i / eps, and which scheme is "
                         "thrown farther off then depends on the gain: the ratio there measures two failures, "
                         "and a ratio below 1 means the adjustment made it worse.")
        far = max(report.sweep, key=lambda p: (p.distance, -p.ratio))
        lines.append(f"  Far from the axis ({far.distance * 100:g} cm) the ratio falls to {far.ratio:.2f}: the column "
                     "norms change little along the line, so the normalization changes little.")
    if report.gain_bound is not None:
        design = gain_bound_summary(report.gain_bound)
        lines.append("")
        lines.append(f"The gain bound as a design tool (set 1 line, T = {s.dt:g} s): largest stable base gain k* along "
                     "the line")
        for scheme in ("plain", "adjusted"):
            b = design[scheme]
            runs = "; ".join(f"{r['multiplier']:g}x min = {r['gain']:.0f} 1/s: "
                             + ("diverged" if r["diverged"] else f"max error {r['max_error_m'] * 1e3:.3g} mm")
                             + (" (oscillates where the bound is violated)" if r["multiplier"] > 1 else "")
                             for r in b["runs"])
            lines.append(f"  {scheme:9s} k* from {b['min']:.0f} to {b['max']:.0f} 1/s (max/min {b['max_over_min']:.2f}, "
                         f"smallest at x = {b['at_x_m']:.2f} m); {runs}")
    return "\n".join(lines)



def output_names(settings: Settings) -> list[str]:
    """The files a run with these settings writes (``manifest.json`` aside)."""
    return [n for n in OUTPUTS if (settings.sweep or not n.startswith("sweep"))
            and (settings.context or not n.startswith("context"))
            and (settings.gain_bound or not n.startswith("gain_bound"))]


def write_outputs(report: Report, folder: str | os.PathLike[str] = "kinverse-paper", force: bool = False,
                  outputs: OutputSet | None = None) -> list[str]:
    """Write figures (PNG and SVG), the table and sweep (CSV) and the summary (JSON), as one set.

    Every file goes to a staging folder first and all are renamed into place together, with
    ``manifest.json`` last (:class:`kinverse._outputs.OutputSet`): an interrupted or failed
    write leaves the folder's earlier run as it was.

    Args:
        report: What :func:`kinverse.paper.run` returned.
        folder: Output folder.
        force: Replace the files of an earlier run.
        outputs: An :class:`OutputSet` already checked (the CLI checks before running);
            ``folder`` and ``force`` are then not used.

    Returns:
        The paths written, ``manifest.json`` last.

    Raises:
        InputError: if the folder cannot be written, or files exist and ``force`` is false.
        OSError: if a file cannot be written (a full disk), naming it.
    """
    require("matplotlib.figure", "plot")
    names = output_names(report.settings)
    outputs = OutputSet(folder, names, force) if outputs is None else outputs
    with outputs:
        def save(fig: Any, stem: str) -> None:
            for ext in ("png", "svg"):
                def fill(tmp: str, e: str = ext) -> None:
                    fig.savefig(tmp, format=e, dpi=120)
                outputs.write(f"{stem}.{ext}", fill)

        save(figure_pair(report, "set1", 0, "shoulder joint velocity qdot2 (q2_waist) [rad/s]", "Fig. 3.2"), "fig3_2")
        save(figure_pair(report, "set2", 0, "sliding joint velocity qdot1 (q1_rail) [m/s]", "Fig. 3.3"), "fig3_3")
        save(figure_pair(report, RAIL_SET, 0, "sliding joint velocity qdot1 (q1_rail) [m/s]",
                         f"Fig. 3.3, rail +-{report.settings.rail_range:g} m,"), "fig3_3_rail")
        if "gain_bound.png" in names and report.gain_bound is not None:
            save(figure_gain_bound(report), "gain_bound")
        if "sweep.png" in names:
            save(figure_sweep(report), "sweep")
        if "context.png" in names:
            save(figure_context(report), "context")

        def write_csv(name: str, header: list[str], rows: list[list[Any]]) -> None:
            def fill(tmp: str) -> None:
                with open(tmp, "w", newline="") as handle:
                    writer = csv.writer(handle)
                    writer.writerow(header)
                    writer.writerows(rows)
            outputs.write(name, fill)

        write_csv("table.csv", _TABLE_HEADER, _table_rows(report))
        if "sweep.csv" in names:
            write_csv("sweep.csv", ["distance_m", "gain", "plain_max_error_m", "adjusted_max_error_m", "ratio"],
                      [[p.distance, p.gain, p.plain, p.adjusted, p.ratio] for p in report.sweep])
        data = json.dumps(summary(report), indent=2)
        outputs.write("summary.json", lambda tmp: pathlib.Path(tmp).write_text(data))
    return [str(outputs.folder / name) for name in outputs.names]
