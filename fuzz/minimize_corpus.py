"""Keep a small subset of a fuzzing corpus with the same line-to-line coverage.

libFuzzer's ``-merge=1`` does not see atheris's Python coverage counters (they are
created as code first runs), so the corpus is minimized here instead: each input is
replayed under ``sys.settrace``, its arcs (file, previous line, line) in kinverse and
the XML layers are collected, and a greedy set cover keeps the smallest inputs that
together reach every arc.

Run::

    PYTHONPATH=. /tmp/venv/bin/python fuzz/minimize_corpus.py OUT_DIR IN_DIR [IN_DIR ...]
"""

from __future__ import annotations

import pathlib
import shutil
import sys

from _urdf_input import run_input

_WATCHED = ("kinverse", "defusedxml", "xml/etree")


def _arcs(data: bytes) -> frozenset[tuple[str, int, int]]:
    seen: set[tuple[str, int, int]] = set()
    last: dict[int, int] = {}

    def tracer(frame, event, arg):
        name = frame.f_code.co_filename
        if not any(w in name for w in _WATCHED):
            return None
        if event == "line":
            key = id(frame)
            seen.add((name, last.get(key, 0), frame.f_lineno))
            last[key] = frame.f_lineno
        return tracer

    sys.settrace(tracer)
    try:
        run_input(data)
    finally:
        sys.settrace(None)
    return frozenset(seen)


def main(out_dir: str, *in_dirs: str) -> None:
    files = sorted({p for d in in_dirs for p in pathlib.Path(d).iterdir() if p.is_file()},
                   key=lambda p: (p.stat().st_size, p.name))
    coverage = {p: _arcs(p.read_bytes()) for p in files}
    universe = frozenset().union(*coverage.values())
    kept, covered = [], set()
    # Seeds (the real robot files) always stay; then the smallest input adding the most.
    for p in files:
        if p.name.startswith("seed-"):
            kept.append(p)
            covered |= coverage[p]
    while covered != universe:
        best = max((p for p in files if p not in kept), key=lambda p: (len(coverage[p] - covered), -p.stat().st_size))
        kept.append(best)
        covered |= coverage[best]
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for p in kept:
        if p.parent.resolve() != out.resolve():
            shutil.copy(p, out / p.name)
    total = sum(p.stat().st_size for p in kept)
    print(f"{len(files)} inputs, {len(universe)} arcs; kept {len(kept)} inputs ({total} bytes)")


if __name__ == "__main__":
    main(*sys.argv[1:])
