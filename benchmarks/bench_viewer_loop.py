"""The viewer's live loop on a whole robot: one step of its stacked multi-frame task, per law.

Run from the repository root (needs example-robot-data for Baxter and Talos):

    python benchmarks/bench_viewer_loop.py

The viewer steps every target frame at once at T = 1 ms in real time, so a step must cost
well under a millisecond on a shared machine. The viewer's step
(``kinverse.viewer.plant.FramesPlant.stepper``) is the library's multi-frame step on compiled
task rows (``kinverse.clik.stacked.StackedStep``) without the per-step checks. Side by side, in
one run: that step, ``kinverse.ClosedLoop(model, law).step`` with the same law, tasks and
targets given as a dict (the checked step: ``tests/test_viewer.py`` holds them equal step for
step), the same on the Python rows (``FramesLoop(..., compiled=False)``), and the compiled
serial step on Panda for scale. Best of 7 repeats.

Writes ``benchmarks/results/viewer_loop.md``.
"""

from __future__ import annotations

import sys
import sysconfig
import timeit
from pathlib import Path

import numpy as np
from _machine import machine_lines

import kinverse as kv
from kinverse.clik import laws
from kinverse.clik.frames_loop import FramesLoop
from kinverse.viewer.plant import ChainPlant, FramesPlant, LoopSettings, law_for
from kinverse.viewer.tree_frames import default_frames

ROOT = Path(__file__).resolve().parent.parent
SHARE = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
ROBOTS = {"baxter": "baxter_description/urdf/baxter.urdf", "talos": "talos_data/robots/talos_reduced.urdf"}


def _best_us(fn, number: int, repeat: int = 7) -> float:
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6


def main() -> None:
    lines = ["# The viewer's multi-frame step", "", f"Command: `python {' '.join(sys.argv)}`", "",
             *machine_lines(),
             "| robot | frames | law | viewer step [us] | ClosedLoop(model).step [us] | Python rows step [us] |",
             "|---|---|---|---|---|---|"]
    for name, rest in ROBOTS.items():
        path = SHARE / rest
        if not path.is_file():
            print(f"skipping {name}: example-robot-data is not installed")
            continue
        model = kv.Model.from_urdf(path)
        frames = default_frames(model)
        plant = FramesPlant(model, frames)
        targets = plant.poses(np.array(model.home, dtype=float)).copy()
        targets[:, :3, 3] += 0.02
        goal = dict(zip(frames, targets[:, :3, 3]))
        for law in laws.names():
            settings = LoopSettings(law=law)
            step = plant.stepper(settings)
            tasks = {f: kv.Task.position() for f in frames}
            loop = kv.ClosedLoop(model, law_for(settings), tasks, dt=settings.dt)
            python = FramesLoop(model, law_for(settings), tasks, dt=settings.dt, compiled=False)
            q = np.array(model.home, dtype=float)
            step(q, targets), loop.step(q, goal), python.step(q, goal)
            ours = _best_us(lambda s=step, q=q, t=targets: s(q, t), 500)
            theirs = _best_us(lambda lp=loop, q=q, g=goal: lp.step(q, g), 500)
            slow = _best_us(lambda lp=python, q=q, g=goal: lp.step(q, g), 500)
            lines.append(f"| {name} | {len(frames)} | {law} | {ours:.1f} | {theirs:.1f} | {slow:.1f} |")
            print(lines[-1], flush=True)
    panda = kv.robots.load("panda")
    chain = ChainPlant(panda)
    step = chain.stepper(LoopSettings())
    q = np.array(panda.home, dtype=float)
    target = chain.poses(q)
    step(q, target)
    lines += ["", f"For scale, the compiled serial step on Panda (transpose-robust): "
              f"{_best_us(lambda: step(q, target), 2000):.1f} us.", ""]
    out = ROOT / "benchmarks" / "results" / "viewer_loop.md"
    out.write_text("\n".join(lines) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
