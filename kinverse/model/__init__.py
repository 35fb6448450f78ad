"""The kinematic model: joints, serial chains from DH tables and URDF, compiled FK and Jacobians.

Everything above this package reads a robot through :class:`Robot`; nothing here imports
from the algorithms that use it.
"""

from kinverse.model.robot import MAX_OFFSET, DHRow, Joint, Robot

__all__ = ["MAX_OFFSET", "DHRow", "Joint", "Robot"]
