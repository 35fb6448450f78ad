"""The kinematic model: joints, serial chains from DH tables, URDF and MJCF, compiled FK and Jacobians.

Everything above this package reads a robot through :class:`Robot`; nothing here imports
from the algorithms that use it. Imports inside the package flow one way:
``tree -> robot -> urdf, mjcf -> description -> joints``, ``robot -> dh, compiled -> joints``.
"""

from kinverse.model.dh import DHRow
from kinverse.model.joints import MAX_OFFSET, Joint, Mimic
from kinverse.model.robot import Robot
from kinverse.model.tree import Model

__all__ = ["MAX_OFFSET", "DHRow", "Joint", "Mimic", "Model", "Robot"]
