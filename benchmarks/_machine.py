"""The machine and versions a benchmark ran on, as Markdown lines for its report."""

from __future__ import annotations

import datetime
import importlib.metadata
import os
import platform
import subprocess


def _cpu_model() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
    except OSError:
        return platform.processor() or "unknown"
    for line in out.splitlines():
        if line.startswith("Model name:"):
            return line.split(":", 1)[1].strip()
    return platform.processor() or "unknown"


def _version(package: str) -> str:
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def machine_lines(peers: list[str] = ()) -> list[str]:  # type: ignore[assignment]
    """Lines naming the date, CPU, core count, Python and package versions."""
    packages = ["kinverse", "numpy", "numba", *peers]
    versions = ", ".join(f"{p} {_version(p)}" for p in packages)
    env = {k: os.environ[k] for k in ("OPENBLAS_CORETYPE", "NUMBA_NUM_THREADS") if k in os.environ}
    return [
        f"Run: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC on {_cpu_model()}, "
        f"{os.cpu_count()} cores, {platform.system()} {platform.machine()}, Python {platform.python_version()}.",
        f"Versions: {versions}." + (f" Environment: {env}." if env else ""),
        "",
    ]
