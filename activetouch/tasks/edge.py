"""The edge task on a real TacTip: edge angle (36 classes) and position from random-pose taps."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from activetouch.beliefs import GridAxis, GridBelief
from activetouch.data import TapDataset
from activetouch.datasets.pose_error import angle_class, angle_difference, random_split
from activetouch.estimators import StateEstimator
from activetouch.estimators.gaussian_mean import GaussianMeanLikelihood
from activetouch.estimators.grid_marginal import MarginalGridLikelihood
from activetouch.estimators.particle import ParticleFilter
from activetouch.estimators.tap_noise import BinnedNoise, TapNoiseLikelihood
from activetouch.policies import ActiveFocal
from activetouch.tasks.agents import (
    AgentFactory,
    AgentSpec,
    NeuralConfig,
    ParticleAgent,
    make_agent,
    motion_model,
    state_space,
)
from activetouch.tasks.datasets import TaskData
from activetouch.tasks.episode import Episode, run_episode
from activetouch.tasks.perception import Surface
from activetouch.tasks.pose_replay import PoseReplayWorld
from activetouch.tasks.registry import TaskDefinition
from activetouch.tasks.replay import ReplayTap, TabulatedLikelihood
from activetouch.tasks.reward import bayes_risk_return, check_cost
from activetouch.tasks.task import Task

if TYPE_CHECKING:
    from activetouch.datasets.bristol import BristolRecording
    from activetouch.datasets.features import TapFeatures

EstimatorSpec = AgentSpec


class EdgeTask(Task):
    """Edge angle and position from a real TacTip's random-pose taps, with an active focal policy.

    The training recording fits the tap features (by default a learned
    :class:`~activetouch.datasets.embedding.PoseEmbedding` of the matched pin
    displacements, which predicts the position, the angle and the tap
    depth) and a neural observation model of them (appendix B:
    :func:`~activetouch.tasks.agents.train_likelihood` over angle x
    position). The depth is a nuisance the model does not predict: each
    tap's noise is read from its predicted depth and position
    (:class:`~activetouch.estimators.tap_noise.TapNoiseLikelihood`, with a
    :class:`~activetouch.estimators.tap_noise.BinnedNoise` fitted on the
    training taps' cross-fitted embeddings), so that a shallow tap, or one
    where the sensor barely touches the edge, weighs less. The test
    recording is replayed by a
    :class:`~activetouch.tasks.pose_replay.PoseReplayWorld`. The
    estimator is a histogram filter over position cells x 36 angle classes
    of 10 degrees (each class's likelihood the mean over angles inside it,
    :class:`~activetouch.estimators.grid_marginal.MarginalGridLikelihood`),
    or the particle filter of appendix B over both as continuous variables.
    The policy is :class:`~activetouch.policies.ActiveFocal` with ``theta =
    (threshold, focal point mm)``; the return is ``-(c T + e)``, with ``e``
    whether the decided angle's 10-degree class is wrong.

    Parameters
    ----------
    train, test : BristolRecording
        Fit on one, replay the other (another session, or a split of one).
    c : float
        Cost of one tap relative to one error.
    features : TapFeatures, optional
        The tap features (fitted on ``train``).
    where, what : str
        The labels of the position across the edge (mm) and the edge angle (degrees).
    depth : str, optional
        The nuisance label the default embedding also predicts (the tap
        depth); ``None``: it predicts position and angle only.
    model_dims : int, optional
        The leading feature values the observation model predicts; the rest
        are auxiliary. By default 3 for the default embedding (position,
        sine, cosine; the predicted depth after them), else all.
    noise : mapping of int to int, optional
        Bins per feature value that set each tap's noise: ``{3: 5, 0: 6}``
        (the default with a depth) is five bins of the predicted depth by six
        of the predicted position; ``{}`` (the default otherwise) is the
        model's isotropic held-out noise for every tap.
    spacing : float
        Width of the filter's position cells, mm.
    threshold_bounds, focal_bounds : (float, float)
        The policy box; focal points over the recorded positions by default.
    max_steps : int
        Taps after which a decision is forced.
    estimator : str or callable
        A registered agent's name (:func:`~activetouch.tasks.agents.agent_names`;
        "particle" is the task's own particle filter over the model it
        trained), or ``callable(task) -> StateEstimator`` for any other.
    replay_k : int
        A tap is drawn from the ``k`` recordings nearest the pose.
    replay_fresh : bool
        Answer with the least used of the ``k`` nearest in the episode, not
        a random one (see :class:`~activetouch.tasks.pose_replay.PoseReplayWorld`).
    where_scale, what_scale : float
        Pose distance of the replay: ``where_scale`` mm counts as ``what_scale`` degrees.
    sub_angles : int
        Angles per class averaged by the histogram filter's likelihood.
    training : NeuralConfig, optional
        How the neural observation model trains.
    cache : path, optional
        Where trained models are kept.
    """

    what_period: float | None = 360.0
    """The angle's period, degrees."""

    param_names = ("threshold", "focal_point")
    param_units = ("probability", "mm")
    where_name, what_name = "position", "angle"

    def __init__(
        self,
        train: BristolRecording,
        test: BristolRecording,
        c: float = 0.01,
        features: TapFeatures | None = None,
        where: str = "pose_2",
        what: str = "pose_6",
        depth: str | None = "pose_3",
        model_dims: int | None = None,
        noise: Mapping[int, int] | None = None,
        spacing: float = 0.5,
        threshold_bounds: tuple[float, float] = (0.3, 0.999),
        focal_bounds: tuple[float, float] | None = None,
        max_steps: int = 10,
        estimator: EstimatorSpec = "histogram",
        replay_k: int = 3,
        replay_fresh: bool = True,
        where_scale: float = 1.0,
        what_scale: float = 2.0,
        sub_angles: int = 5,
        training: NeuralConfig | None = None,
        cache: str | os.PathLike | None = None,
    ) -> None:
        self.c = check_cost(c)
        if isinstance(estimator, str) and estimator != "particle":
            make_agent(estimator)  # an unknown name is refused before the models are fitted
        if int(max_steps) < 1:
            raise ValueError(f"max_steps must be >= 1, got {max_steps}")
        self.max_steps = int(max_steps)
        self.cache = cache
        self.recordings = (train, test)
        # the readers need OpenCV, which importing a task must not load
        from activetouch.datasets.embedding import PoseEmbedding
        from activetouch.datasets.features import PinDisplacements

        own = features is None
        labels = (where, what) + ((depth,) if depth else ())
        self.feature_map = features or PoseEmbedding(
            PinDisplacements(), labels, {what: 360.0}, cache=cache
        )
        self._features = {"train": self.feature_map.fit_transform(train)}
        self._features["test"] = self.feature_map.transform(test)
        width = self._features["train"].shape[1]
        if model_dims is None:
            model_dims = 3 if own else width
        if noise is None:
            noise = {width - 1: 5, 0: 6} if own and depth else {}
        if not 1 <= int(model_dims) <= width or any(not 0 <= i < width for i in noise):
            raise ValueError(
                f"model_dims ({model_dims}) and the noise's values ({sorted(noise)}) must lie "
                f"within the {width} feature values"
            )
        self.model_dims = int(model_dims)
        self.noise = dict(noise)
        """Bins per feature value that set each tap's noise (``{}``: none)."""
        self.data = TaskData(
            self._relabelled(train, where, what), None, self._relabelled(test, where, what)
        )
        positions = self.data.train.label("position")
        self.where_range = (float(positions.min()), float(positions.max()))
        lo, hi = self.where_range
        cells = max(1, int(np.ceil((hi - lo) / spacing - 1e-9)))
        self.spacing = (hi - lo) / cells
        self.where_axis = GridAxis("position", lo + self.spacing * (np.arange(cells) + 0.5))
        self.what_axis = GridAxis("angle", 5.0 + 10.0 * np.arange(36))
        fb = self.where_range if focal_bounds is None else focal_bounds
        self.param_bounds = (
            np.array([threshold_bounds[0], fb[0]], float),
            np.array([threshold_bounds[1], fb[1]], float),
        )
        if not (0 < self.param_bounds[0][0] < self.param_bounds[1][0] <= 1):
            raise ValueError(f"threshold bounds need 0 < low < high <= 1, got {threshold_bounds}")
        # one agent trains the model, which the histogram grid and the particle filter share
        self._neural = ParticleAgent(
            training=training or NeuralConfig(hidden_sizes=(32,)), initial_particles=20000
        )
        self.model = self._neural.likelihood(self)
        """The neural observation model (angle, position) -> features, trained on ``train``."""
        self.particle_model: GaussianMeanLikelihood = self.model
        """The particle filter's model of a whole tap: the model's held-out noise for every tap.

        Each tap's own noise makes deep taps' likelihoods sharper than 500
        particles resolve (measured in docs/results.md, "A real TacTip").
        """
        if self.model_dims < width:  # the auxiliary values are ignored
            var = np.broadcast_to(self.model.noise_variance, (self.model_dims,))
            self.particle_model = TapNoiseLikelihood(
                self.model, BinnedNoise((), (), var), self.model_dims
            )
        self.tap_model: GaussianMeanLikelihood = self.particle_model
        """The histogram filter's model of a whole tap: with each tap's own noise if ``noise``."""
        if noise:
            self.tap_model = TapNoiseLikelihood(self.model, self._fit_noise(noise), self.model_dims)
        offsets = 10.0 * ((np.arange(int(sub_angles)) + 0.5) / int(sub_angles) - 0.5)
        self.grid_model = MarginalGridLikelihood(
            self.tap_model, (self.where_axis, self.what_axis), {"angle": offsets}
        )
        self.world = PoseReplayWorld(
            self.data.test.label("position"),
            self.data.test.label("angle"),
            self._features["test"],
            "position",
            "angle",
            where_scale,
            what_scale,
            replay_k,
            fresh=replay_fresh,
        )
        self.table = self.grid_model.log_likelihood_table(self._features["test"])
        self.observation_model = TabulatedLikelihood(self.grid_model, self.table)
        self._estimator_spec = estimator
        # the task's own particle filter runs on the model the task trained
        self.agent = make_agent(estimator, {"particle": self._particle_filter})

    def _fit_noise(self, bins: Mapping[int, int]) -> BinnedNoise:
        """Each tap's noise from its feature values ``bins`` selects, fitted on the training taps.

        The residuals are the training taps' cross-fitted features less the
        model's mean at their recorded poses.
        """
        train = self.data.train
        states = {"position": train.label("position"), "angle": train.label("angle")}
        residuals = self.modelled_features(train) - self.model.mean_observation(states)
        return BinnedNoise.fit(self._features["train"], residuals, list(bins), list(bins.values()))

    def _particle_filter(self, task: Any) -> ParticleFilter:  # Any: as the histogram agent's
        """Appendix B's particle filter over (position, angle) on the taps' modelled values."""
        agent = self._neural
        return ParticleFilter(
            state_space(task),
            task.particle_model,
            motion_model(task),
            n_particles=agent.n_particles,
            respawn=agent.respawn,
            initial_particles=agent.initial_particles,
        )

    @staticmethod
    def _relabelled(rec: BristolRecording, where: str, what: str) -> TapDataset:
        ds = rec.dataset
        labels = {"position": ds.label(where), "angle": ds.label(what), "row": ds.label("row")}
        return TapDataset(ds.taps, labels, ds.metadata)

    def features(self, dataset: TapDataset) -> np.ndarray:
        """The features of the task's training or test taps (as fitted on the training taps)."""
        for part in ("train", "test"):
            if dataset is getattr(self.data, part):
                return self._features[part]
        raise ValueError("EdgeTask.features knows the task's own training and test taps only")

    def modelled_features(self, dataset: TapDataset) -> np.ndarray:
        """The feature values the observation model predicts (the first ``model_dims``)."""
        return self.features(dataset)[:, : self.model_dims]

    def config(self) -> dict:
        """The task's identity: cost, estimator, limits, bounds, taps, features, noise, replay."""
        lo, hi = self.param_bounds
        name = self._estimator_spec if isinstance(self._estimator_spec, str) else "callable"
        return {
            "task": type(self).__name__,
            "c": self.c,
            "estimator": name,
            "max_steps": self.max_steps,
            "bounds": [lo.tolist(), hi.tolist()],
            "taps": [len(r) for r in self.recordings],
            "features": type(self.feature_map).__name__,
            "model_dims": self.model_dims,
            "noise": [[int(i), int(b)] for i, b in self.noise.items()],
            "replay": {"k": self.world.k, "fresh": self.world.fresh,
                       "where_scale": self.world.where_scale, "what_scale": self.world.what_scale},
        }  # fmt: skip

    def __repr__(self) -> str:
        lo, hi = self.param_bounds
        n_train, n_test = (len(r) for r in self.recordings)
        name = self._estimator_spec if isinstance(self._estimator_spec, str) else "callable"
        return (
            f"EdgeTask(c={self.c:g}, estimator={name!r}, max_steps={self.max_steps}, "
            f"bounds={lo.tolist()}..{hi.tolist()}, taps={n_train}+{n_test}, "
            f"features={type(self.feature_map).__name__})"
        )

    # -- the agent -------------------------------------------------------------
    def policy(self, theta: ArrayLike) -> ActiveFocal:
        """The active focal policy of ``theta = (threshold, focal point mm)``."""
        t = self.check_thetas(np.asarray(theta, dtype=float).reshape(1, -1))[0]
        grid = isinstance(self.agent, AgentFactory) and self.agent.grid_moves
        resolution = self.spacing if grid else None
        return ActiveFocal(t[0], t[1], "position", "angle", self.max_steps, resolution)

    def estimator(self) -> StateEstimator:
        """A fresh state estimator for one episode."""
        return self.agent(self)

    # -- episodes --------------------------------------------------------------
    def episode(self, theta: ArrayLike, rng: np.random.Generator) -> Episode:
        """One episode on the replayed test taps."""
        return run_episode(self.world, self.estimator(), self.policy(theta), rng, self.max_steps)

    @staticmethod
    def decision_correct(decision: float, true_state: Mapping[str, float]) -> bool:
        """Whether a decided angle (degrees) lies in the true angle's 10-degree class."""
        return bool(angle_class(decision) == angle_class(true_state["angle"]))

    @staticmethod
    def correct(episode: Episode) -> bool:
        """Whether the episode's decided angle lies in the true angle's 10-degree class."""
        return EdgeTask.decision_correct(
            episode.decision.estimate["angle"], episode.true_states[-1]
        )

    def episode_return(self, episode: Episode) -> float:
        """``-(c T + e)`` of one episode."""
        return float(bayes_risk_return(episode.taps, self.correct(episode), self.c))

    def surface(
        self, thresholds: ArrayLike, focal_points: ArrayLike, samples: int, rng: np.random.Generator
    ) -> Surface:
        """Mean and spread of the return over a grid of policies (brute force)."""
        thr, foc = np.asarray(thresholds, float), np.asarray(focal_points, float)
        if samples < 1:
            raise ValueError("samples must be >= 1")
        r = np.array(
            [[[self.objective([a, b], rng) for _ in range(samples)] for b in foc] for a in thr]
        )
        return Surface(thr, foc, r.mean(axis=2), r.std(axis=2), samples)

    # -- accuracy ----------------------------------------------------------------
    def estimate(self, estimator: StateEstimator) -> tuple[float, float]:
        """(position mm, angle degrees) of an estimator: the posterior mean.

        For the histogram filter the mean of the position marginal and the
        circular mean of the angle marginal; for the particle filter its
        weighted (circular) mean.
        """
        belief = estimator.belief
        if isinstance(belief, GridBelief):
            p = belief.marginal("position")
            a = belief.marginal("angle")
            phi = np.radians(self.what_axis.values)
            ang = np.degrees(np.arctan2((a * np.sin(phi)).sum(), (a * np.cos(phi)).sum()))
            return float(p @ self.where_axis.values), float(ang)
        mean = belief.mean()
        return float(mean["position"]), float(mean["angle"])

    def per_tap(
        self, theta: ArrayLike, episodes: int, rng: np.random.Generator, taps: int | None = None
    ) -> dict[str, np.ndarray]:
        """Errors after each of ``taps`` taps of episodes that never stop early.

        The policy moves to its focal point after every tap (its threshold is
        ignored). Returns arrays of shape (episodes, taps): ``position_error``
        (mm), ``angle_error`` (degrees, signed), ``class_offset`` (estimated
        minus true class, in -18..17), the estimates' ``map_class_offset``
        of the estimator's own summary, the ``true_angle`` (degrees) and
        ``replay_offset``: the recorded angle of the tap that answered minus
        the true angle (degrees), the replay's own mismatch.
        """
        taps = self.max_steps if taps is None else int(taps)
        policy = self.policy(theta)
        keys = ("position_error", "angle_error", "true_angle", "replay_offset")
        out = {k: np.empty((episodes, taps)) for k in keys}
        out["class_offset"] = np.empty((episodes, taps), dtype=int)
        out["map_class_offset"] = np.empty((episodes, taps), dtype=int)
        for e in range(episodes):
            f = self.estimator()
            f.reset(rng)
            z = self.world.reset(rng)
            for t in range(taps):
                f.update(z)
                truth = self.world.true_state
                pos, ang = self.estimate(f)
                summary = f.summary().estimate
                out["position_error"][e, t] = pos - truth["position"]
                out["angle_error"][e, t] = angle_difference(ang, truth["angle"])
                out["true_angle"][e, t] = truth["angle"]
                recorded = self.world.what[z.index]
                out["replay_offset"][e, t] = angle_difference(recorded, truth["angle"])
                for key, a in (("class_offset", ang), ("map_class_offset", summary["angle"])):
                    k = (angle_class(a) - angle_class(truth["angle"])) % 36
                    out[key][e, t] = (k + 18) % 36 - 18
                if t + 1 < taps:
                    action = policy.next_move(f.summary())
                    z = self.world.act(action)
                    f.predict(action)
        return out

    def single_tap(self, count: int | None = None) -> dict[str, np.ndarray]:
        """Posterior-mean (position mm, angle degrees) after each test tap alone.

        Parameters
        ----------
        count : int, optional
            Score only the first ``count`` test taps (the particle filter takes
            a 20,000-particle update per tap); all by default.
        """
        feats = self._features["test"][:count]
        pos, ang = np.empty(len(feats)), np.empty(len(feats))
        rng = np.random.default_rng(0)
        for i, z in enumerate(feats):
            f = self.estimator()
            f.reset(rng)
            f.update(ReplayTap(z, i))
            pos[i], ang[i] = self.estimate(f)
        return {"position": pos, "angle": ang}


def default_folder() -> Path:
    """The real edge taps: ``$ACTIVETOUCH_SHARED/data/real-tactip/edge_2d/tap_train``.

    Without ``ACTIVETOUCH_SHARED``, ``../shared`` beside the project root.
    """
    root = Path(__file__).resolve().parents[2] / ".." / "shared"
    shared = Path(os.environ.get("ACTIVETOUCH_SHARED", root))
    return shared / "data" / "real-tactip" / "edge_2d" / "tap_train"


def edge_task(
    folder: str | os.PathLike | None = None,
    test_folder: str | os.PathLike | None = None,
    c: float = 0.01,
    seed: int = 0,
    cache: str | os.PathLike | None = None,
    test_fraction: float = 0.2,
    rows: slice | None = None,
    **options: Any,
) -> EdgeTask:
    """An :class:`EdgeTask` from Bristol-format folders (the task registry's constructor).

    Parameters
    ----------
    folder : path, optional
        The training session (:func:`default_folder` by default).
    test_folder : path, optional
        A second session to replay (its pins matched to the first's layout);
        without it, a random split of ``folder`` with seed ``seed``, so that
        every angle is represented in both parts.
    c, cache, **options
        See :class:`EdgeTask`.
    seed : int
        Seed of the split.
    test_fraction : float
        Share of ``folder`` replayed when there is no ``test_folder``.
    rows : slice, optional
        Use only these rows of each ``targets.csv`` (a quick look).
    """
    from activetouch.datasets.bristol import read_bristol

    folder = default_folder() if folder is None else Path(folder)
    train = read_bristol(folder, cache=cache, rows=rows)
    if test_folder is None:
        tr, te = random_split(len(train), test_fraction, seed)
        train, test = train.subset(tr), train.subset(te)
    else:
        test = read_bristol(test_folder, layout=train.layout, cache=cache, rows=rows)
    return EdgeTask(train, test, c=c, cache=cache, **options)


EDGE = TaskDefinition(
    "edge",
    edge_task,
    "an edge's angle and position from real TacTip taps (Bristol format; issue 15)",
    labels=("position", "angle"),
)
DEFINITIONS = (EDGE,)
"""The task definitions of this module, which the registry loads."""
