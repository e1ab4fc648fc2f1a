"""State estimators (Bayesian filters) and the models they are composed of.

- :class:`StateEstimator`, :class:`ObservationModel`, :class:`MotionModel`: the ABCs.
- :class:`HistogramFilter`: the BRL grid filter (dissertation Table 3.2).
- :class:`HistogramLikelihood`, :class:`GaussianLikelihood`: discrete observation models,
  and :func:`fit_likelihood_scale` to calibrate their sharpness on held-out taps.
- :class:`Translation`: deterministic (grid) or noisy (particle) translation.
- :class:`ParticleFilter`: the particle filter of appendix B (Table B.1), with
  :func:`~activetouch.estimators.resampling.resample` (filterpy's resamplers).
- :class:`KalmanFilter`: a bank of unscented Kalman filters, one per discrete hypothesis.
- :class:`GaussianMeanLikelihood`, :class:`FunctionGaussianLikelihood`,
  :class:`NeuralGaussianLikelihood`: continuous Gaussian observation models
  (the neural one, appendix B.2, needs torch and is imported on first use).
- :class:`AngleRandomWalk`, :class:`CompositeMotion`: the B.3 motion model's parts.
"""

from typing import TYPE_CHECKING

from activetouch.estimators.angle_walk import AngleRandomWalk
from activetouch.estimators.base import (
    MotionModel,
    ObservationModel,
    StateEstimator,
    check_generator,
    check_observation,
    check_training_set,
)
from activetouch.estimators.calibration import fit_likelihood_scale, marginal_log_loss
from activetouch.estimators.composite_motion import CompositeMotion
from activetouch.estimators.gaussian_likelihood import GaussianLikelihood
from activetouch.estimators.gaussian_mean import FunctionGaussianLikelihood, GaussianMeanLikelihood
from activetouch.estimators.histogram import HistogramFilter
from activetouch.estimators.histogram_likelihood import HistogramLikelihood
from activetouch.estimators.kalman import KalmanFilter
from activetouch.estimators.kld import KLDSampling
from activetouch.estimators.particle import ParticleFilter
from activetouch.estimators.resampling import resample
from activetouch.estimators.translation import Translation

if TYPE_CHECKING:
    from activetouch.estimators.neural import NeuralGaussianLikelihood

__all__ = [
    "AngleRandomWalk",
    "CompositeMotion",
    "FunctionGaussianLikelihood",
    "GaussianLikelihood",
    "GaussianMeanLikelihood",
    "HistogramFilter",
    "HistogramLikelihood",
    "KLDSampling",
    "KalmanFilter",
    "MotionModel",
    "NeuralGaussianLikelihood",
    "ObservationModel",
    "ParticleFilter",
    "StateEstimator",
    "Translation",
    "check_generator",
    "check_observation",
    "check_training_set",
    "fit_likelihood_scale",
    "marginal_log_loss",
    "resample",
]


def __getattr__(name: str):
    # torch takes seconds to import: only code that uses the neural model pays for it.
    if name == "NeuralGaussianLikelihood":
        from activetouch.estimators.neural import NeuralGaussianLikelihood

        return NeuralGaussianLikelihood
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
