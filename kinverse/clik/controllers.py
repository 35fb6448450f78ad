"""The control laws under their historical module name (see :mod:`kinverse.clik.laws`)."""

from kinverse.clik.laws.base import Law
from kinverse.clik.laws.damped import DampedLeastSquares
from kinverse.clik.laws.null_space import JointLimitAvoidance, ManipulabilityGradient, jacobian_derivative
from kinverse.clik.laws.pseudo_inverse import PseudoInverse
from kinverse.clik.laws.transpose import JacobianTranspose

#: The protocol every law implements (the old name of :class:`kinverse.clik.laws.Law`).
Controller = Law

__all__ = [
    "Controller",
    "DampedLeastSquares",
    "JacobianTranspose",
    "JointLimitAvoidance",
    "Law",
    "ManipulabilityGradient",
    "PseudoInverse",
    "jacobian_derivative",
]
