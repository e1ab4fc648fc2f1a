"""The neural-network (arcsine) covariance of GPML, as a GPyTorch kernel (section 3.7.7)."""

from __future__ import annotations

import numpy as np
import torch
from gpytorch.kernels import Kernel


class NeuralNetworkKernel(Kernel):
    """Williams' neural-network covariance, GPML's ``covNN``, on unit-cube inputs.

    The dissertation's Bayesian optimisers use "either a squared-exponential
    or neural network prior covariance function" (section 3.7.7). This is
    the covariance of a one-hidden-layer network with infinitely many erf
    units (Williams 1998; Rasmussen & Williams 2006, eq. 4.29), written as
    GPML writes it:

    ``k(x, z) = asin(a(x) . a(z) / sqrt((1 + |a(x)|^2) (1 + |a(z)|^2)))``,

    with ``a(x) = (1, 2 x_1 - 1, ..., 2 x_d - 1) / ell``: each input is
    centred on the box (unit cube to [-1, 1]) and given a bias entry, and
    ``ell`` (``d + 1`` lengthscales, bias first) is the inverse spread of
    the hidden units' weights. Functions it favours are sums of sigmoids:
    flat regions and steps, which a stationary kernel models only with one
    short lengthscale everywhere. The kernel is not stationary; there is no
    output scale (``k < pi / 2``), like this library's SE and Matern kernels
    in standardised units.

    Parameters
    ----------
    input_dims : int
        ``d``, the input dimension (>= 1); the kernel has ``d + 1``
        lengthscales, shape (1, d + 1).
    **kwargs
        Passed to ``gpytorch.kernels.Kernel`` (``lengthscale_prior``, ...).

    Examples
    --------
    >>> k = NeuralNetworkKernel(input_dims=2)
    >>> k.lengthscale = torch.ones(1, 3)
    >>> x = torch.tensor([[0.5, 0.5], [1.0, 1.0]], dtype=torch.float64)
    >>> # a(centre) = (1, 0, 0): asin(1 / 2); a(corner) = (1, 1, 1): asin(3 / 4)
    >>> bool(torch.allclose(k(x, x).diagonal(), torch.asin(torch.tensor([0.5, 0.75]).double())))
    True
    """

    has_lengthscale = True

    def __init__(self, input_dims: int, **kwargs) -> None:
        if int(input_dims) < 1:
            raise ValueError(f"input_dims must be >= 1, got {input_dims}")
        if "ard_num_dims" in kwargs:
            raise ValueError("give input_dims (d), not ard_num_dims (the bias has a lengthscale)")
        super().__init__(**kwargs)
        self.input_dims = int(input_dims)
        # GPyTorch's ard_num_dims would have to equal d; the bias needs one more lengthscale
        self.raw_lengthscale = torch.nn.Parameter(
            torch.zeros(*self.batch_shape, 1, self.input_dims + 1)
        )

    def forward(
        self, x1: torch.Tensor, x2: torch.Tensor, diag: bool = False, **params
    ) -> torch.Tensor:
        if x1.shape[-1] != self.input_dims or x2.shape[-1] != self.input_dims:
            raise ValueError(
                f"inputs have {x1.shape[-1]} and {x2.shape[-1]} dimensions; "
                f"this kernel expects {self.input_dims}"
            )
        a1, a2 = self._features(x1), self._features(x2)
        n1 = 1.0 + (a1 * a1).sum(-1)
        n2 = 1.0 + (a2 * a2).sum(-1)
        if diag:
            return torch.asin((a1 * a2).sum(-1) / torch.sqrt(n1 * n2))
        dot = a1 @ a2.transpose(-1, -2)
        return torch.asin(dot / torch.sqrt(n1.unsqueeze(-1) * n2.unsqueeze(-2)))

    def _features(self, x: torch.Tensor) -> torch.Tensor:
        bias = torch.ones_like(x[..., :1])
        return torch.cat([bias, 2.0 * x - 1.0], dim=-1) / self.lengthscale


def neural_network_features(u: np.ndarray, lengthscale: np.ndarray) -> np.ndarray:
    """``a(u)`` of :class:`NeuralNetworkKernel` in NumPy: points (m, d) to features (m, d + 1)."""
    u = np.asarray(u, dtype=float)
    return np.hstack([np.ones((u.shape[0], 1)), 2.0 * u - 1.0]) / lengthscale
