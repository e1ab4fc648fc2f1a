"""The particle filter of dissertation appendix B (Table B.1)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from activetouch.actions import Move
from activetouch.beliefs import AgentState, ParticleBelief, StateSpace
from activetouch.estimators.base import (
    MotionModel,
    ObservationModel,
    StateEstimator,
    check_generator,
    check_observation,
)
from activetouch.estimators.kld import KLDSampling
from activetouch.estimators.resampling import METHODS, filterpy_resample, resample

Prior = Callable[[int, np.random.Generator], Mapping[str, np.ndarray]]
"""Draws ``n`` initial states: ``prior(n, rng) -> {name: (n,) array}``."""


class ParticleFilter(StateEstimator):
    """Sequential importance resampling over a mixed discrete/continuous state.

    One step of Table B.1 is: resample the weighted particles (low-variance
    resampling, with a fraction respawned uniformly over the state space),
    move every resampled particle with the motion model, then weight every
    particle with the observation model, so that each step ends with
    *weighted* particles from which the agent state is read (appendix B.1:
    "so that each iteration finishes with a set of weighted particles").

    The :class:`StateEstimator` contract splits a step in two, and this
    filter splits Table B.1 the same way:

    - :meth:`predict` (a move was made) **resamples and moves**: it keeps a
      random ``(1 - respawn) n`` of ``n`` particles drawn by weight, moves
      them with the motion model, and adds ``respawn n`` fresh particles
      drawn uniformly over the state space; all get equal weights. The
      fresh particles are not moved: a uniform draw over the workspace is
      already a draw of where the sensor may be *now* (the "random
      particles" of augmented Monte Carlo localisation, Thrun et al. 2005).
    - :meth:`update` (a tap was observed) **weights**: it adds the
      observation model's log-likelihood of every particle to its log
      weight.

    So the first update after :meth:`reset` weights the prior particles with
    nothing to resample or move, as in Table B.1's first iteration, and two
    updates with no move between them combine both observations of one
    state. The episode runner calls them in exactly this order
    (``update``, then ``predict`` and ``update`` after every move).

    Parameters
    ----------
    space : StateSpace
        The state variables (ranges and discrete values), also the respawn
        distribution.
    observation_model : ObservationModel
        A continuous model (``n_states is None``) whose
        ``log_likelihood(observation, states)`` takes a mapping of ``(n,)``
        arrays, one per variable, and returns ``(n,)`` log-likelihoods.
    motion_model : MotionModel
        Its ``move(states, action, rng)`` moves the particles; periodic
        variables are wrapped into their range afterwards.
    n_particles : int
        Number of particles (500 in appendix B).
    respawn : float
        Fraction of particles respawned uniformly at every resampling, in
        ``[0, 1)`` (10% in appendix B; 0 gives a plain bootstrap filter).
    resampling : {"systematic", "stratified", "multinomial"}
        The ``filterpy.monte_carlo`` resampler (see
        :func:`~activetouch.estimators.resampling.resample`).
    prior : callable, optional
        ``prior(n, rng) -> states``, the initial particles; uniform over
        ``space`` by default.
    initial_particles : int, optional
        Number of prior particles weighted by the first tap (default
        ``n_particles``); the first :meth:`predict` resamples them down to
        ``n_particles``. When one tap pins the state down far more tightly
        than ``n_particles`` spread over the whole space can resolve (a
        sharp likelihood over angle x position), a larger first draw keeps
        the filter from locking onto the nearest of a few particles; the
        extra cost is one larger likelihood evaluation per episode.
    fixed_prior : int, optional
        A seed: the ``initial_particles`` prior particles are drawn once,
        from ``numpy.random.default_rng(fixed_prior)``, and every
        :meth:`reset` starts from that same set, whose per-state likelihood
        work the observation model does once
        (:meth:`~activetouch.estimators.ObservationModel.prepare`): every
        episode's first tap then costs, for the neural model, one
        ``(initial_particles, H)`` matrix-vector product instead of a full
        evaluation (0.5 ms instead of 40 ms for 20,000 particles, see
        docs/benchmarks.md). By default (``None``) each reset draws a new
        prior from its Generator, as Table B.1 does. With a fixed prior the
        episodes share one prior sample: a Monte Carlo error of the prior
        (a gap between particles) repeats in every episode instead of
        averaging out, which at 20,000 particles over the B.2 and B.3
        spaces is well below the resolution.
    kld : KLDSampling, optional
        Adapt the number of particles at every resampling to the belief's
        spread (Fox's KLD-sampling): ``n_particles`` becomes the most kept,
        and a belief gathered into a few cells keeps as few as ``kld.n_min``
        (plus the ``respawn`` fraction of the total). By default the count
        is fixed at ``n_particles``, as in appendix B.
    reference : bool
        Resample with filterpy's own resampler
        (:func:`~activetouch.estimators.resampling.filterpy_resample`, a
        Python loop over particles) instead of its vectorised equivalent:
        the same indices, for speed comparisons (``benchmarks/particle.py``).

    Examples
    --------
    >>> from activetouch.beliefs import ContinuousVariable
    >>> from activetouch.estimators import FunctionGaussianLikelihood, Translation
    >>> space = StateSpace([ContinuousVariable("position", -10, 10, resolution=0.5)])
    >>> model = FunctionGaussianLikelihood(lambda s: s["position"][:, None], variance=1.0)
    >>> f = ParticleFilter(space, model, Translation("position", noise_scale=0.1), 5000)
    >>> f.reset(np.random.default_rng(0))
    >>> f.update([2.0])
    >>> f.predict(Move({"position": 1.0}))
    >>> f.update([3.1])

    The exact posterior mean is ``3 + 0.1 * 1.01 / 2.01 = 3.05`` mm (a Kalman
    filter's, neglecting the 10% respawned particles):

    >>> round(f.belief.mean()["position"], 1), f.summary().step
    (3.0, 2)
    """

    def __init__(
        self,
        space: StateSpace,
        observation_model: ObservationModel,
        motion_model: MotionModel,
        n_particles: int = 500,
        respawn: float = 0.1,
        resampling: str = "systematic",
        prior: Prior | None = None,
        initial_particles: int | None = None,
        fixed_prior: int | None = None,
        kld: KLDSampling | None = None,
        reference: bool = False,
    ) -> None:
        if not isinstance(space, StateSpace):
            raise TypeError(f"space must be a StateSpace, got {type(space).__name__}")
        if observation_model.n_states is not None:
            raise ValueError(
                "a particle filter needs a continuous observation model (n_states is None); "
                f"{type(observation_model).__name__} is fitted on {observation_model.n_states} "
                "discrete states"
            )
        if not isinstance(motion_model, MotionModel):
            raise TypeError(
                f"motion_model must be a MotionModel, got {type(motion_model).__name__}"
            )
        if int(n_particles) < 1:
            raise ValueError(f"n_particles must be >= 1, got {n_particles}")
        if not 0.0 <= float(respawn) < 1.0:
            raise ValueError(f"respawn must be a fraction in [0, 1), got {respawn}")
        if resampling not in METHODS:
            raise ValueError(f"unknown resampling {resampling!r}; expected one of {METHODS}")
        self.space = space
        self.observation_model = observation_model
        self.motion_model = motion_model
        self.n_particles = int(n_particles)
        self.initial_particles = (
            self.n_particles if initial_particles is None else int(initial_particles)
        )
        if self.initial_particles < self.n_particles:
            raise ValueError(
                f"initial_particles must be >= n_particles ({self.n_particles}), "
                f"got {initial_particles}"
            )
        self.respawn = float(respawn)
        self.n_respawn = round(self.respawn * self.n_particles)
        self.resampling = resampling
        self.prior = prior if prior is not None else space.sample
        self.fixed_prior = None if fixed_prior is None else int(fixed_prior)
        self.reference = bool(reference)
        if kld is not None and not isinstance(kld, KLDSampling):
            raise TypeError(f"kld must be a KLDSampling, got {type(kld).__name__}")
        self.kld = kld
        self._fixed: tuple[ParticleBelief, Any] | None = None  # the prior, and it prepared
        self._at_prior = False
        self._rng: np.random.Generator | None = None
        self._belief: ParticleBelief | None = None
        self._respawned = np.zeros(0, dtype=bool)
        self._steps = 0

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Draw the prior particles (equally weighted) from ``rng``, which the filter keeps."""
        self._rng = rng = check_generator(rng, type(self).__name__)
        if self.fixed_prior is None:
            self._belief = self._draw_prior(rng)
        else:
            if self._fixed is None:
                prior = self._draw_prior(np.random.default_rng(self.fixed_prior))
                self._fixed = prior, self.observation_model.prepare(prior.states)
            self._belief = self._fixed[0].copy()
        self._at_prior = self.fixed_prior is not None
        self._respawned = np.zeros(self.initial_particles, dtype=bool)
        self._steps = 0

    def _draw_prior(self, rng: np.random.Generator) -> ParticleBelief:
        belief = ParticleBelief(self.space, self.prior(self.initial_particles, rng))
        if len(belief) != self.initial_particles:
            raise ValueError(
                f"the prior drew {len(belief)} particles; expected {self.initial_particles}"
            )
        return belief

    def predict(self, action: Move) -> None:
        """Resample (respawning a fraction uniformly) and move the particles (Table B.1, 2-9)."""
        belief, rng = self._require_reset()
        n_keep = self.n_particles - self.n_respawn
        # filterpy draws as many particles as there are weights (more than n_particles
        # after a larger first draw), in index order for the low-variance schemes: keep a
        # random subset, since a prefix would favour the particles that come first.
        drawn = (filterpy_resample if self.reference else resample)(
            belief.weights, rng, self.resampling
        )
        kept = belief.take(drawn[rng.permutation(drawn.size)[:n_keep]])
        moved = self.motion_model.move(kept.states, action, rng)
        n_respawn = self.n_respawn
        if self.kld is not None:
            # the moved particles are in random order: a prefix is a sample of them
            n_keep = self.kld.count(self.space, moved)
            moved = {k: v[:n_keep] for k, v in moved.items()}
            n_respawn = round(self.respawn * n_keep / (1.0 - self.respawn))
        if n_respawn:
            fresh = self.space.sample(n_respawn, rng)
            moved = {k: np.concatenate([moved[k], fresh[k]]) for k in self.space.names}
        self._belief = ParticleBelief(self.space, moved)
        self._at_prior = False
        self._respawned = np.arange(n_keep + n_respawn) >= n_keep

    def update(self, observation: Any) -> None:
        """Weight every particle by the observation's likelihood (Table B.1, line 10).

        Raises
        ------
        ValueError
            If the observation holds NaN or infinite values, if the model
            returns NaN or ``+inf``, or if every particle ends with zero
            weight; the belief is left unchanged.
        """
        belief, _ = self._require_reset()
        observation = check_observation(observation)
        states = self._fixed[1] if self._at_prior and self._fixed is not None else belief.states
        ll = np.asarray(self.observation_model.log_likelihood(observation, states), dtype=float)
        if ll.shape != (len(belief),):
            raise ValueError(
                f"{type(self.observation_model).__name__}.log_likelihood returned shape "
                f"{ll.shape}; expected ({len(belief)},), one value per particle"
            )
        belief.update(ll)
        self._steps += 1

    @property
    def belief(self) -> ParticleBelief:
        """The weighted particles after the last step."""
        belief, _ = self._require_reset()
        return belief

    @property
    def respawned(self) -> np.ndarray:
        """Which particles the last :meth:`predict` respawned, ``(n,)`` bool (read-only).

        The rest were resampled and moved; after :meth:`reset` none are
        respawned (all are prior draws). For plots like figures B.2 and B.4.
        """
        self._require_reset()
        view = self._respawned.view()
        view.setflags(write=False)
        return view

    def summary(self) -> AgentState:
        """Marginal MAP estimates and probabilities (see :class:`ParticleBelief`)."""
        return self.belief.summary(self._steps)

    def _require_reset(self) -> tuple[ParticleBelief, np.random.Generator]:
        if self._belief is None or self._rng is None:
            raise RuntimeError("the particle filter has no particles yet: call reset(rng)")
        return self._belief, self._rng
