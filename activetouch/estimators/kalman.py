"""Kalman filtering of a continuous "where" state, with a bank of filters for a discrete "what"."""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from activetouch.actions import Move
from activetouch.beliefs import AgentState, GaussianBelief, StateSpace
from activetouch.beliefs.mixed_belief import normalise_log_weights
from activetouch.estimators.base import (
    MotionModel,
    StateEstimator,
    check_generator,
    check_observation,
)
from activetouch.estimators.gaussian_mean import GaussianMeanLikelihood
from activetouch.threads import limited_threads

if TYPE_CHECKING:
    from filterpy.kalman import UnscentedKalmanFilter


def _scipy_cholesky() -> Any:
    """The square root filterpy's sigma points use by default (``scipy.linalg.cholesky``)."""
    from scipy.linalg import cholesky

    return cholesky


class KalmanFilter(StateEstimator):
    """A bank of unscented Kalman filters: one per discrete hypothesis, over the continuous state.

    The third member of the Bayesian-filter family of section 3.2, beside
    the histogram and particle filters. Each joint value of the discrete
    variables (e.g. each object id) gets its own unscented Kalman filter
    over the continuous variables (e.g. position, mm), with the observation
    model's :meth:`mean_observation <GaussianMeanLikelihood.mean_observation>`
    as measurement function and its noise variance as the measurement
    covariance. The update is filterpy's ``UnscentedKalmanFilter.update``,
    computed for the whole bank at once in information form (see
    ``reference`` and :meth:`_information_update`). The hypotheses'
    posterior probabilities are updated in log space with each filter's
    innovation log-likelihood ``log N(z; ẑ_k, S_k)``: the multiple-model
    adaptive estimator. (filterpy's ``MMAEFilterBank`` does the same with
    plain likelihoods, which underflow to zero for a 254-value tap.)

    A Kalman filter tracks; it does not search. With a nonlinear
    observation (a tap feels an edge only near it) one Gaussian spread over
    the whole workspace learns little from a tap. ``segments`` splits a
    variable's range into equal parts, each the prior of its own filter (a
    Gaussian-sum filter: every hypothesis times every segment, weighted
    alike at first), so the bank can localise as well as classify.

    For a linear measurement function and the additive Gaussian motion
    models (:class:`Translation`, :class:`AngleRandomWalk`) the unscented
    transform is exact, so each filter is then the exact Kalman filter.

    :meth:`predict` shifts each filter by the motion model's
    :meth:`~activetouch.estimators.MotionModel.transition_moments` and adds
    their variances as process noise; discrete variables do not change.
    The belief is a :class:`~activetouch.beliefs.GaussianBelief`, whose
    summary gives a continuous variable's estimate as the component mean
    with the most mixture mass within ``± resolution / 2`` (for one filter,
    its mean), and that mass as its probability.

    Parameters
    ----------
    space : StateSpace
        At least one continuous variable; any discrete ones form the bank.
    observation_model : GaussianMeanLikelihood
        Mean function and noise variance (e.g. :class:`NeuralGaussianLikelihood`).
    motion_model : MotionModel
        Must implement ``transition_moments`` (additive Gaussian).
    prior_mean : mapping of str to float, optional
        Prior mean per continuous variable; default the middle of its range
        (of its segment).
    prior_variance : mapping of str to float, optional
        Prior variance per continuous variable; default ``width^2 / 12`` for
        the range's (segment's) width, the variance of the uniform prior the
        other filters use. A periodic variable needs one given, or
        ``segments >= 2``: no one Gaussian covers a whole circle.
    segments : int or mapping of str to int
        Number of equal segments each continuous variable's range is split
        into (one for all, or per name); a variable with a prior given
        takes one.
    sigma_points : filterpy sigma points, optional
        Default ``MerweScaledSigmaPoints(d, alpha=1, beta=2, kappa=max(3 - d, 0))``
        (points at ``± sqrt(3)`` standard deviations for ``d = 1``, so the
        nonlinear mean function is probed over the belief's width, not at
        one point).
    reference : bool
        ``False`` (default): every filter's update is filterpy's unscented
        update computed in information form for the whole bank at once
        (:meth:`_information_update`: a ``(2d + 1) x (2d + 1)`` solve per
        filter instead of inverting the ``D x D`` innovation covariance,
        ``D`` the observation's size, 254 for a TacTip tap). ``True`` runs
        one filterpy ``UnscentedKalmanFilter`` per filter (:attr:`filters`),
        the reference implementation the tests and ``benchmarks/kalman.py``
        compare with: the same posterior to rounding, hundreds of times slower.

    Examples
    --------
    >>> from activetouch.beliefs import ContinuousVariable
    >>> from activetouch.estimators import FunctionGaussianLikelihood, Translation
    >>> space = StateSpace([ContinuousVariable("position", -10, 10, resolution=0.5)])
    >>> model = FunctionGaussianLikelihood(lambda s: s["position"][:, None], variance=1.0)
    >>> f = KalmanFilter(space, model, Translation("position", noise_scale=0.1))
    >>> f.update([2.0])

    The prior ``N(0, 20^2 / 12)`` and one reading give the textbook posterior
    ``N(2 P / (P + 1), P / (P + 1))`` with ``P = 33.3``:

    >>> round(f.summary().estimate["position"], 3), round(float(f.belief.covariances[0, 0, 0]), 3)
    (1.942, 0.971)
    """

    def __init__(
        self,
        space: StateSpace,
        observation_model: GaussianMeanLikelihood,
        motion_model: MotionModel,
        prior_mean: Mapping[str, float] | None = None,
        prior_variance: Mapping[str, float] | None = None,
        segments: int | Mapping[str, int] = 1,
        sigma_points: Any = None,
        reference: bool = False,
    ) -> None:
        if not isinstance(observation_model, GaussianMeanLikelihood):
            raise TypeError(
                "a Kalman filter needs a GaussianMeanLikelihood (a mean function and a noise "
                f"variance), got {type(observation_model).__name__}"
            )
        self.space = space
        self.observation_model = observation_model
        self.motion_model = motion_model
        self._continuous = space.continuous
        if not self._continuous:
            raise ValueError("a Kalman filter needs at least one continuous variable")
        d = len(self._continuous)
        self._x0, self._p0 = self._prior(prior_mean or {}, prior_variance or {}, segments)
        discrete = list(itertools.product(*(v.values for v in space.discrete)))
        combos = list(itertools.product(discrete, range(len(self._x0))))
        self._hypotheses = {
            v.name: np.array([c[0][i] for c in combos]) for i, v in enumerate(space.discrete)
        }
        self._segment = [c[1] for c in combos]
        self._n = len(combos)
        if sigma_points is None:
            from filterpy.kalman import MerweScaledSigmaPoints

            sigma_points = MerweScaledSigmaPoints(d, alpha=1.0, beta=2.0, kappa=max(3.0 - d, 0.0))
        self._points = sigma_points
        self.reference = bool(reference)
        self._periodic = [j for j, v in enumerate(self._continuous) if v.periodic]
        self._restart()

    def _prior(
        self,
        mean: Mapping[str, float],
        variance: Mapping[str, float],
        segments: int | Mapping[str, int],
    ) -> tuple[np.ndarray, np.ndarray]:
        """Prior means ``(S, d)`` and covariances ``(S, d, d)``, one per joint segment."""
        names = {v.name for v in self._continuous}
        if not isinstance(segments, Mapping):
            segments = dict.fromkeys(names, segments)
        for what, given in (
            ("prior_mean", mean),
            ("prior_variance", variance),
            ("segments", segments),
        ):
            unknown = set(given) - names
            if unknown:
                raise ValueError(
                    f"{what} names {sorted(unknown)}, which are not continuous variables of "
                    f"the space {sorted(names)}"
                )
        axes = []  # per variable: (segment means, segment variances)
        for v in self._continuous:
            count = int(segments.get(v.name, 1))
            if count < 1:
                raise ValueError(f"segments for {v.name!r} must be >= 1, got {count}")
            if v.name in mean or v.name in variance:
                if count > 1:
                    raise ValueError(
                        f"{v.name!r} has a prior given, so it cannot also be split into segments"
                    )
                if v.periodic and v.name not in variance:
                    raise ValueError(f"periodic variable {v.name!r} needs a prior_variance")
                m = float(mean.get(v.name, (v.low + v.high) / 2))
                axes.append(([m], [float(variance.get(v.name, v.period**2 / 12))]))
                continue
            if v.periodic and count == 1:
                raise ValueError(
                    f"periodic variable {v.name!r} needs a prior_variance or segments >= 2: one "
                    "Gaussian cannot stand for a uniform prior over the whole circle"
                )
            width = v.period / count
            axes.append((list(v.low + width * (np.arange(count) + 0.5)), [width**2 / 12] * count))
        x0 = np.array(list(itertools.product(*(a[0] for a in axes))))
        p0 = np.array([np.diag(p) for p in itertools.product(*(a[1] for a in axes))])
        if not (np.all(np.isfinite(x0)) and np.all(np.isfinite(p0))):
            raise ValueError("prior means and variances must be finite")
        if np.any(np.diagonal(p0, axis1=1, axis2=2) <= 0):
            raise ValueError("prior variances must be > 0")
        return x0, p0

    def _states(self, x: np.ndarray, k: int) -> dict[str, np.ndarray]:
        out = {v.name: np.array([v.wrap(x[j])]) for j, v in enumerate(self._continuous)}
        out.update({name: values[k : k + 1] for name, values in self._hypotheses.items()})
        return out

    def _filter(self, k: int, dim_z: int, noise: np.ndarray) -> UnscentedKalmanFilter:
        # Imported here: filterpy's package imports all of filterpy, scipy.stats included
        # (~1 s), which importing activetouch.estimators should not pay for.
        from filterpy.kalman import UnscentedKalmanFilter

        def hx(x: np.ndarray) -> np.ndarray:
            return self.observation_model.mean_observation(self._states(x, k))[0]

        def fx(x: np.ndarray, dt: float, shift: np.ndarray | None = None) -> np.ndarray:
            return x if shift is None else x + shift

        ukf = UnscentedKalmanFilter(
            dim_x=len(self._continuous),
            dim_z=dim_z,
            dt=1.0,
            hx=hx,
            fx=fx,
            points=self._points,
            x_mean_fn=self._state_mean if self._periodic else None,
            residual_x=self._residual if self._periodic else None,
        )
        ukf.x = self._x0[self._segment[k]].copy()
        ukf.P = self._p0[self._segment[k]].copy()
        ukf.R = np.diag(noise)
        ukf.Q = np.zeros_like(ukf.P)
        return ukf

    def _state_mean(self, sigmas: np.ndarray, weights: np.ndarray) -> np.ndarray:
        x = weights @ sigmas
        for j in self._periodic:
            v = self._continuous[j]
            theta = 2 * np.pi * (sigmas[:, j] - v.low) / v.period
            angle = np.arctan2(weights @ np.sin(theta), weights @ np.cos(theta))
            x[j] = v.wrap(v.low + angle * v.period / (2 * np.pi))
        return x

    def _residual(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        d = np.subtract(a, b)
        for j in self._periodic:
            d[..., j] = self._continuous[j].difference(a[..., j], b[..., j])
        return d

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Return every filter to the prior and the hypotheses to equal probability."""
        check_generator(rng, type(self).__name__)
        self._restart()

    def _restart(self) -> None:
        probe = self.observation_model.mean_observation(self._states(self._x0[0], 0))
        self._dim_z = dim_z = probe.shape[1]
        noise = np.broadcast_to(self.observation_model.noise_variance, (dim_z,)).astype(float)
        if not np.all(noise > 0):
            raise ValueError("the observation model's noise variances must all be > 0")
        self._noise = noise
        segment = np.asarray(self._segment)
        self._x = self._x0[segment].copy()
        self._P = self._p0[segment].copy()
        self.filters = (
            [self._filter(k, dim_z, noise) for k in range(self._n)] if self.reference else []
        )
        self._log_w = np.full(self._n, -np.log(self._n))
        self._steps = 0

    def predict(self, action: Move) -> None:
        mean, variance = self.motion_model.transition_moments(action)
        names = [v.name for v in self._continuous]
        unknown = (set(mean) | set(variance)) - set(names)
        if unknown:
            raise ValueError(
                f"the motion model moves {sorted(unknown)}, which are not continuous variables "
                f"of the filter's state {names}"
            )
        shift = np.array([mean.get(n, 0.0) for n in names])
        q = np.diag([variance.get(n, 0.0) for n in names])
        if self.reference:
            for ukf in self.filters:
                ukf.Q = q
                ukf.predict(shift=shift)
                self._wrap(ukf)
            return
        # The unscented transform of x -> x + shift is exact: the mean moves by the
        # shift and the covariance is unchanged, before the process noise is added.
        self._x = self._x + shift
        for j in self._periodic:
            self._x[:, j] = self._continuous[j].wrap(self._x[:, j])
        self._P = self._P + q

    def update(self, observation: Any) -> None:
        """Update every filter with one observation and the hypotheses with their innovations.

        Raises ``ValueError`` for an observation with NaN or infinite values,
        or of the wrong size.
        """
        z = check_observation(observation).reshape(-1)
        if z.size != self._dim_z:
            raise ValueError(f"observation has {z.size} values; the filter expects {self._dim_z}")
        # One BLAS thread: the products are small (a second thread spinning for a busy core
        # made filterpy's 254 x 254 inverses 30 times slower under load), and the last
        # digits of an inverse then do not depend on the environment's thread setting.
        with limited_threads(1):
            if self.reference:
                ll = np.empty(self._n)
                for k, ukf in enumerate(self.filters):
                    # filterpy's update reuses the sigma points its predict propagated, which
                    # leave out the process noise Q (and are unset before any predict); points
                    # redrawn from the predicted (x, P) make the update exact for linear models.
                    ukf.sigmas_f = self._points.sigma_points(ukf.x, ukf.P)
                    ukf.update(z)
                    self._wrap(ukf)
                    ll[k] = ukf.log_likelihood
            else:
                ll = self._information_update(z)
        self._log_w = normalise_log_weights(self._log_w + ll, "after this observation")
        self._steps += 1

    def _sigma_points(self) -> np.ndarray:
        """Every filter's sigma points from its ``(x, P)``, shape ``(n, 2d + 1, d)``."""
        from filterpy.kalman import MerweScaledSigmaPoints

        points = self._points
        if type(points) is MerweScaledSigmaPoints and points.sqrt is _scipy_cholesky():
            # filterpy's formula for all filters at once: x, then x + and x - each row
            # of the upper Cholesky factor U of (d + lambda) P (the columns of U').
            d = self._x.shape[1]
            lam = points.alpha**2 * (d + points.kappa) - d
            rows = np.swapaxes(np.linalg.cholesky((lam + d) * self._P), 1, 2)
            x = self._x[:, None, :]
            return np.concatenate([x, x + rows, x - rows], axis=1)
        return np.stack([points.sigma_points(x, p) for x, p in zip(self._x, self._P, strict=True)])

    def _information_update(self, z: np.ndarray) -> np.ndarray:
        """Every filter's UKF update in information form; returns the innovation log-likelihoods.

        The same posterior as filterpy's ``UnscentedKalmanFilter.update``
        (``tests/estimators/test_kalman.py`` checks it to 1e-9), without the
        ``D x D`` innovation covariance ``S = Y' C Y + R``: with the sigma
        points' deviations ``X`` (``m x d``, ``m = 2d + 1``) and their
        predicted observations' deviations ``Y`` (``m x D``) from the means,
        ``C = diag(Wc)`` and ``A = C^-1 + Y R^-1 Y'`` (``m x m``), the
        Woodbury identity gives

        - ``x+ = x + X' A^-1 Y R^-1 (z - z^)``,
        - ``P+ = P - X' C X + X' A^-1 X`` (``X' C X = P`` for the usual sigma
          points, so this does not lose ``P+`` to cancellation as
          ``P - K S K'`` does once a tap is informative),
        - ``log N(z; z^, S)`` from ``log det S = log det R + log|det C| +
          log|det A|`` and ``y' S^-1 y = y' R^-1 y - r' A^-1 r``, ``r = Y R^-1 y``.

        So a tap costs ``O(n m^2 D)`` for ``n`` filters, not ``O(n D^3)``.
        Sigma points of zero covariance weight drop out of ``S`` and are left out.
        """
        n = self._x.shape[0]
        sigmas = self._sigma_points()
        m = sigmas.shape[1]
        states = {
            v.name: v.wrap(sigmas[:, :, j].reshape(-1)) for j, v in enumerate(self._continuous)
        }
        states.update({k: np.repeat(v, m) for k, v in self._hypotheses.items()})
        h = np.asarray(self.observation_model.mean_observation(states), dtype=float)
        h = h.reshape(n, m, self._dim_z)
        wm, wc = self._points.Wm, self._points.Wc
        z_hat = np.einsum("m,nmD->nD", wm, h)
        keep = wc != 0
        scale = 1.0 / np.sqrt(self._noise)
        y = (h[:, keep] - z_hat[:, None, :]) * scale  # whitened: R^-1/2 Y'
        dx = self._residual(sigmas[:, keep], self._x[:, None, :])
        c = wc[keep]
        innovation = (z - z_hat) * scale
        a = np.einsum("nmD,npD->nmp", y, y)
        a[:, np.arange(c.size), np.arange(c.size)] += 1.0 / c
        r = np.einsum("nmD,nD->nm", y, innovation)
        solved = np.linalg.solve(a, np.concatenate([r[:, :, None], dx], axis=2))
        a_r, a_dx = solved[:, :, 0], solved[:, :, 1:]
        self._x = self._x + np.einsum("nmd,nm->nd", dx, a_r)
        for j in self._periodic:
            self._x[:, j] = self._continuous[j].wrap(self._x[:, j])
        spread = np.einsum("nmd,m,nme->nde", dx, c, dx)
        self._P = self._P - spread + np.einsum("nmd,nme->nde", dx, a_dx)
        _, log_det_a = np.linalg.slogdet(a)
        log_det = np.sum(np.log(self._noise)) + np.sum(np.log(np.abs(c))) + log_det_a
        mahalanobis = np.einsum("nD,nD->n", innovation, innovation) - np.einsum("nm,nm->n", r, a_r)
        return -0.5 * (self._dim_z * np.log(2 * np.pi) + log_det + mahalanobis)

    def _wrap(self, ukf: UnscentedKalmanFilter) -> None:
        for j in self._periodic:
            ukf.x[j] = self._continuous[j].wrap(ukf.x[j])

    @property
    def belief(self) -> GaussianBelief:
        """The current mixture: each filter's mean and covariance, weighted by its hypothesis."""
        return GaussianBelief(
            self.space,
            self._hypotheses,
            np.stack([f.x for f in self.filters]) if self.reference else self._x.copy(),
            np.stack([f.P for f in self.filters]) if self.reference else self._P.copy(),
            self._log_w,
        )

    def summary(self) -> AgentState:
        return self.belief.summary(self._steps)
