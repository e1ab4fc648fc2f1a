"""The conformance checkers pass on every built-in component and name the rule a broken one
breaks."""

import numpy as np
import pytest

from activetouch.actions import Move
from activetouch.beliefs import AgentState, ContinuousVariable, StateSpace
from activetouch.estimators import (
    AngleRandomWalk,
    CompositeMotion,
    FunctionGaussianLikelihood,
    HistogramFilter,
    HistogramLikelihood,
    KalmanFilter,
    ParticleFilter,
    Translation,
)
from activetouch.policies import (
    ActiveFocal,
    ActiveFocalFamily,
    ContourFamily,
    ContourFollower,
    PassiveRandom,
    PassiveRandomFamily,
    PassiveStationary,
    PassiveStationaryFamily,
    PolicyContext,
)
from activetouch.search import OPTIMISERS, make_optimiser
from activetouch.search.snes import SNES
from activetouch.tasks import ToyWorld
from activetouch.tasks.contour import ContourTask
from activetouch.tasks.perception import CurvatureTask
from activetouch.tasks.replay import ReplayWorld
from activetouch.testing import (
    ConformanceError,
    check_decision_maker,
    check_motion_model,
    check_observation_model,
    check_optimiser,
    check_policy_family,
    check_state_estimator,
    check_task,
    check_world,
)

TOY = ToyWorld()
LINE = StateSpace([ContinuousVariable("position", -20.0, 20.0, resolution=1.0)])
MOVES = [Move({"position": 2.0}), Move({"position": -3.0}), Move({"position": 1.0})]


def toy_taps(seed=0):
    rng = np.random.default_rng(seed)
    taps = [TOY.reset(rng)]
    taps += [TOY.act(m) for m in MOVES]
    return taps


def line_model():
    return FunctionGaussianLikelihood(lambda s: s["position"][:, None], 1.0)


LINE_OBS = [np.array([x]) for x in (3.0, 5.2, 2.1, 3.0)]

ESTIMATORS = {
    "histogram": (lambda: HistogramFilter(TOY.axes, TOY.exact_likelihood()), toy_taps()),
    "particle": (
        lambda: ParticleFilter(LINE, line_model(), Translation("position", 0.1)),
        LINE_OBS,
    ),
    "kalman": (
        lambda: KalmanFilter(LINE, line_model(), Translation("position", 0.1, 0.5)),
        LINE_OBS,
    ),
}


@pytest.mark.parametrize("name", sorted(ESTIMATORS))
def test_built_in_estimators(name):
    make, observations = ESTIMATORS[name]
    check_state_estimator(make, observations, MOVES)


def test_built_in_observation_models():
    taps, cells = TOY.training_set(20, np.random.default_rng(0))
    histogram = HistogramLikelihood(bins=8).fit(taps, cells, TOY.exact_likelihood().n_states)
    check_observation_model(histogram, toy_taps())
    check_observation_model(TOY.exact_likelihood(), toy_taps())
    states = {"position": np.linspace(-10, 10, 7)}
    check_observation_model(line_model(), LINE_OBS, states)


@pytest.mark.parametrize(
    "model, state",
    [
        (Translation("position", 0.05, 0.5), {"position": 1.0}),
        (AngleRandomWalk("angle", "position", 0.5, 1.0), {"position": 1.0, "angle": 30.0}),
        (
            CompositeMotion(Translation("position", 0.01, 1.0), AngleRandomWalk()),
            {"position": 1.0, "angle": 30.0},
        ),
    ],
)
def test_built_in_motion_models(model, state):
    check_motion_model(model, state, Move({"position": 2.0}))


STATES = [
    AgentState({"position": -25.0, "object": 1.0}, {"position": 0.2, "object": 0.3}, 1),
    AgentState({"position": -21.0, "object": 2.0}, {"position": 0.5, "object": 0.95}, 2),
]
ANGLE_STATES = [
    AgentState({"position": 8.0, "angle": 90.0}, {"position": 0.2, "angle": 0.3}, 1),
    AgentState({"position": 9.5, "angle": 80.0}, {"position": 0.5, "angle": 0.95}, 2),
    AgentState({"position": 9.5, "angle": 80.0}, {"position": 0.5, "angle": 0.4}, 1),
]


@pytest.mark.parametrize(
    "policy, states",
    [
        (ActiveFocal(0.9, -20.0), STATES),
        (PassiveRandom(0.9, -40.0, 0.0), STATES),
        (PassiveStationary(0.9), STATES),
        (ContourFollower(0.9, 10.0, 10.0, iterations=2), ANGLE_STATES),
    ],
)
def test_built_in_decision_makers(policy, states):
    check_decision_maker(policy, states)


@pytest.mark.parametrize(
    "family",
    [
        ActiveFocalFamily((0.01, 0.999), (-40.0, 0.0)),
        PassiveRandomFamily((0.01, 0.999), -40.0, 0.0),
        PassiveStationaryFamily((0.5, 0.99)),
        ContourFamily((0.05, 0.95), (-45.0, 45.0), 10.0),
    ],
)
def test_built_in_policy_families(family):
    check_policy_family(family, PolicyContext(max_steps=50, where_range=(-40.0, 0.0)))


class WrongDeclaration(ContourFamily):
    fast_path = ActiveFocal  # its policies are contour followers


class FlagDeclaration(ContourFamily):
    fast_path = True  # the declaration names the policies' class, not a flag


@pytest.mark.parametrize(
    ("family", "rule"),
    [(WrongDeclaration, "the fast path's ActiveFocal"), (FlagDeclaration, "DecisionMaker class")],
)
def test_a_fast_path_declaration_names_the_policies_class(family, rule):
    with pytest.raises(ConformanceError, match=rule):
        check_policy_family(family((0.05, 0.95), (-45.0, 45.0), 10.0), PolicyContext())


def small_replay():
    positions = np.tile(np.arange(5.0), 2)
    return ReplayWorld(positions, np.repeat([0.0, 1.0], 5), np.eye(10))


@pytest.mark.parametrize("world", [TOY, small_replay()])
def test_built_in_worlds(world):
    check_world(world, MOVES)


def test_contour_world():
    task = ContourTask(iterations=2)
    check_world(task.world, [Move({"x": 1.0, "y": 2.0}), Move({"x": -1.0})])


@pytest.fixture(scope="module")
def curvature():
    return CurvatureTask(c=0.1)


def test_built_in_tasks(curvature):
    check_task(curvature, parity_episodes=300)
    check_task(CurvatureTask(c=0.1, policy=PassiveStationaryFamily((0.5, 0.99)), max_steps=10))
    check_task(ContourTask(iterations=3))


FAST = [n for n in OPTIMISERS if not n.startswith("bayes")]


@pytest.mark.parametrize("name", FAST)
def test_built_in_optimisers(name):
    check_optimiser(lambda bounds, seed: make_optimiser(name, bounds, rng=seed))


def test_bayesian_optimisation():
    check_optimiser(
        lambda bounds, seed: make_optimiser("bayes-ucb", bounds, rng=seed, n_init=6), trials=14
    )


# -- broken components: each fails with the rule it breaks ----------------------------------


class CountsOn(HistogramFilter):
    def reset(self, rng):
        super().reset(rng)
        self._steps = 3


class Remembers(HistogramFilter):
    """Keeps last episode's belief across reset."""

    def reset(self, rng):
        self._steps = 0


class OffTable(type(TOY.exact_likelihood())):
    def log_likelihood_table(self, observations):
        return 2 * super().log_likelihood_table(observations)


class WrongVariance(Translation):
    def transition_moments(self, action):
        mean, variance = super().transition_moments(action)
        return mean, {k: 4 * v for k, v in variance.items()}


class Silent(ActiveFocal):
    def decide(self, state):
        return None


class OwnDice(ToyWorld):
    def reset(self, rng):
        return super().reset(np.random.default_rng())


class Stubborn(SNES):
    """Recommends the worst point it saw."""

    def _tell(self, thetas, returns):
        super()._tell(thetas, returns)
        worst = int(np.argmin(returns))
        if not hasattr(self, "worst") or returns[worst] < self.worst[1]:
            self.worst = (thetas[worst].copy(), returns[worst])

    def recommend(self):
        return self.worst[0]


class Lenient(CurvatureTask):
    def check_thetas(self, thetas):
        lo, hi = self.param_bounds
        return np.clip(np.atleast_2d(np.asarray(thetas, dtype=float)), lo, hi)


@pytest.mark.parametrize(
    "check, rule",
    [
        (
            lambda: check_state_estimator(
                lambda: CountsOn(TOY.axes, TOY.exact_likelihood()), toy_taps(), MOVES
            ),
            "reset(rng) sets the step count to 0",
        ),
        (
            lambda: check_state_estimator(
                lambda: Remembers(TOY.axes, TOY.exact_likelihood()), toy_taps(), MOVES
            ),
            "reset(rng) discards the previous episode",
        ),
        (
            lambda: check_observation_model(
                OffTable.from_moments(TOY.exact_likelihood().mean, TOY.noise**2), toy_taps()
            ),
            "log_likelihood_table matches log_likelihood row by row",
        ),
        (
            lambda: check_motion_model(
                WrongVariance("position", 0.05, 0.5), {"position": 1.0}, Move({"position": 2.0})
            ),
            "samples have the stated variance",
        ),
        (
            lambda: check_decision_maker(Silent(0.9, -20.0), STATES),
            "decide returns a Move or a Decision",
        ),
        (lambda: check_world(OwnDice(), MOVES), "replays the same episode"),
        (
            lambda: check_optimiser(lambda bounds, seed: Stubborn(bounds, rng=seed, popsize=6)),
            "the recommendation improves on random points",
        ),
    ],
)
def test_broken_components_fail_naming_the_rule(check, rule):
    with pytest.raises(ConformanceError, match=rule.replace("(", r"\(").replace(")", r"\)")):
        check()


def test_a_task_that_accepts_any_theta_fails():
    with pytest.raises(ConformanceError, match="a theta outside the bounds is refused"):
        check_task(Lenient(c=0.1))
