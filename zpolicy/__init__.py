"""zpolicy: rational z-transform policies, imitation by teacher forcing, regularised eNAC.

The library behind the paper "Enhancing the Episodic Natural Actor-Critic
Algorithm by a Regularisation Term to Stabilize Learning of Control Structures".
It knows nothing about DVC or Hydra.
"""

from . import estimators, exploration, streams
from .controllers import SumController
from .imitation import ImitationResult, UnstableImitationWarning, fit_zpolicy
from .policy import BatchedFilter, ZPolicy, ba_to_theta, theta_to_ba

__all__ = [
    "ZPolicy",
    "BatchedFilter",
    "SumController",
    "fit_zpolicy",
    "ImitationResult",
    "UnstableImitationWarning",
    "theta_to_ba",
    "ba_to_theta",
    "estimators",
    "exploration",
    "streams",
]
__version__ = "0.1.0"
