"""Belief representations and the agent-state summary.

- :class:`GridBelief`: a log-space histogram over a factored grid (two-axis
  grids through the compiled kernels of :mod:`activetouch.beliefs.kernels`,
  NumPy's results bit for bit).
- :class:`AgentState`: the ``<x_MAP, P(x_MAP)>`` summary policies see.
- :class:`StateSpace` of :class:`DiscreteVariable` and :class:`ContinuousVariable`.
- :class:`ParticleBelief`: weighted particles over a mixed discrete/continuous state.
- :class:`GaussianBelief`: a Gaussian per discrete hypothesis (Kalman filters).
"""

from activetouch.beliefs.agent_state import AgentState
from activetouch.beliefs.gaussian import GaussianBelief
from activetouch.beliefs.grid import GridAxis, GridBelief
from activetouch.beliefs.particle import ParticleBelief
from activetouch.beliefs.state_space import ContinuousVariable, DiscreteVariable, StateSpace

__all__ = ["AgentState", "GridAxis", "GridBelief"]
__all__ += [
    "ContinuousVariable",
    "DiscreteVariable",
    "GaussianBelief",
    "ParticleBelief",
    "StateSpace",
]
