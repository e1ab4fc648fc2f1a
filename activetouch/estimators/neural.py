"""Neural Gaussian observation model of appendix B.2 and B.3 (needs torch)."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from os import PathLike
from typing import Any

import numpy as np
import torch

from activetouch.beliefs import ContinuousVariable, DiscreteVariable, StateSpace
from activetouch.estimators.base import States, check_observation
from activetouch.estimators.gaussian_mean import GaussianMeanLikelihood
from activetouch.threads import limited_threads

FORMAT = "activetouch.NeuralGaussianLikelihood"
VERSION = 1


def _variable_to_dict(v: DiscreteVariable | ContinuousVariable) -> dict[str, Any]:
    if isinstance(v, DiscreteVariable):
        return {"kind": "discrete", "name": v.name, "values": v.values.tolist()}
    return {
        "kind": "continuous",
        "name": v.name,
        "low": v.low,
        "high": v.high,
        "resolution": v.resolution,
        "periodic": v.periodic,
    }


def _variable_from_dict(d: Mapping[str, Any]) -> DiscreteVariable | ContinuousVariable:
    if d["kind"] == "discrete":
        return DiscreteVariable(d["name"], d["values"])
    return ContinuousVariable(d["name"], d["low"], d["high"], d["resolution"], d["periodic"])


_SERIAL_GEMM = 65536 * 4
"""OpenBLAS runs a matrix product on one thread when ``m n k`` is at most this."""

_SERIAL_GEMV = 2304 * 4
"""... and a matrix-vector product when ``m n`` is below this (OpenBLAS 0.3's defaults)."""


def _block_rows(width: int, depth: int) -> int:
    """Rows per block so that ``(rows, depth) @ (depth, width)`` runs on one BLAS thread.

    Blocks this small keep every product of the likelihood on one thread
    whatever ``OPENBLAS_NUM_THREADS`` says: its values then do not depend on
    the thread setting (a two-thread product rounds differently), and no
    thread is woken for a product of microseconds, which on busy cores costs
    ten times the product (docs/benchmarks.md).
    """
    return max(8, min(_SERIAL_GEMM // (width * depth), (_SERIAL_GEMV - 1) // width))


class PreparedStates(Mapping):
    """States with the per-state work of a :class:`NeuralGaussianLikelihood` done ahead.

    Made by :meth:`NeuralGaussianLikelihood.prepare`: a read-only mapping
    of the input variables' ``(n,)`` arrays, plus ``hidden`` (``(n, H)``
    activations) and ``quadratic`` (``h G h'``, ``(n,)``).
    """

    def __init__(
        self,
        states: dict[str, np.ndarray],
        hidden: np.ndarray,
        quadratic: np.ndarray,
        weights: dict[str, np.ndarray],
    ) -> None:
        for a in (*states.values(), hidden, quadratic):
            a.setflags(write=False)
        self._states, self.hidden, self.quadratic, self.weights = states, hidden, quadratic, weights

    def __getitem__(self, name: str) -> np.ndarray:
        return self._states[name]

    def __iter__(self):
        return iter(self._states)

    def __len__(self) -> int:
        return len(self._states)


def _min_max(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre and half-range per column, mapping the column's range onto [-1, 1].

    A constant column gets half-range 1, so it maps to 0 instead of dividing by zero.
    """
    lo, hi = a.min(axis=0), a.max(axis=0)
    half = (hi - lo) / 2
    return (hi + lo) / 2, np.where(half > 0, half, 1.0)


class NeuralGaussianLikelihood(GaussianMeanLikelihood):
    """An MLP predicts the mean observation; an isotropic Gaussian surrounds it (appendix B.2).

    ``p(z | x) = N(ẑ; f(x̂), variance * I)``, where ``x̂`` is the encoded state
    and ``ẑ`` the observation, both min-max normalised to ``[-1, 1]`` with the
    training set's ranges, and ``f`` a one-hidden-layer tanh network
    (6-50-254 for B.2's five cylinders x position -> 127 pins x 2 mean
    displacements; 3-100-254 for B.3's angle x position). In observation
    units this is a Gaussian with diagonal covariance
    ``variance * half_range^2`` (:attr:`noise_variance`), and that is the
    density :meth:`log_likelihood` returns.

    State encoding, per input variable:

    - a :class:`~activetouch.beliefs.DiscreteVariable`: one-hot (categorical,
      as in B.2), plus its value's rank as one more input if the variable is
      listed in ``ordinal`` (B.2's hindsight: cylinders are ordered by
      curvature);
    - a periodic :class:`~activetouch.beliefs.ContinuousVariable`: its sine
      and cosine (B.3);
    - any other continuous variable: its value.

    Training (:meth:`fit`) follows B.2: the taps are split into a training
    and a held-out validation set; for every candidate hidden size a network
    is trained with early stopping on the validation loss; the size with the
    lowest validation loss wins, and a fresh network of that size is then
    retrained on all the taps for the number of iterations that was best on
    validation. The optimiser is full-batch L-BFGS with a strong-Wolfe line
    search (torch), the closest modern relative of the scaled conjugate
    gradient the dissertation used (both are full-batch quasi-second-order
    methods); the loss is the mean squared error on normalised outputs,
    i.e. the negative log-likelihood of the model up to constants. Training
    runs in float64 on one torch thread (restored afterwards), so it is
    deterministic given the Generator.

    Evaluation does not use torch: the trained weights are copied into
    numpy, and :meth:`log_likelihood` evaluates the squared distance
    ``||f(x̂) - ẑ||^2`` from the hidden activations ``h`` as
    ``h G h' + 2 h W'(b - ẑ) + ||b - ẑ||^2`` with ``G = W'W`` precomputed,
    which costs ``O(n H^2)`` instead of ``O(n H D)`` for ``n`` states.

    Parameters
    ----------
    space : StateSpace
        The state variables (their kinds and ranges set the encoding).
    inputs : sequence of str, optional
        The variables the observation depends on; all of ``space`` by default.
    ordinal : sequence of str
        Discrete inputs that also get an ordinal input.
    hidden_sizes : sequence of int
        Candidate hidden-layer sizes, selected on the validation set.
    variance : float
        Variance of the isotropic Gaussian in normalised output units (1 in B.2).
    validation_fraction : float
        Fraction of taps held out for early stopping and selection, in
        ``[0, 1)``; 0 trains one size on all taps for ``max_iterations``.
    max_iterations : int
        Most L-BFGS iterations per training run.
    check_every : int
        L-BFGS iterations between validation checks.
    patience : int
        Validation checks without improvement before stopping.

    Examples
    --------
    >>> from activetouch.beliefs import ContinuousVariable, StateSpace
    >>> space = StateSpace([ContinuousVariable("position", -1.0, 1.0, resolution=0.1)])
    >>> x = np.linspace(-1, 1, 41)
    >>> taps = np.stack([np.sin(2 * x), x**2], axis=1)
    >>> model = NeuralGaussianLikelihood(space, hidden_sizes=(8,), max_iterations=300)
    >>> model = model.fit({"position": x}, taps, np.random.default_rng(0))
    >>> model.mean_observation({"position": np.array([0.5])}).round(2)
    array([[0.84, 0.25]])
    """

    compiled = True
    """Evaluate ``tanh(x W1 + b1)`` with the compiled kernel of
    :mod:`activetouch.estimators.kernels.tanh` (NumPy's bits, faster); ``False``
    evaluates it with ``np.tanh`` (the reference path of ``benchmarks/particle.py``)."""

    def __init__(
        self,
        space: StateSpace,
        inputs: Sequence[str] | None = None,
        ordinal: Sequence[str] = (),
        hidden_sizes: Sequence[int] = (50,),
        variance: float = 1.0,
        validation_fraction: float = 0.2,
        max_iterations: int = 2000,
        check_every: int = 10,
        patience: int = 30,
    ) -> None:
        names = list(space.names if inputs is None else inputs)
        if not names or len(set(names)) != len(names):
            raise ValueError(f"inputs must be distinct variables of the space, got {names}")
        self.space = StateSpace([space[n] for n in names])
        self.ordinal = tuple(ordinal)
        for name in self.ordinal:
            if not isinstance(self.space[name], DiscreteVariable):
                raise ValueError(f"ordinal encoding is for discrete inputs; {name!r} is not one")
        self.hidden_sizes = tuple(int(h) for h in hidden_sizes)
        if not self.hidden_sizes or min(self.hidden_sizes) < 1:
            raise ValueError(f"hidden_sizes must be positive integers, got {hidden_sizes}")
        if not 0.0 <= validation_fraction < 1.0:
            raise ValueError(f"validation_fraction must be in [0, 1), got {validation_fraction}")
        if validation_fraction == 0 and len(self.hidden_sizes) > 1:
            raise ValueError("choosing among hidden sizes needs a validation_fraction > 0")
        if min(max_iterations, check_every, patience) < 1:
            raise ValueError("max_iterations, check_every and patience must be >= 1")
        self._weights: dict[str, np.ndarray] | None = None
        self.variance = variance
        self.validation_fraction = float(validation_fraction)
        self.max_iterations = int(max_iterations)
        self.check_every = int(check_every)
        self.patience = int(patience)
        self.n_inputs = sum(self._width(v) for v in self.space)
        self.hidden_size: int | None = None
        self.n_outputs: int | None = None
        self.validation_losses: dict[int, float] = {}
        self.iterations: int | None = None

    # -- encoding ----------------------------------------------------------
    def _width(self, v: DiscreteVariable | ContinuousVariable) -> int:
        if isinstance(v, DiscreteVariable):
            return v.values.size + (v.name in self.ordinal)
        return 2 if v.periodic else 1

    def encode(self, states: States) -> np.ndarray:
        """The network's inputs before normalisation, shape ``(n, n_inputs)``.

        Raises ``ValueError`` if an input variable is missing, arrays differ
        in length, or values are non-finite or not allowed.
        """
        arrays, n = [], None
        for v in self.space:
            if v.name not in states:
                raise ValueError(
                    f"states have no variable {v.name!r}; the model's inputs are "
                    f"{list(self.space.names)}"
                )
            x = np.asarray(states[v.name], dtype=float)
            n = x.size if n is None else n
            if x.shape != (n,):
                raise ValueError(
                    f"states[{v.name!r}] has shape {x.shape}; expected ({n},) like the others"
                )
            if not np.isfinite(x).all():
                raise ValueError(f"states[{v.name!r}] contains NaN or infinite values")
            arrays.append(x)
        # one array filled in place: the columns of each variable's encoding, in turn
        n_states = arrays[0].size
        out = np.zeros((n_states, self.n_inputs))
        rows, col = np.arange(n_states), 0
        for v, x in zip(self.space, arrays, strict=True):
            if isinstance(v, DiscreteVariable):
                idx = np.searchsorted(v.values, x)
                np.minimum(idx, v.values.size - 1, out=idx)
                if not (v.values[idx] == x).all():
                    v.index_of(x)  # raises, naming the values
                out[rows, col + idx] = 1.0
                col += v.values.size
                if v.name in self.ordinal:
                    out[:, col] = idx
                    col += 1
            elif v.periodic:
                theta = 2 * np.pi * (x - v.low) / v.period
                # contiguous, as NumPy's vectorised sin and cos need (strided output takes libm's)
                out[:, col] = np.sin(theta)
                out[:, col + 1] = np.cos(theta)
                col += 2
            else:
                out[:, col] = x
                col += 1
        return out

    # -- training ----------------------------------------------------------
    def fit(
        self, states: States, observations: Any, rng: np.random.Generator
    ) -> NeuralGaussianLikelihood:
        """Train on taps: ``states`` (``(n,)`` per input variable) and ``observations`` (n, ...).

        Parameters
        ----------
        states : mapping of str to array_like
            The state of every training tap (task units).
        observations : array_like, shape (n, ...)
            The taps (e.g. mean pin displacements, pixels), flattened to ``D`` values each.
        rng : numpy.random.Generator
            Draws the validation split and the networks' initial weights.

        Returns
        -------
        NeuralGaussianLikelihood
            ``self``, with :attr:`hidden_size`, :attr:`validation_losses` (per
            candidate size) and :attr:`iterations` set.
        """
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        y = np.asarray(observations, dtype=float)
        if y.ndim < 2 or y.shape[0] == 0 or y[0].size == 0:
            raise ValueError(
                f"observations must have shape (n, ...) with n > 0 taps, got {y.shape}"
            )
        y = y.reshape(y.shape[0], -1)
        if not np.all(np.isfinite(y)):
            raise ValueError("training observations contain NaN or infinite values")
        x = self.encode(states)
        if x.shape[0] != y.shape[0]:
            raise ValueError(
                f"the states describe {x.shape[0]} taps but there are {y.shape[0]} observations"
            )
        in_mid, in_half = _min_max(x)
        out_mid, out_half = _min_max(y)
        xn, yn = (x - in_mid) / in_half, (y - out_mid) / out_half
        with limited_threads(1):  # small full-batch problems: faster, and bit-reproducible
            if self.validation_fraction > 0:
                hidden, iterations = self._select(xn, yn, rng)
            else:
                self.validation_losses = {}
                hidden, iterations = self.hidden_sizes[0], self.max_iterations
            net, iterations, _ = self._train(xn, yn, hidden, self._seed(rng), iterations)
        self.hidden_size, self.iterations = hidden, iterations
        params = {k: v.detach().numpy().copy() for k, v in net.state_dict().items()}
        params.update(
            input_mid=in_mid, input_half=in_half, output_mid=out_mid, output_half=out_half
        )
        self._set_weights(params)
        return self

    def _select(self, x: np.ndarray, y: np.ndarray, rng: np.random.Generator) -> tuple[int, int]:
        n = x.shape[0]
        n_val = max(1, round(self.validation_fraction * n))
        if n - n_val < 1:
            raise ValueError(
                f"{n} tap(s) are too few to hold out a validation set; need at least 2"
            )
        order = rng.permutation(n)
        val, train = order[:n_val], order[n_val:]
        best: tuple[float, int, int] | None = None
        self.validation_losses = {}
        for hidden in self.hidden_sizes:
            _, iterations, loss = self._train(
                x[train], y[train], hidden, self._seed(rng), self.max_iterations, x[val], y[val]
            )
            self.validation_losses[hidden] = loss
            if best is None or loss < best[0]:
                best = (loss, hidden, iterations)
        return best[1], best[2]

    @staticmethod
    def _seed(rng: np.random.Generator) -> int:
        return int(rng.integers(2**62))

    def _train(
        self,
        x: np.ndarray,
        y: np.ndarray,
        hidden: int,
        seed: int,
        iterations: int,
        x_val: np.ndarray | None = None,
        y_val: np.ndarray | None = None,
    ) -> tuple[torch.nn.Sequential, int, float]:
        """Train one network; with validation data, stop early and keep the best weights.

        Returns the network, the iterations it was trained for (the best
        ones with validation data) and its final (validation) loss.
        """
        net = self._network(x.shape[1], hidden, y.shape[1])
        generator = torch.Generator().manual_seed(seed)
        for layer in (net[0], net[2]):
            torch.nn.init.xavier_uniform_(layer.weight, gain=5 / 3, generator=generator)
            torch.nn.init.zeros_(layer.bias)
        xt, yt = torch.from_numpy(x), torch.from_numpy(y)
        opt = torch.optim.LBFGS(
            net.parameters(),
            lr=1.0,
            max_iter=self.check_every,
            history_size=20,
            tolerance_grad=1e-12,
            tolerance_change=1e-15,
            line_search_fn="strong_wolfe",
        )

        def closure() -> torch.Tensor:
            opt.zero_grad()
            loss = torch.mean((net(xt) - yt) ** 2)
            loss.backward()
            return loss

        def loss_on(a: np.ndarray, b: np.ndarray) -> float:
            with torch.no_grad():
                return float(torch.mean((net(torch.from_numpy(a)) - torch.from_numpy(b)) ** 2))

        state = opt.state[net[0].weight]
        done, best, stale = 0, (math.inf, 0, None), 0
        while done < iterations:
            opt.param_groups[0]["max_iter"] = min(self.check_every, iterations - done)
            opt.step(closure)
            progress = state["n_iter"] - done
            done = state["n_iter"]
            if x_val is None:
                if progress == 0:  # converged: the tolerances stopped L-BFGS
                    break
                continue
            loss = loss_on(x_val, y_val)
            if loss < best[0]:
                best, stale = (loss, done, {k: v.clone() for k, v in net.state_dict().items()}), 0
            else:
                stale += 1
            if stale >= self.patience or progress == 0:
                break
        if x_val is None:
            return net, max(done, 1), loss_on(x, y)
        if best[2] is None:
            raise RuntimeError("training diverged: the validation loss was never finite")
        net.load_state_dict(best[2])
        return net, max(best[1], 1), best[0]

    @staticmethod
    def _network(n_in: int, hidden: int, n_out: int) -> torch.nn.Sequential:
        # skip_init: torch's default initialisation would draw from the global RNG.
        def linear(a: int, b: int) -> torch.nn.Linear:
            return torch.nn.utils.skip_init(torch.nn.Linear, a, b, dtype=torch.float64)

        return torch.nn.Sequential(linear(n_in, hidden), torch.nn.Tanh(), linear(hidden, n_out))

    # -- evaluation --------------------------------------------------------
    def _set_weights(self, params: Mapping[str, np.ndarray]) -> None:
        self._weights = {k: np.asarray(v, dtype=float) for k, v in params.items()}
        w1, b1 = self._weights["0.weight"], self._weights["0.bias"]
        w2, b2 = self._weights["2.weight"], self._weights["2.bias"]
        in_mid, in_half = self._weights["input_mid"], self._weights["input_half"]
        # Input normalisation folded into the first layer: W (x - m) / s = (W / s) x - (W / s) m.
        self._w1 = (w1 / in_half).T.copy()
        self._b1 = b1 - self._w1.T @ in_mid
        self._w2t = w2.T.copy()
        self._b2 = b2
        self._gram = w2.T @ w2
        self.hidden_size = w1.shape[0]
        self.n_outputs = w2.shape[0]
        self.variance = self._variance  # derives the noise in observation units

    @property
    def variance(self) -> float:
        """Variance of the isotropic Gaussian in normalised output units.

        It may be changed after training, to widen or narrow the likelihood
        without retraining the mean.
        """
        return self._variance

    @variance.setter
    def variance(self, value: float) -> None:
        value = float(value)
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"variance must be > 0, got {value}")
        self._variance = value
        if self._weights is not None:
            self._noise_variance = value * self._weights["output_half"] ** 2
            self._log_norm = -0.5 * np.sum(np.log(2 * np.pi * self._noise_variance))

    def _require_fit(self) -> None:
        if self._weights is None:
            raise RuntimeError("NeuralGaussianLikelihood is not trained; call fit() or load()")

    def _hidden(self, states: States) -> np.ndarray:
        self._require_fit()
        h = self.encode(states) @ self._w1
        if not self.compiled:
            return np.tanh(h + self._b1)
        from activetouch.estimators.kernels.tanh import add_tanh

        add_tanh(h, self._b1)
        return h

    def mean_observation(self, states: States) -> np.ndarray:
        """Predicted mean observation of each state, ``(n, D)`` in observation units."""
        mu = self._hidden(states) @ self._w2t + self._b2
        return mu * self._weights["output_half"] + self._weights["output_mid"]

    @property
    def noise_variance(self) -> np.ndarray:
        """``variance * half_range^2`` per observation value, shape ``(D,)``."""
        self._require_fit()
        return self._noise_variance

    def prepare(self, states: States) -> PreparedStates:
        """The states with their hidden activations ``h`` and ``h G h'`` computed once.

        :meth:`log_likelihood` of a :class:`PreparedStates` then costs one
        ``(n, H)`` matrix-vector product per observation instead of the
        ``O(n H^2)`` evaluation, with the same result to the last bit (a
        particle filter's fixed prior: :class:`~activetouch.estimators.ParticleFilter`
        ``fixed_prior``). It holds ``n x (H + 1)`` floats (8 MB for 20,000
        states and H = 50) and belongs to these weights: after a new
        :meth:`fit` or :meth:`load` it is refused.
        """
        self._require_fit()
        checked = {v.name: np.asarray(states[v.name], dtype=float) for v in self.space}
        hidden, quadratic = self._hidden_and_quadratic(checked)
        return PreparedStates(checked, hidden, quadratic, self._weights)

    def _hidden_and_quadratic(self, states: States) -> tuple[np.ndarray, np.ndarray]:
        """``h = tanh(x W1 + b1)`` and ``h G h'`` per state, in blocks of rows.

        Each row's values do not depend on the blocking (row ``i`` of a
        product is computed from row ``i`` alone), so the result equals the
        unblocked one-thread evaluation bit for bit; the blocks are sized by
        :func:`_block_rows`, so it is the same whatever the BLAS thread setting.
        """
        x = self.encode(states)
        if self.hidden_size is None:
            raise RuntimeError("the model is not fitted: call fit() or load() first")
        n, width = x.shape[0], self.hidden_size
        rows = _block_rows(width, max(width, x.shape[1]))
        hidden = np.empty((n, width))
        quadratic = np.empty(n)
        if self.compiled:
            from activetouch.estimators.kernels.tanh import add_tanh
        for start in range(0, n, rows):
            h = hidden[start : start + rows]
            np.matmul(x[start : start + rows], self._w1, out=h)
            if self.compiled:
                add_tanh(h, self._b1)  # the same bits as the two lines below
            else:
                h += self._b1
                np.tanh(h, out=h)
            quadratic[start : start + rows] = np.einsum("ij,ij->i", h @ self._gram, h)
        return hidden, quadratic

    def _linear_term(self, hidden: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``hidden @ v`` in one-thread blocks (see :func:`_block_rows`)."""
        rows = _block_rows(hidden.shape[1], 1)
        out = np.empty(hidden.shape[0])
        for start in range(0, hidden.shape[0], rows):
            np.matmul(hidden[start : start + rows], v, out=out[start : start + rows])
        return out

    def log_likelihood(self, observation: Any, states: Any = None) -> np.ndarray:
        """Gaussian log density of one observation under each of ``n`` states, shape ``(n,)``.

        ``states`` is a mapping of ``(n,)`` arrays per input variable, or
        the :class:`PreparedStates` of :meth:`prepare` (faster, same values).
        """
        self._require_fit()
        if not isinstance(states, Mapping):
            raise ValueError(
                "NeuralGaussianLikelihood is continuous: pass the states as a mapping of "
                f"variable name to (n,) arrays, got {type(states).__name__}"
            )
        z = check_observation(observation).reshape(-1)
        if z.size != self.n_outputs:
            raise ValueError(
                f"observation has {z.size} values; the model was trained on {self.n_outputs}"
            )
        c = self._b2 - (z - self._weights["output_mid"]) / self._weights["output_half"]
        if isinstance(states, PreparedStates):
            if states.weights is not self._weights:
                raise ValueError(
                    "these PreparedStates were prepared by another model (or before this one "
                    "was refitted or loaded): prepare() them again"
                )
            h, quadratic = states.hidden, states.quadratic
        else:
            h, quadratic = self._hidden_and_quadratic(states)
        sq = quadratic + 2 * self._linear_term(h, self._w2t @ c) + c @ c
        # The expansion can dip a few ulps below zero when the fit is near perfect.
        return -0.5 * np.maximum(sq, 0.0) / self.variance + self._log_norm

    # -- persistence -------------------------------------------------------
    def config(self) -> dict[str, Any]:
        """The JSON-serialisable description of the model (everything but the weights)."""
        return {
            "space": [_variable_to_dict(v) for v in self.space],
            "ordinal": list(self.ordinal),
            "hidden_size": self.hidden_size,
            "n_inputs": self.n_inputs,
            "n_outputs": self.n_outputs,
            "variance": self.variance,
            "validation_fraction": self.validation_fraction,
            "max_iterations": self.max_iterations,
            "check_every": self.check_every,
            "patience": self.patience,
            "iterations": self.iterations,
            "validation_losses": {str(k): v for k, v in self.validation_losses.items()},
        }

    def save(self, path: str | PathLike) -> None:
        """Write the model to ``path`` with ``torch.save``: tensors and a JSON config only."""
        self._require_fit()
        torch.save(
            {
                "format": FORMAT,
                "version": VERSION,
                "config": json.dumps(self.config()),
                "weights": {k: torch.from_numpy(v) for k, v in self._weights.items()},
            },
            path,
        )

    @classmethod
    def load(
        cls, path: str | PathLike, space: StateSpace | None = None
    ) -> NeuralGaussianLikelihood:
        """Read a model written by :meth:`save` (``torch.load(weights_only=True)``).

        Parameters
        ----------
        path : path-like
            The model file.
        space : StateSpace, optional
            If given, every input variable of the model must equal the
            variable of the same name in ``space`` (same kind, values,
            range and periodicity), so a model of another task is refused.

        Raises
        ------
        ValueError
            If the file is not such a model, its weights do not match the
            architecture its config describes, or its variables do not
            match ``space``.
        """
        try:
            payload = torch.load(path, weights_only=True)
        except Exception as exc:
            raise ValueError(f"{path}: not a readable torch file ({exc})") from exc
        if not isinstance(payload, dict) or payload.get("format") != FORMAT:
            raise ValueError(
                f"{path}: not a NeuralGaussianLikelihood model file (its 'format' entry is "
                f"missing or is not {FORMAT!r})"
            )
        if payload.get("version") != VERSION:
            raise ValueError(
                f"{path}: format version {payload.get('version')}; this code reads {VERSION}"
            )
        try:
            config = json.loads(payload["config"])
            saved_space = StateSpace(_variable_from_dict(d) for d in config["space"])
            model = cls(
                saved_space,
                ordinal=config["ordinal"],
                hidden_sizes=(config["hidden_size"],),
                variance=config["variance"],
                validation_fraction=config["validation_fraction"],
                max_iterations=config["max_iterations"],
                check_every=config["check_every"],
                patience=config["patience"],
            )
            h, n_in, n_out = config["hidden_size"], config["n_inputs"], config["n_outputs"]
        except (KeyError, TypeError, json.JSONDecodeError) as exc:
            raise ValueError(
                f"{path}: the model's config is incomplete or invalid ({exc!r})"
            ) from exc
        if n_in != model.n_inputs:
            raise ValueError(
                f"{path}: the config describes {n_in} inputs but its variables encode to "
                f"{model.n_inputs}"
            )
        if space is not None:
            for v in saved_space:
                if v.name not in space.names or space[v.name] != v:
                    other = space[v.name] if v.name in space.names else "nothing"
                    raise ValueError(
                        f"{path}: the model was trained on {v}, but the state space has {other}"
                    )
        weights = {k: t.numpy() for k, t in payload.get("weights", {}).items()}
        expected = {
            "0.weight": (h, n_in),
            "0.bias": (h,),
            "2.weight": (n_out, h),
            "2.bias": (n_out,),
            "input_mid": (n_in,),
            "input_half": (n_in,),
            "output_mid": (n_out,),
            "output_half": (n_out,),
        }
        found = {k: tuple(v.shape) for k, v in weights.items()}
        if found != expected:
            raise ValueError(
                f"{path}: the weights {found} do not match the {n_in}-{h}-{n_out} network "
                f"its config describes (expected {expected})"
            )
        model._set_weights(weights)
        model.iterations = config["iterations"]
        model.validation_losses = {int(k): v for k, v in config["validation_losses"].items()}
        return model

    def __repr__(self) -> str:
        arch = f"{self.n_inputs}-{self.hidden_size or '?'}-{self.n_outputs or '?'}"
        return f"NeuralGaussianLikelihood({arch} over {self.space!r})"
