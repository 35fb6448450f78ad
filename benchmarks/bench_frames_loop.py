"""Several frames in the loop: what the dict branch costs the serial calls, and what a multi-frame step costs.

Run from the repository root (needs example-robot-data for Baxter):

    python benchmarks/bench_frames_loop.py

1. The serial calls (``converge``, ``ClosedLoop.step`` on Panda) against the checks the
   multi-frame branch added at the top of ``track``/``converge`` (timed alone: the serial
   path is otherwise the same code; ``ClosedLoop.step``'s fast path has no added check).
2. A multi-frame step on Baxter's two hands and talos's two hands (``ClosedLoop(model, law).step``
   and ``track`` per sample) on the compiled task rows (``kinverse.clik.stacked``), next to the
   same loop on the Python rows (``FramesLoop(..., compiled=False)``: every task's ``linearize``,
   the path an axis task takes) and the compiled serial step on one hand's chain.

Writes ``benchmarks/results/frames_loop.md``.
"""

from __future__ import annotations

import importlib.metadata
import sys
import timeit
from pathlib import Path

import numpy as np
from _machine import machine_lines

import kinverse as kv
from kinverse import robots, trajectories
from kinverse.clik import frames_loop
from kinverse.model.robot import Robot

ROOT = Path(__file__).resolve().parent.parent


def _best_us(fn, number: int, repeat: int = 7) -> float:
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6


def main() -> None:
    rows: list[tuple[str, float]] = []
    panda = robots.load("panda")
    q = np.array([0.1, -0.3, 0.2, -1.8, 0.1, 1.6, 0.3])
    T = panda.fk(q + 0.01)
    law = kv.PseudoInverse(1.0)
    pose = kv.Task.pose()
    kv.converge(panda, T, q, law, task=pose)
    loop = kv.ClosedLoop(panda, law, pose, dt=1e-3)
    loop.step(q, T)
    rows.append(("serial converge, Panda pose, pseudo-inverse [us]",
                 _best_us(lambda: kv.converge(panda, T, q, law, task=pose), 300)))
    rows.append(("serial ClosedLoop.step, Panda pose [us]", _best_us(lambda: loop.step(q, T), 20000)))
    free = locked = None

    def checks() -> bool:
        return bool((type(panda) is not Robot and frames_loop.is_model(panda))
                    or (type(T) is not np.ndarray and frames_loop.per_frame(T)) or free is not None
                    or locked is not None)

    rows.append(("the added dispatch checks of converge, alone [us]", _best_us(checks, 200000)))
    rows.append(("an empty call, for reference [us]", _best_us(lambda: None, 200000)))

    dist = importlib.metadata.distribution("example-robot-data")
    files = {"baxter": ("baxter_description/urdf/baxter.urdf", ("left_gripper", "right_gripper")),
             "talos": ("talos_data/robots/talos_reduced.urdf", ("gripper_left_base_link", "gripper_right_base_link"))}
    for name, (tail, hands) in files.items():
        path = next(str(dist.locate_file(f)) for f in dist.files or () if str(f).endswith(tail))
        model = kv.Model.from_urdf(path)
        home = np.clip(np.array(model.home, dtype=float), model.lower, model.upper)
        Th = model.fk(home, list(hands))
        targets = {f: Th[i] for i, f in enumerate(hands)}
        ends = Th.copy()
        ends[:, :3, 3] += 0.05
        lines = {f: trajectories.line(Th[i], ends[i], 0.2, 0.001) for i, f in enumerate(hands)}
        for compiled in (True, False):
            rowsname = "compiled rows" if compiled else "Python rows"
            multi = frames_loop.FramesLoop(model, law, dt=1e-3, compiled=compiled)
            multi.step(home, targets)
            rows.append((f"multi-frame ClosedLoop.step, {name} two hands, pose, {rowsname} [us]",
                         _best_us(lambda m=multi, q=home, t=targets: m.step(q, t), 1000)))
            run = frames_loop.track(model, lines, home, kv.PseudoInverse(40.0), compiled=compiled)
            rows.append((f"multi-frame track, {name} two hands, per sample, {rowsname} [us]",
                         _best_us(lambda m=model, q=home, lines=lines, c=compiled: frames_loop.track(
                             m, lines, q, kv.PseudoInverse(40.0), compiled=c), 1, 3) / run.steps))
        chain = model.chain(hands[0])
        cols = [model.joint_names.index(j) for j in chain.joint_names]
        one = kv.ClosedLoop(chain, law, pose, dt=1e-3)
        one.step(home[cols], Th[0])
        rows.append((f"serial ClosedLoop.step, one {name} hand's chain, pose (compiled) [us]",
                     _best_us(lambda o=one, q=home[cols], T=Th[0]: o.step(q, T), 20000)))

    lines_md = ["# Several frames in the loop", "", *machine_lines(),
                f"Command: `python {' '.join(sys.argv)}`", "", "| what | time |", "|---|---|"]
    lines_md += [f"| {label} | {value:.3g} |" for label, value in rows]
    added = rows[2][1] - rows[3][1]
    lines_md += ["", f"The dispatch checks add about {added:.2g} us to a serial call, "
                 f"{100 * added / rows[0][1]:.2g} % of a Panda converge; ClosedLoop.step's fast path is unchanged.",
                 ""]
    text = "\n".join(lines_md)
    print(text)
    (ROOT / "benchmarks" / "results" / "frames_loop.md").write_text(text, encoding="utf-8")


if __name__ == "__main__":
    main()
