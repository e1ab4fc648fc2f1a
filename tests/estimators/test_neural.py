import json
import os
import subprocess
import sys

import numpy as np
import pytest
import torch
from scipy.stats import multivariate_normal
from threadpoolctl import threadpool_limits

from activetouch.actions import Move
from activetouch.beliefs import ContinuousVariable, DiscreteVariable, StateSpace
from activetouch.estimators import (
    GaussianMeanLikelihood,
    KalmanFilter,
    NeuralGaussianLikelihood,
    ParticleFilter,
    Translation,
)

SPACE = StateSpace(
    [DiscreteVariable("object", [1, 2, 3]), ContinuousVariable("position", -5.0, 5.0, 0.2)]
)


def truth(states):
    """A smooth 'tap' of 6 values per state, in pixel-like units (offset and scaled)."""
    x = np.asarray(states["position"])
    k = np.asarray(states["object"])
    raw = np.stack(
        [
            np.sin(x / 2 + k),
            np.cos(x / 3) * k / 3,
            np.tanh(x - k + 2),
            np.exp(-((x - k) ** 2) / 4),
            0.1 * x * k,
            0.3 * k,
        ],
        axis=1,
    )
    return 50.0 + 10.0 * raw


def training_set(rng, repeats=2):
    pos, obj = np.meshgrid(np.linspace(-5, 5, 41), [1.0, 2.0, 3.0], indexing="ij")
    states = {
        "object": np.repeat(obj.ravel(), repeats),
        "position": np.repeat(pos.ravel(), repeats),
    }
    taps = truth(states) + rng.normal(0.0, 0.05, (states["object"].size, 6))
    return states, taps


@pytest.fixture(scope="module")
def model():
    states, taps = training_set(np.random.default_rng(0))
    m = NeuralGaussianLikelihood(SPACE, hidden_sizes=(3, 16), max_iterations=1500)
    return m.fit(states, taps, np.random.default_rng(1))


def random_states(n, seed):
    rng = np.random.default_rng(seed)
    return {"object": rng.integers(1, 4, n).astype(float), "position": rng.uniform(-5, 5, n)}


def test_fits_a_known_smooth_function_between_training_states(model):
    states = random_states(500, 2)  # positions between the 0.25 mm training grid
    error = model.mean_observation(states) - truth(states)
    rmse = np.sqrt(np.mean(error**2, axis=0))
    # outputs span ~20 pixels and the training noise is 0.05: fit to within 0.5% of the range
    assert np.all(rmse < 0.1), rmse


def test_hidden_size_is_selected_on_validation_and_retrained(model):
    assert set(model.validation_losses) == {3, 16}
    assert model.hidden_size == min(model.validation_losses, key=model.validation_losses.get)
    assert model.hidden_size == 16  # three tanh units cannot bend six curves
    assert 1 <= model.iterations <= 1500
    assert model.n_inputs == 4 and model.n_outputs == 6


def test_log_likelihood_is_the_hand_computed_gaussian(model):
    states = random_states(7, 3)
    z = truth(random_states(1, 4))[0]
    mu, var = model.mean_observation(states), model.noise_variance
    assert isinstance(model, GaussianMeanLikelihood)
    expected = [multivariate_normal(mu[i], np.diag(var)).logpdf(z) for i in range(7)]
    ll = model.log_likelihood(z, states)
    np.testing.assert_allclose(ll, expected, rtol=1e-10)
    # and in normalised units: identity covariance, less the log-Jacobian of the scaling
    half, mid = model._weights["output_half"], model._weights["output_mid"]
    d = (mu - z) / half
    by_hand = -0.5 * np.sum(d**2, 1) - 3 * np.log(2 * np.pi) - np.sum(np.log(half))
    np.testing.assert_allclose(ll, by_hand, rtol=1e-10)
    np.testing.assert_allclose(
        ll, GaussianMeanLikelihood.log_likelihood(model, z, states), rtol=1e-10
    )
    assert np.all(mid > 0)


def test_numpy_evaluation_equals_the_torch_network(model, tmp_path):
    path = tmp_path / "m.pt"
    model.save(path)
    weights = torch.load(path, weights_only=True)["weights"]
    net = torch.nn.Sequential(
        torch.nn.Linear(4, model.hidden_size),
        torch.nn.Tanh(),
        torch.nn.Linear(model.hidden_size, 6),
    ).double()
    net.load_state_dict({k: weights[k] for k in ("0.weight", "0.bias", "2.weight", "2.bias")})
    states = random_states(20, 5)
    x = (model.encode(states) - weights["input_mid"].numpy()) / weights["input_half"].numpy()
    with torch.no_grad():
        y = net(torch.from_numpy(x)).numpy()
    y = y * weights["output_half"].numpy() + weights["output_mid"].numpy()
    np.testing.assert_allclose(model.mean_observation(states), y, rtol=1e-12)


def test_save_load_round_trip_is_exact(model, tmp_path):
    path = tmp_path / "model.pt"
    model.save(path)
    loaded = NeuralGaussianLikelihood.load(path, space=SPACE)
    states = random_states(500, 6)
    z = truth(random_states(1, 7))[0]
    np.testing.assert_array_equal(loaded.log_likelihood(z, states), model.log_likelihood(z, states))
    np.testing.assert_array_equal(loaded.noise_variance, model.noise_variance)
    assert loaded.config() == model.config()
    assert loaded.log_likelihood(z, states).shape == (500,)


def test_a_file_of_another_architecture_or_task_is_refused(model, tmp_path):
    path = tmp_path / "model.pt"
    model.save(path)
    payload = torch.load(path, weights_only=True)
    payload["weights"]["0.weight"] = torch.zeros(7, 4, dtype=torch.float64)
    torch.save(payload, tmp_path / "tampered.pt")
    with pytest.raises(ValueError, match="do not match the 4-16-6 network its config describes"):
        NeuralGaussianLikelihood.load(tmp_path / "tampered.pt")
    torch.save(torch.nn.Linear(4, 6).state_dict(), tmp_path / "other.pt")
    with pytest.raises(ValueError, match="not a NeuralGaussianLikelihood model file"):
        NeuralGaussianLikelihood.load(tmp_path / "other.pt")
    (tmp_path / "text.pt").write_text("hello")
    with pytest.raises(ValueError, match="not a readable torch file"):
        NeuralGaussianLikelihood.load(tmp_path / "text.pt")
    payload = torch.load(path, weights_only=True)
    payload["version"] = 99
    torch.save(payload, tmp_path / "future.pt")
    with pytest.raises(ValueError, match="format version 99"):
        NeuralGaussianLikelihood.load(tmp_path / "future.pt")
    payload = torch.load(path, weights_only=True)
    del payload["config"]
    torch.save(payload, tmp_path / "no-config.pt")
    with pytest.raises(ValueError, match="config is incomplete or invalid"):
        NeuralGaussianLikelihood.load(tmp_path / "no-config.pt")
    payload = torch.load(path, weights_only=True)
    payload["config"] = payload["config"].replace('"n_inputs": 4', '"n_inputs": 5')
    torch.save(payload, tmp_path / "inputs.pt")
    with pytest.raises(ValueError, match="describes 5 inputs but its variables encode to 4"):
        NeuralGaussianLikelihood.load(tmp_path / "inputs.pt")
    angle_task = StateSpace(
        [
            ContinuousVariable("angle", 0.0, 360.0, 10.0, periodic=True),
            ContinuousVariable("position", -5.0, 5.0, 0.2),
        ]
    )
    with pytest.raises(ValueError, match="the model was trained on DiscreteVariable"):
        NeuralGaussianLikelihood.load(path, space=angle_task)
    wider = StateSpace([SPACE["object"], ContinuousVariable("position", -40.0, 0.0, 0.4)])
    with pytest.raises(ValueError, match="but the state space has ContinuousVariable"):
        NeuralGaussianLikelihood.load(path, space=wider)


def test_empty_or_mismatched_training_sets_raise():
    m = NeuralGaussianLikelihood(SPACE, hidden_sizes=(2,), max_iterations=5)
    rng = np.random.default_rng(0)
    states, taps = training_set(rng, repeats=1)
    with pytest.raises(ValueError, match="n > 0 taps"):
        m.fit({"object": [], "position": []}, np.zeros((0, 6)), rng)
    with pytest.raises(ValueError, match="describe 123 taps but there are 122 observations"):
        m.fit(states, taps[:-1], rng)
    with pytest.raises(ValueError, match="no variable 'object'"):
        m.fit({"position": states["position"]}, taps, rng)
    with pytest.raises(ValueError, match="expected \\(123,\\) like the others"):
        m.fit({**states, "position": states["position"][:-1]}, taps, rng)
    with pytest.raises(ValueError, match="NaN or infinite"):
        m.fit(states, np.where(taps > 55, np.nan, taps), rng)
    with pytest.raises(ValueError, match="takes the values"):
        m.fit({**states, "object": states["object"] + 5}, taps, rng)
    with pytest.raises(ValueError, match="too few to hold out a validation set"):
        m.fit({"object": [1.0], "position": [0.0]}, taps[:1], rng)
    with pytest.raises(TypeError, match="Generator"):
        m.fit(states, taps, 0)
    with pytest.raises(RuntimeError, match="not trained"):
        m.log_likelihood(taps[0], states)


def test_observation_errors(model):
    states = random_states(3, 8)
    with pytest.raises(ValueError, match="observation has 5 values; the model was trained on 6"):
        model.log_likelihood(np.zeros(5), states)
    with pytest.raises(ValueError, match="NaN or infinite"):
        model.log_likelihood(np.full(6, np.nan), states)
    with pytest.raises(ValueError, match="mapping of variable name"):
        model.log_likelihood(np.zeros(6), np.zeros(3))


def test_training_is_deterministic_and_leaves_torch_global_state_alone():
    states, taps = training_set(np.random.default_rng(0), repeats=1)
    torch_state = torch.random.get_rng_state()
    threads = torch.get_num_threads()
    fits = [
        NeuralGaussianLikelihood(SPACE, hidden_sizes=(5,), max_iterations=30).fit(
            states, taps, np.random.default_rng(seed)
        )
        for seed in (3, 3, 4)
    ]
    assert torch.equal(torch.random.get_rng_state(), torch_state)
    assert torch.get_num_threads() == threads
    for key in ("0.weight", "2.bias"):
        np.testing.assert_array_equal(fits[0]._weights[key], fits[1]._weights[key])
        assert not np.array_equal(fits[0]._weights[key], fits[2]._weights[key])


def test_a_network_trained_on_simulated_taps_is_the_same_whatever_the_thread_setting():
    # appendix B's drift, small: the same cylinder taps simulated and the same network
    # trained with one thread and with two (BLAS and torch) give the same early stop and
    # weights (two-thread products once rounded some taps by 1 ulp, and the stop moved)
    from activetouch.hardware.sim import SimulatedTacTip
    from activetouch.tasks.registry import task_definition

    definition = task_definition("curvature")
    scene, poses = definition.scene()
    protocol = definition.protocol(poses).subset(np.arange(30, 70))
    labels = protocol.labels()
    space = StateSpace(
        [
            DiscreteVariable("object", [0, 1, 2, 3, 4]),
            ContinuousVariable("position", -40.0, 0.0, 0.4),
        ]
    )
    poses = [site.pose for site in protocol.sites]
    torch_threads, fits = torch.get_num_threads(), []
    try:
        for threads in (1, 2):
            torch.set_num_threads(threads)
            with threadpool_limits(threads):
                taps = SimulatedTacTip(scene, rng=0).taps_at(poses, protocol.depth, chunk=1)
                model = NeuralGaussianLikelihood(
                    space, hidden_sizes=(4,), max_iterations=100, patience=3
                )
                fits.append(model.fit(labels, taps[:, 7] - taps[:, 0], np.random.default_rng(0)))
    finally:
        torch.set_num_threads(torch_threads)
    assert fits[0].iterations == fits[1].iterations
    for key, value in fits[0]._weights.items():
        np.testing.assert_array_equal(value, fits[1]._weights[key])


def test_encodings():
    angle = ContinuousVariable("angle", 0.0, 360.0, 10.0, periodic=True)
    space = StateSpace([DiscreteVariable("object", [1, 2, 3]), angle, SPACE["position"]])
    m = NeuralGaussianLikelihood(space, ordinal=["object"])
    x = m.encode({"object": [3.0, 1.0], "angle": [90.0, 180.0], "position": [-1.0, 2.0]})
    np.testing.assert_allclose(
        x, [[0, 0, 1, 2, 1, 0, -1], [1, 0, 0, 0, 0, -1, 2]], atol=1e-12
    )  # one-hot, rank, sin, cos, position
    assert m.n_inputs == 7
    only = NeuralGaussianLikelihood(space, inputs=["angle"])
    assert only.encode({"angle": [0.0], "object": [9.0]}).shape == (1, 2)  # others ignored
    with pytest.raises(ValueError, match="ordinal encoding is for discrete inputs"):
        NeuralGaussianLikelihood(space, ordinal=["angle"])
    with pytest.raises(ValueError, match="needs a validation_fraction > 0"):
        NeuralGaussianLikelihood(space, hidden_sizes=(2, 4), validation_fraction=0.0)


def test_without_validation_trains_one_size_on_everything():
    states, taps = training_set(np.random.default_rng(0), repeats=1)
    m = NeuralGaussianLikelihood(
        SPACE, hidden_sizes=(8,), validation_fraction=0.0, max_iterations=50
    )
    m.fit(states, taps, np.random.default_rng(0))
    assert m.validation_losses == {} and m.hidden_size == 8 and 1 <= m.iterations <= 50


def test_variance_can_be_changed_after_training(model):
    states, z = random_states(4, 11), truth(random_states(1, 12))[0]
    before = model.log_likelihood(z, states)
    mu = model.mean_observation(states)
    model.variance = 0.25
    try:
        np.testing.assert_allclose(model.noise_variance, 0.25 * model._weights["output_half"] ** 2)
        expected = [multivariate_normal(m, np.diag(model.noise_variance)).logpdf(z) for m in mu]
        np.testing.assert_allclose(model.log_likelihood(z, states), expected, rtol=1e-10)
        with pytest.raises(ValueError, match="variance must be > 0"):
            model.variance = 0.0
    finally:
        model.variance = 1.0
    np.testing.assert_array_equal(model.log_likelihood(z, states), before)


def test_drives_a_particle_filter_and_a_kalman_filter(model, tmp_path):
    # B.2's unit variance on six normalised values is a weak likelihood; 1e-3 makes
    # three taps decisive, as 254 values would.
    model.save(tmp_path / "m.pt")
    model = NeuralGaussianLikelihood.load(tmp_path / "m.pt")
    model.variance = 1e-3
    true = {"object": np.array([2.0]), "position": np.array([1.3])}
    rng = np.random.default_rng(9)
    taps = [truth(true)[0] + rng.normal(0, 0.05, 6) for _ in range(3)]
    pf = ParticleFilter(SPACE, model, Translation("position", 0.01, 0.1))
    pf.reset(np.random.default_rng(10))
    kf = KalmanFilter(SPACE, model, Translation("position", 0.01, 0.1), segments=5)
    for i, z in enumerate(taps):
        if i:
            pf.predict(Move({"position": 0.0}))
            kf.predict(Move({"position": 0.0}))
        pf.update(z)
        kf.update(z)
    for s in (pf.summary(), kf.summary()):
        assert s.estimate["object"] == 2.0 and s.probability["object"] > 0.9
        assert abs(s.estimate["position"] - 1.3) < 0.1


def test_blocked_and_prepared_evaluation_equal_the_plain_expansion_bit_for_bit(model):
    states = random_states(1300, 4)  # many blocks of rows
    z = truth(random_states(1, 5))[0]
    h = np.tanh(model.encode(states) @ model._w1 + model._b1)
    c = model._b2 - (z - model._weights["output_mid"]) / model._weights["output_half"]
    sq = np.einsum("ij,ij->i", h @ model._gram, h) + 2 * (h @ (model._w2t @ c)) + c @ c
    plain = -0.5 * np.maximum(sq, 0.0) / model.variance + model._log_norm
    np.testing.assert_array_equal(model.log_likelihood(z, states), plain)
    prepared = model.prepare(states)
    assert set(prepared) == {"object", "position"} and prepared.hidden.shape == (1300, 16)
    np.testing.assert_array_equal(model.log_likelihood(z, prepared), plain)


def test_the_compiled_tanh_gives_the_numpy_evaluations_bits(model, monkeypatch):
    states = random_states(1300, 8)
    z = truth(random_states(1, 9))[0]
    compiled = model.log_likelihood(z, states), model.mean_observation(states)
    monkeypatch.setattr(model, "compiled", False)
    reference = model.log_likelihood(z, states), model.mean_observation(states)
    for a, b in zip(compiled, reference, strict=True):
        assert a.tobytes() == b.tobytes()


def test_the_likelihood_is_the_same_whatever_the_blas_thread_setting(model, tmp_path):
    model.save(tmp_path / "m.pt")
    code = (
        "import sys, numpy as np\n"
        "from activetouch.estimators import NeuralGaussianLikelihood\n"
        f"m = NeuralGaussianLikelihood.load({str(tmp_path / 'm.pt')!r})\n"
        "rng = np.random.default_rng(0)\n"
        "for n in (3000, 20000):  # one-thread blocks; larger blocks under limited_threads\n"
        "    s = {'object': rng.integers(1, 4, n).astype(float),\n"
        "         'position': rng.uniform(-5, 5, n)}\n"
        "    sys.stdout.write(m.log_likelihood(np.full(6, 50.0), s).tobytes().hex())\n"
    )
    out = []
    for threads in ("1", "2"):
        env = {**os.environ, "OPENBLAS_NUM_THREADS": threads}
        run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
        assert run.returncode == 0, run.stderr
        out.append(run.stdout)
    assert out[0] == out[1] and len(out[0]) == 23000 * 16


def test_prepared_states_belong_to_the_weights_they_were_made_with(model, tmp_path):
    prepared = model.prepare(random_states(10, 6))
    model.save(tmp_path / "m.pt")
    other = NeuralGaussianLikelihood.load(tmp_path / "m.pt")
    z = truth(random_states(1, 7))[0]
    np.testing.assert_array_equal(
        other.log_likelihood(z, other.prepare(prepared)), model.log_likelihood(z, prepared)
    )
    with pytest.raises(ValueError, match="prepared by another model"):
        other.log_likelihood(z, prepared)


def test_importing_the_estimators_does_not_import_torch_or_filterpy():
    # torch and filterpy (which imports scipy.stats) each take about a second to import
    code = (
        "import sys, activetouch.estimators as e; "
        "assert 'torch' not in sys.modules and 'filterpy' not in sys.modules; "
        "e.NeuralGaussianLikelihood; assert 'torch' in sys.modules; "
        "assert 'numba' not in sys.modules  # compiled on first evaluation"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_config_is_json():
    m = NeuralGaussianLikelihood(SPACE)
    assert json.loads(json.dumps(m.config()))["space"][0]["values"] == [1.0, 2.0, 3.0]
