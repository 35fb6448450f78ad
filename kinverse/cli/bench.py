"""``kinverse bench``: run a benchmark script from a source checkout."""

from __future__ import annotations

import argparse
import os
import pathlib
import subprocess
import sys
from typing import Any

from kinverse.cli._common import add_command, print_json
from kinverse.exceptions import InputError

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Add ``kinverse bench`` to the CLI's subcommands."""
    p = add_command(sub, "bench", "run a benchmark script from a source checkout (exit 1 when it fails)",
                    "examples:\n  kinverse bench --list\n  kinverse bench ik\n  kinverse bench kinematics", run)
    p.add_argument("name", nargs="?", default="ik", help="benchmark name, bench_NAME.py (default ik)")
    p.add_argument("script_args", nargs=argparse.REMAINDER, help="arguments passed to the script")
    p.add_argument("--list", action="store_true", help="list the benchmarks")


def _source_root() -> pathlib.Path | None:
    """The source checkout kinverse runs from, if any (benchmarks are not in the wheel)."""
    root = pathlib.Path(__file__).resolve().parents[2]
    if (root / "pyproject.toml").is_file() and (root / "benchmarks").is_dir():
        return root
    return None


def run(args: argparse.Namespace) -> int:
    """List or run a benchmark; 0 when it ran, 1 when it failed."""
    root = _source_root()
    if root is None:
        raise InputError("the benchmarks are not installed with kinverse (they are not in the wheel); "
                         "clone the source, 'pip install -e .[bench]' there and run 'kinverse bench'")
    scripts = {p.stem[len("bench_"):]: p for p in sorted((root / "benchmarks").glob("bench_*.py"))}
    if args.list:
        if args.json:
            print_json({name: str(path) for name, path in scripts.items()})
        else:
            for name, path in scripts.items():
                print(f"{name:14s} {path}")
        return 0
    if args.name not in scripts:
        raise InputError(f"unknown benchmark {args.name!r}; available: {sorted(scripts)}")
    script = scripts[args.name]
    command = [sys.executable, str(script), *args.script_args]
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(root)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    if args.json:
        captured = subprocess.run(command, cwd=root, env=env, capture_output=True, text=True, check=False)
        print_json({"benchmark": args.name, "command": command, "returncode": captured.returncode,
                    "stdout": captured.stdout, "stderr": captured.stderr,
                    "results": str(root / "benchmarks" / "results")})
        return 0 if captured.returncode == 0 else 1
    print(f"running {' '.join(command)} in {root}", file=sys.stderr)
    done = subprocess.run(command, cwd=root, env=env, check=False)
    return 0 if done.returncode == 0 else 1
