"""Control laws of the closed loop, one module per law, and the name -> law registry.

======================  ==================================================  ==========
law                     q̇                                                    source
======================  ==================================================  ==========
JacobianTranspose       K Jᵀ e                                               Fig. 2.1
  robust=True           k_i -> k_i / max(‖j_i(q)‖, eps)                     Eq. (2.3-2.4)
PseudoInverse           J†(ẋ̂ + K e) + (I - J†J) q̇0                          Eq. (1.3)
DampedLeastSquares      J*(ẋ̂ + K e),  J* = Jᵀ(J Jᵀ + λ² I)⁻¹                Nakamura and Hanafusa 1986
TwoStage                wrist centre with joints 1-3, orientation with 4-6   Section 2.1
======================  ==================================================  ==========

Registered names (``solve(method=...)``, ``kinverse track --controller``): ``"transpose"``,
``"transpose-robust"``, ``"pinv"``, ``"dls"``. Add a law with :func:`register`; see
:mod:`kinverse.clik.laws.base` for what a law owns.
"""

from kinverse.clik.laws import base, null_space
from kinverse.clik.laws.base import Compiled, Entry, Law, get, names, register, registry, unregister
from kinverse.clik.laws.damped import DampedLeastSquares
from kinverse.clik.laws.null_space import JointLimitAvoidance, ManipulabilityGradient
from kinverse.clik.laws.pseudo_inverse import PseudoInverse
from kinverse.clik.laws.transpose import JacobianTranspose
from kinverse.clik.laws.transpose import factory as _transpose_factory
from kinverse.clik.laws.transpose import offline as _transpose_offline
from kinverse.clik.laws.two_stage import TwoStage, wrist_centre

__all__ = [
    "Compiled",
    "DampedLeastSquares",
    "Entry",
    "JacobianTranspose",
    "JointLimitAvoidance",
    "Law",
    "ManipulabilityGradient",
    "PseudoInverse",
    "TwoStage",
    "base",
    "get",
    "names",
    "null_space",
    "register",
    "registry",
    "unregister",
    "wrist_centre",
]

# lambda^2 of solve(method="dls") [task units^2]: 1 cm^2 keeps steps bounded near
# singularities and barely slows the final Newton-like convergence.
_SOLVE_DAMPING = 1e-4

register("transpose", _transpose_factory(False), offline=_transpose_offline(False),  # type: ignore[arg-type]
         options=("threshold",), attempt_iterations=2000, description="Jacobian transpose, K J^T e (Fig. 2.1)")
register("transpose-robust", _transpose_factory(True), offline=_transpose_offline(True),  # type: ignore[arg-type]
         options=("threshold",), attempt_iterations=2000,
         description="Jacobian transpose with gains k_i / max(|j_i|, eps) (Eq. 2.3-2.4)")
register("pinv", lambda gain: PseudoInverse(gain), attempt_iterations=100,
         description="pseudo-inverse, J^+ (xdot + K e) (Eq. 1.3); T k = 1 is a Newton step")
register("dls", lambda gain, damping=None: DampedLeastSquares(gain, **({} if damping is None else {"damping": damping})),
         offline=lambda robot, task, q: DampedLeastSquares(1.0, damping=_SOLVE_DAMPING), options=("damping",),
         attempt_iterations=100, description="damped least squares, J^T (J J^T + lambda^2 I)^-1 (xdot + K e)")
