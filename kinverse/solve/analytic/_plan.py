"""The packed description of a robot the closed-form kernels read, and their constants.

Private (see ``_kernels``). ``plan`` is one float array whose slots are the ``PL_*``
indices: one array argument instead of a dozen (each costs numba's dispatcher about 0.1 us).
"""

from __future__ import annotations

import math

import numpy as np

OPTIONS = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}
INLINE = {"inline": "always", **OPTIONS}

# ---------------------------------------------------------------------- plan layout
PL_KIND = 0  # KIND_*
PL_CASE = 1  # spherical wrist: CASE_* (how axes 1 and 2 lie)
PL_SCALE = 2  # a length of the arm [m]: the unit of distance tolerances
PL_A = 3  # distance between axes 1 and 2 [m]
PL_W1Y = 4  # axis 1 in the frame (x, y, w2) at axis 2: (0, w1y, w1z)
PL_W1Z = 5
PL_W = 6  # (6, 3) unit axes at q = 0
PL_P = 24  # (6, 3) a point on each axis at q = 0 [m]
PL_M = 42  # (4, 4) tool pose at q = 0, row-major
PL_PRISMATIC = 58  # (6,) 1.0 for a prismatic joint
PL_LOWER = 64  # (6,) limits [rad] or [m], +-inf when unlimited
PL_UPPER = 70
PL_C = 76  # (3,) wrist centre / where axes 5 and 6 meet, world frame at q = 0
PL_CM = 79  # (3,) the same point in the tool frame M
PL_O2 = 82  # (3,) foot of the common normal of axes 1, 2 on axis 2
PL_A1 = 85  # (3,) its foot on axis 1
PL_X = 88  # (3,) spherical: the frame x at axis 2; parallel: a unit vector normal to axes 2-4
PL_Y = 91  # (3,) spherical: w2 x X
PL_E4 = 94  # (3,) a unit vector normal to axis 4
PL_E6 = 97  # (3,) a unit vector normal to axis 6
PL_W6M = 100  # (3,) axis 6 in the tool frame M
PL_E6M = 103  # (3,) E6 in the tool frame M
PL_WM = 106  # (3,) axis 2 in the tool frame M
PL_REVERSED = 109  # 1.0: the lines are the chain's reversed (tool to base); the kernel solves T^-1
PLAN_SIZE = 110

KIND_SPHERICAL = 0.0
KIND_PARALLEL = 1.0
CASE_INTERSECTING = 0.0
CASE_PARALLEL = 1.0
CASE_GENERAL = 2.0

MODE_CLASSES = 0  # every class, revolute joints in (-pi, pi]
MODE_LIMITED = 1  # every class with a representative within the limits: the one nearest qref
MODE_NEAREST = 2  # the class and representative within the limits nearest qref, in row 0

#: Most classes a target can have (2 x 2 x 2).
MAX_CLASSES = 8
MAX_CANDIDATES = 16

# meta columns and codes
M_COUNT = 0
M_FLAGS = 1
M_STATUS = 2
STATUS_OK = 0
STATUS_UNREACHABLE = 1
STATUS_JOINT_LIMITS = 2
STATUS_BAD_TARGET = 3
STATUS_BAD_REFERENCE = 4  # MODE_NEAREST: the reference is not finite or not within the limits
STATUS_BAD_SHAPE = 5  # nearest_into: a target that is not (4, 4), a reference that is not (6,)

#: Degenerate-flag bits: which joint's value is free (infinitely many solutions).
FLAG_SHOULDER = 1  # joint 1: the wrist point lies on axis 1
FLAG_ELBOW = 2  # joint 2: the point it must move lies on axis 2
FLAG_WRIST = 4  # joint 4 (spherical) or 6 (parallel): two wrist axes aligned

# A quantity below DEGENERATE (relative: times the scale for lengths) counts as zero when
# deciding that a subproblem has every angle as a solution.
DEGENERATE = 1e-9
# Candidates whose pose error is above this (times the scale, or [rad]) are polished.
POLISH_POSITION = 1e-12
POLISH_ORIENTATION = 1e-12
# And kept when it ends below this.
ACCEPT_POSITION = 1e-9
ACCEPT_ORIENTATION = 1e-9
POLISH_STEPS = 4
# Two candidates closer than this [rad or m] in every joint are one class.
CLASS_TOLERANCE = 1e-7
# A class within this [rad or m] outside a limit is moved onto it.
LIMIT_TOLERANCE = 1e-9
ROTATION_TOLERANCE = 1e-6
TWO_PI = 2.0 * math.pi

# The candidates' mode flags (``nearest``), as numpy booleans: numba types a Python True or
# False passed to a compiled function as a literal and compiles the callee once per value,
# which doubled the largest kernels' compile time (about a minute each); these are one type.
NEAREST = np.bool_(True)
EVERY = np.bool_(False)
# The same for ``check``'s ``polish`` and ``fk``'s ``with_jacobian``.
YES = np.bool_(True)
NO = np.bool_(False)


def new_plan() -> np.ndarray:
    """A zeroed plan array (see the ``PL_*`` slots)."""
    return np.zeros(PLAN_SIZE)
