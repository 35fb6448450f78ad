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


def _kinverse() -> str:
    import kinverse

    here = os.path.dirname(os.path.abspath(__file__))
    try:
        commit = subprocess.run(["git", "-C", here, "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, check=False).stdout.strip()
        dirty = subprocess.run(["git", "-C", here, "status", "--porcelain", "--", "../kinverse"],
                               capture_output=True, text=True, check=False).stdout.strip()
    except OSError:
        commit, dirty = "", ""
    where = f" (commit {commit}{', with uncommitted changes' if dirty else ''})" if commit else ""
    return f"kinverse {kinverse.__version__}{where}"


def machine_lines(peers: list[str] = ()) -> list[str]:  # type: ignore[assignment]
    """Lines naming the date, CPU, core count, Python and package versions."""
    versions = ", ".join([_kinverse()] + [f"{p} {_version(p)}" for p in ("numpy", "numba", *peers)])
    env = {k: os.environ[k] for k in ("OPENBLAS_CORETYPE", "NUMBA_NUM_THREADS") if k in os.environ}
    load = ", ".join(f"{v:.2f}" for v in os.getloadavg()) if hasattr(os, "getloadavg") else "unknown"
    return [
        f"Run: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC on {_cpu_model()}, "
        f"{os.cpu_count()} cores, {platform.system()} {platform.machine()}, Python {platform.python_version()}.",
        f"Versions: {versions}." + (f" Environment: {env}." if env else ""),
        f"Load average at start (1, 5, 15 min): {load} (a shared machine: compare ratios, not absolute times).",
        "",
    ]
