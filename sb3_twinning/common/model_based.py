"""Options of the model-based branch beyond the paper's update (Algorithm 1 steps 5–6 and the referee's twin
costs), drone- and algorithm-free.

The paper optimises J_a (eq. 13): −Σ_k r_k over one H-step twin episode from the twin's start state(s),
n_mb ADAM steps per real episode. :class:`ModelBasedConfig` adds, each an option (the paper's update is
``ModelBasedConfig()``, what ``FWMAV-v0`` recommends):

- ``starts="replay"``: the twin's episodes start from ``n_starts`` states drawn from the replay buffer D_R
  (the states the real system visited, hundreds of them), not only from the assimilation episodes' starts;
- ``terminal_value=True``: J = −(1/B) Σ_b [Σ_{k<H} γ^k r_k + γ^H Q(e_H, π(e_H))], the model-free critic's value
  of the state where the twin episode stops (SVG(H)/MAAC-style): a short horizon then does not end in the
  local optima of a truncated sum; its gradient seeds the twin's adjoint at the horizon and adds
  ∂Q/∂a ∂π/∂w_a there (:class:`CriticTerminalValue`);
- ``horizon``: H of the update (None: the twin's);
- ``guard=True``: an update is kept only if the twin's undiscounted cost over ``guard_horizon`` steps (None:
  the real episode's length, else the twin's horizon) from ``n_starts`` states drawn afresh from D_R, without
  a terminal value, is not higher after it than before. The terminal value is the critic's, and the
  model-based actor can climb the critic's errors at e_H while the twin, run for a whole episode, sees the
  cost rise (Pendulum-v1, fitted reward: a swung-up actor went −98 → −996 in one update, the twin predicting
  1 154 against the real 1 179);
- ``referee_starts="replay"``: the referee's twin costs J_live and J_idle (switch and clone, §3.4) are
  measured from states drawn afresh from D_R, which the model-based actor was not optimised on (the paper:
  the twin's own start states, on which the model-based actor is optimised, so a clone can lock the
  model-free actor onto a model-based one that is better only there).

:mod:`sb3_twinning.callbacks` gets the objective of an update or of the referee from the algorithm
(``model_based_objective``); a twin optimises it if it :attr:`~sb3_twinning.common.twin.DigitalTwin.supports_objectives`.
"""

from __future__ import annotations

import copy
import math
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
import torch as th
from torch import nn

from sb3_twinning.common.conversion import actor_layers
from sb3_twinning.common.validation import is_integer

#: Where the twin's episodes of an update (or of the referee's costs) start.
STARTS = ("twin", "replay")


@dataclass(frozen=True)
class ModelBasedConfig:
    """The model-based branch's options (module docstring); the defaults are the paper's update.

    :param starts: ``"twin"`` (the twin's own start states: the paper) or ``"replay"`` (``n_starts`` states
        of the replay buffer, drawn afresh every update).
    :param n_starts: B, start states drawn from the replay buffer.
    :param horizon: H of the update's twin episodes; None: the twin's horizon.
    :param terminal_value: add the model-free critic's γ^H Q(e_H, π(e_H)) (once the model-free branch has
        trained; before, the critic knows nothing).
    :param discount: γ of the update's sum; None: the algorithm's ``gamma`` with a terminal value, else 1 (the
        paper's undiscounted J_a).
    :param referee_starts: ``"twin"`` (the paper) or ``"replay"``: the referee's J_live and J_idle from
        ``n_starts`` states of the replay buffer the update did not draw.
    :param guard: keep an update only if the twin's cost over ``guard_horizon`` steps does not rise.
    :param guard_horizon: steps of the guard's twin episodes; None: the real episode's length (the twin's
        horizon if unknown).
    """

    starts: str = "twin"
    n_starts: int = 64
    horizon: int | None = None
    terminal_value: bool = False
    discount: float | None = None
    referee_starts: str = "twin"
    guard: bool = False
    guard_horizon: int | None = None

    def __post_init__(self) -> None:
        for name in ("starts", "referee_starts"):
            if getattr(self, name) not in STARTS:
                raise ValueError(f"model_based.{name} must be one of {STARTS}, got {getattr(self, name)!r}")
        if not is_integer(self.n_starts) or self.n_starts < 1:
            raise ValueError(f"model_based.n_starts must be an integer >= 1, got {self.n_starts!r}")
        if self.horizon is not None and (not is_integer(self.horizon) or self.horizon < 1):
            raise ValueError(f"model_based.horizon must be an integer >= 1 or None, got {self.horizon!r}")
        for name in ("terminal_value", "guard"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"model_based.{name} must be true or false, got {getattr(self, name)!r}")
        if self.guard_horizon is not None and (not is_integer(self.guard_horizon) or self.guard_horizon < 1):
            raise ValueError(
                f"model_based.guard_horizon must be an integer >= 1 or None, got {self.guard_horizon!r}"
            )
        if self.discount is not None and not (
            isinstance(self.discount, int | float)
            and not isinstance(self.discount, bool)
            and math.isfinite(self.discount)
            and 0.0 < self.discount <= 1.0
        ):
            raise ValueError(f"model_based.discount must be in (0, 1] or None, got {self.discount!r}")

    @classmethod
    def of(cls, value: ModelBasedConfig | dict[str, Any] | None) -> ModelBasedConfig:
        """The configuration an RT algorithm's ``model_based`` argument means.

        :param value: a configuration, a dict of its fields (as a YAML file gives them), or None (the paper's).
        :raises ValueError: naming an unknown field.
        """
        if isinstance(value, ModelBasedConfig):
            return value
        fields = dict(value or {})
        unknown = sorted(set(fields) - set(asdict(cls())))
        if unknown:
            raise ValueError(f"model_based has no option {unknown}; known: {sorted(asdict(cls()))}")
        return cls(**fields)

    @property
    def is_papers(self) -> bool:
        """Every option at the paper's value: the update is :meth:`DigitalTwin.optimize_policy` on J_a."""
        return self == ModelBasedConfig()

    def with_(self, **fields: Any) -> ModelBasedConfig:
        """A copy with ``fields`` replaced.

        :param fields: fields of the configuration.
        """
        return replace(self, **fields)


def replay_observations(buffer: Any, n: int, rng: np.random.Generator) -> np.ndarray | None:
    """``n`` observations drawn uniformly (with replacement) from an SB3 replay buffer, or None if it is empty.

    :param buffer: SB3's ``ReplayBuffer`` (one env).
    :param n: how many.
    :param rng: the generator that draws them.
    """
    size = buffer.buffer_size if buffer.full else buffer.pos
    if size == 0:
        return None
    index = rng.integers(0, size, n)
    return np.asarray(buffer.observations[index, 0], dtype=np.float64)


class CriticTerminalValue:
    """V(e; w_a) = Q(e, π_w(e)): the model-free critic's first Q-network at the deterministic action of the
    model-based actor with weights w_a (a scratch copy of the actor, so the live modules are untouched).

    :param critic: SB3's ``ContinuousCritic`` (``q1_forward``).
    :param actor: the actor whose architecture the weights w_a fill (TD3's or SAC's).
    :param act: ``act(actor, observation, deterministic)`` of the policy (a SAC actor acts with its mean).
    """

    def __init__(self, critic: nn.Module, actor: nn.Module, act: Any) -> None:
        self.critic = critic
        self.actor = copy.deepcopy(actor)
        self.actor.requires_grad_(True)
        linears, _ = actor_layers(self.actor)
        self.parameters = [p for layer in linears for p in (layer.weight, layer.bias)]
        self.act = act
        device = self.parameters[0].device
        self.device, self.dtype = device, self.parameters[0].dtype

    def __call__(
        self, e: np.ndarray, params: np.ndarray, weights: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """V_b and the gradients of Σ_b weights_b V_b in e (B, d) and in w_a (the twin's flat order).

        :param e: the policy's inputs at the end states, (B, d).
        :param params: w_a in the order of :func:`~sb3_twinning.common.conversion.actor_to_policy`.
        :param weights: a weight per state, (B,).
        """
        with th.no_grad():
            nn.utils.vector_to_parameters(
                th.as_tensor(params, dtype=self.dtype, device=self.device), self.parameters
            )
        observation = th.as_tensor(e, dtype=self.dtype, device=self.device).requires_grad_(True)
        action = self.act(self.actor, observation, True)
        values = self.critic.q1_forward(observation, action).squeeze(-1)
        total = (th.as_tensor(weights, dtype=self.dtype, device=self.device) * values).sum()
        grads = th.autograd.grad(total, [observation, *self.parameters])
        flat = th.cat([g.reshape(-1) for g in grads[1:]])
        as_numpy = (values.detach(), grads[0], flat)
        return tuple(t.cpu().numpy().astype(np.float64) for t in as_numpy)  # type: ignore[return-value]
