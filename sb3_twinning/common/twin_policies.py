"""The policies a twin evaluates and differentiates, in numpy: eq. (6) and any squashed MLP actor.

SB3's DDPG/TD3 actor is ``mu = Sequential(Linear, act, …, Linear, Tanh)`` (``create_mlp`` with
``squash_output=True``) followed by ``unscale_action``: a = a_min + (tanh(z_L) + 1)/2 (a_max − a_min) with
z_{l+1} = W_l h_l + b_l, h_0 = e, h_l = act(z_l); SAC's deterministic action (tanh of the mean) is the same
function of its ``latent_pi`` and ``mu`` layers. With no hidden layer it is exactly eq. (6)
(:class:`LinearTanhPolicy`, the drone's fast path); otherwise a :class:`SquashedMLP`, whose parameters are
stored flat in the order of ``torch.nn.utils.parameters_to_vector`` (W_0 row-major, b_0, W_1, b_1, …), so
copying to and from the actor is one vector (:mod:`sb3_twinning.common.conversion`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class LinearTanhPolicy:
    """The policy of eq. (6): a = (tanh(W e + b) + 1) / 2 · (a_max − a_min) + a_min.

    Identical to SB3's ``Actor`` with ``net_arch=[]`` followed by ``unscale_action``.

    :param weight: W, shape (action_dim, obs_dim).
    :param bias: b, shape (action_dim,).
    :param low: a_min, shape (action_dim,).
    :param high: a_max, shape (action_dim,).
    """

    weight: np.ndarray
    bias: np.ndarray
    low: np.ndarray
    high: np.ndarray

    def __post_init__(self) -> None:
        self.weight = np.array(self.weight, dtype=np.float64)
        self.bias = np.array(self.bias, dtype=np.float64).reshape(-1)
        self.low = np.array(self.low, dtype=np.float64).reshape(-1)
        self.high = np.array(self.high, dtype=np.float64).reshape(-1)
        da = self.bias.shape[0]
        if (
            self.weight.ndim != 2
            or self.weight.shape[0] != da
            or self.low.shape != (da,)
            or self.high.shape != (da,)
        ):
            raise ValueError(
                f"inconsistent policy shapes: W {self.weight.shape}, b {self.bias.shape}, "
                f"low {self.low.shape}, high {self.high.shape}"
            )

    @property
    def params(self) -> np.ndarray:
        """w_a = [vec(W), b] as one flat vector."""
        return np.concatenate([self.weight.ravel(), self.bias])

    def with_params(self, params: np.ndarray) -> LinearTanhPolicy:
        """A copy with w_a replaced.

        :param params: flat vector as returned by :attr:`params`.
        """
        n_w = self.weight.size
        return LinearTanhPolicy(params[:n_w].reshape(self.weight.shape), params[n_w:], self.low, self.high)

    def __call__(self, e: np.ndarray) -> np.ndarray:
        """π(e), vectorised over leading axes of ``e`` (shape (..., obs_dim)).

        :param e: tracking error(s).
        """
        pre = np.asarray(e) @ self.weight.T + self.bias
        return 0.5 * (np.tanh(pre) + 1.0) * (self.high - self.low) + self.low


#: Hidden activations the twin's compiled kernels implement, by name → code (``integrator._activate``).
ACTIVATIONS: dict[str, int] = {"Identity": 0, "ReLU": 1, "Tanh": 2, "LeakyReLU": 3, "ELU": 4}


def _activate(z: np.ndarray, code: int) -> np.ndarray:
    if code == 1:
        return np.maximum(z, 0.0)
    if code == 2:
        return np.tanh(z)
    if code == 3:
        return np.where(z > 0, z, 0.01 * z)
    if code == 4:
        return np.where(z > 0, z, np.expm1(np.minimum(z, 0.0)))
    return z


@dataclass
class SquashedMLP:
    """A squashed MLP actor: sizes (obs_dim, h_1, …, action_dim), one hidden activation, flat parameters.

    :param sizes: layer widths, input first, action dimension last (two entries = eq. 6).
    :param activation: hidden activation, a key of :data:`ACTIVATIONS` (SB3's ``activation_fn`` name).
    :param flat_params: W_0, b_0, W_1, b_1, … concatenated (see the module docstring).
    :param low: a_min, shape (action_dim,).
    :param high: a_max, shape (action_dim,).
    """

    sizes: tuple[int, ...]
    activation: str
    flat_params: np.ndarray
    low: np.ndarray
    high: np.ndarray

    def __post_init__(self) -> None:
        self.sizes = tuple(int(s) for s in self.sizes)
        if len(self.sizes) < 2 or min(self.sizes) < 1:
            raise ValueError(f"SquashedMLP needs >= 2 positive layer sizes, got {self.sizes}")
        if self.activation not in ACTIVATIONS:
            raise ValueError(
                f"the twin implements the hidden activations {sorted(ACTIVATIONS)}, got {self.activation!r}"
            )
        self.flat_params = np.array(self.flat_params, dtype=np.float64).reshape(-1)
        self.low = np.array(self.low, dtype=np.float64).reshape(-1)
        self.high = np.array(self.high, dtype=np.float64).reshape(-1)
        if self.flat_params.size != self.n_params(self.sizes):
            raise ValueError(
                f"an MLP of sizes {self.sizes} has {self.n_params(self.sizes)} parameters, got "
                f"{self.flat_params.size}"
            )
        if self.low.shape != (self.sizes[-1],) or self.high.shape != (self.sizes[-1],):
            raise ValueError(
                f"action bounds must have {self.sizes[-1]} entries, got {self.low} / {self.high}"
            )

    @staticmethod
    def n_params(sizes: tuple[int, ...]) -> int:
        """Number of weights and biases of an MLP with these layer sizes.

        :param sizes: layer widths.
        """
        return int(sum(n_out * (n_in + 1) for n_in, n_out in zip(sizes[:-1], sizes[1:], strict=True)))

    @property
    def activation_code(self) -> int:
        """The compiled kernels' code of :attr:`activation`."""
        return ACTIVATIONS[self.activation]

    @property
    def params(self) -> np.ndarray:
        """w_a as one flat vector (a copy)."""
        return self.flat_params.copy()

    def with_params(self, params: np.ndarray) -> SquashedMLP:
        """A copy with w_a replaced.

        :param params: flat vector as returned by :attr:`params`.
        """
        return SquashedMLP(self.sizes, self.activation, params, self.low, self.high)

    def layers(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """(W_l, b_l) of every layer, views into the flat parameters."""
        out, start = [], 0
        for n_in, n_out in zip(self.sizes[:-1], self.sizes[1:], strict=True):
            weight = self.flat_params[start : start + n_out * n_in].reshape(n_out, n_in)
            start += n_out * n_in
            out.append((weight, self.flat_params[start : start + n_out]))
            start += n_out
        return out

    def __call__(self, e: np.ndarray) -> np.ndarray:
        """π(e), vectorised over leading axes of ``e`` (shape (..., obs_dim)).

        :param e: observation(s).
        """
        h = np.asarray(e, dtype=np.float64)
        layers = self.layers()
        for i, (weight, bias) in enumerate(layers):
            h = h @ weight.T + bias
            if i < len(layers) - 1:
                h = _activate(h, self.activation_code)
        return 0.5 * (np.tanh(h) + 1.0) * (self.high - self.low) + self.low


#: A policy a twin evaluates and optimises: eq. (6), or any squashed MLP actor.
TwinPolicy = LinearTanhPolicy | SquashedMLP
