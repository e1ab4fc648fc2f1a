"""Direct policy search: black-box optimisers, benchmarks and the learning loop.

Nothing here knows about touch: an objective is any ``f(theta, rng) -> float``
(dissertation sections 3.5-3.7 and appendix A).

- :class:`Optimiser` (ask/tell, maximising) and :class:`Bounds`; logistic
  squashing (:func:`squash`, section 3.7.8) for the unconstrained methods.
- Stochastic optimisers: :class:`Reinforce`, :class:`SGES` (policy-search
  gradients, Table 3.3), :class:`XNES`, :class:`SNES` (Table 3.4),
  :class:`CrossEntropy` (Table 3.5), :class:`XGES2`, :class:`SGES2` (Table 3.6)
  and :class:`CMAES` (pycma).
- :class:`BayesOpt`: Bayesian optimisation on BoTorch (Table 3.7), with an
  SE, Matern-5/2 or neural-network covariance (:class:`NeuralNetworkKernel`).
- :func:`optimise`: the learning loop, parallel and resumable from a :class:`TrialLog`.
- :func:`benchmark`: the test functions of appendix A.1; :class:`Noisy` adds noise.
- :func:`make_optimiser`: optimisers by name (:data:`OPTIMISERS`).

``BayesOpt``, ``NeuralNetworkKernel`` (torch) and ``CMAES`` (pycma) are
imported on first use.
"""

from typing import Any

from activetouch.search.benchmarks import BENCHMARKS, Benchmark, Noisy, benchmark
from activetouch.search.bounds import Bounds
from activetouch.search.cross_entropy import CrossEntropy
from activetouch.search.fitness import baseline_utilities, rank_utilities
from activetouch.search.loop import Objective, SearchResult, episode_rng, optimise
from activetouch.search.optimiser import Optimiser
from activetouch.search.registry import (
    OPTIMISERS,
    make_optimiser,
    optimiser_names,
    register_optimiser,
)
from activetouch.search.reinforce import Reinforce
from activetouch.search.sges import SGES
from activetouch.search.sges2 import SGES2
from activetouch.search.snes import SNES
from activetouch.search.squashing import SquashedOptimiser, squash, unsquash
from activetouch.search.trial_log import TrialLog, TrialLogError, TrialLogWarning
from activetouch.search.xges2 import XGES2
from activetouch.search.xnes import XNES

_LAZY = {
    "BayesOpt": "activetouch.search.bayesopt",
    "CMAES": "activetouch.search.cmaes",
    "NeuralNetworkKernel": "activetouch.search.neural_network_kernel",
}

__all__ = [
    "BENCHMARKS",
    "CMAES",
    "OPTIMISERS",
    "SGES",
    "SGES2",
    "SNES",
    "XGES2",
    "XNES",
    "BayesOpt",
    "Benchmark",
    "Bounds",
    "CrossEntropy",
    "NeuralNetworkKernel",
    "Noisy",
    "Objective",
    "Optimiser",
    "Reinforce",
    "SearchResult",
    "SquashedOptimiser",
    "TrialLog",
    "TrialLogError",
    "TrialLogWarning",
    "baseline_utilities",
    "benchmark",
    "episode_rng",
    "make_optimiser",
    "optimise",
    "optimiser_names",
    "rank_utilities",
    "register_optimiser",
    "squash",
    "unsquash",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'activetouch.search' has no attribute {name!r}")
