"""MJCF models read through MuJoCo (placeholder)."""

from __future__ import annotations

import os

from kinverse.exceptions import ModelError
from kinverse.model.description import Description

__all__ = ["read_mjcf"]


def read_mjcf(mjcf: str | os.PathLike[str]) -> Description:
    raise ModelError("MJCF is not supported yet")
