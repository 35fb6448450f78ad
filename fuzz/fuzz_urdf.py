"""Coverage-guided fuzzing of :meth:`kinverse.Robot.from_urdf` with atheris (libFuzzer).

The only exceptions allowed out of ``Robot.from_urdf`` are kinverse's own
(:class:`kinverse.KinverseError`); anything else, a crash, a timeout (``-timeout``) or
running out of memory (``-rss_limit_mb``) is a finding, written by libFuzzer to
``crash-*`` / ``timeout-*`` / ``oom-*`` files in the working directory.

Run (see fuzz/README.md)::

    PYTHONPATH=. /tmp/venv/bin/python fuzz/fuzz_urdf.py fuzz/corpus/urdf -dict=fuzz/urdf.dict \\
        -max_total_time=300 -timeout=5 -rss_limit_mb=2048

Each input is tried twice: as bytes and, when it decodes, as the text of a URDF
(``Robot.from_urdf`` takes both, and they take different paths before the XML parser). A
leading byte picks ``base_link`` / ``tip_link`` values so that those paths are fuzzed too.
"""

from __future__ import annotations

import inspect
import sys

import atheris

# XML layers: instrumented on import. kinverse: its numba kernels cannot be compiled from
# instrumented bytecode, so kinverse is imported plainly and the pure-Python functions of
# the modules a URDF goes through are instrumented in place afterwards.
with atheris.instrument_imports(include=["defusedxml", "xml.etree"]):
    import xml.etree.ElementTree  # noqa: F401

    import defusedxml.ElementTree  # noqa: F401

from _urdf_input import run_input

import kinverse.model.robot
import kinverse.model.urdf
import kinverse.transforms


def _instrument_module(module) -> int:
    count = 0
    for obj in list(vars(module).values()):
        members = vars(obj).values() if inspect.isclass(obj) and obj.__module__ == module.__name__ else [obj]
        for member in members:
            member = getattr(member, "__func__", member)  # classmethods
            if inspect.isfunction(member) and member.__module__ == module.__name__:
                atheris.instrument_func(member)
                count += 1
    return count


for _module in (kinverse.model.urdf, kinverse.model.robot, kinverse.transforms):
    _instrument_module(_module)

def test_one_input(data: bytes) -> None:
    run_input(data)


def main() -> None:
    atheris.Setup(sys.argv, test_one_input)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
