"""The stable public path of the split-ZOH discretization (the contract of the project's design
notes): ``odyssey_sim.discretize.split_zoh(A, Bs, widths) -> (Phi, Gamma)``.

The implementation lives in :mod:`odyssey_sim.linear.discretize`; this module re-exports it so
code written against the contract keeps working.
"""

from odyssey_sim.linear.discretize import *  # noqa: F403
from odyssey_sim.linear.discretize import split_zoh

__all__ = ["split_zoh"]
