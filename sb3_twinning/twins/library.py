"""Monomial libraries of a polynomial closure (paper eq. 25, SINDy-style): which features a twin uses.

A :class:`ClosureModel` names a set of monomials over named closure variables; a polynomial twin adds
``n_outputs`` rows of Σ_j W_ij φ_j to its state equation, so it has ``n_outputs × n_features`` weights,
stored row-major (``w_p[i * n_features + j] = W_ij``). The drone's M1–M5 are instances
(``sb3_twinning.envs.fwmav.closure``).
"""

from __future__ import annotations

from dataclasses import dataclass


def monomial_name(exponents: tuple[int, ...], variables: tuple[str, ...]) -> str:
    """Readable name of a monomial, e.g. ``"A_phi^2"`` or ``"A_phi*u"``.

    :param exponents: one non-negative power per entry of ``variables``.
    :param variables: the variable names.
    """
    parts = [name if p == 1 else f"{name}^{p}" for name, p in zip(variables, exponents, strict=True) if p > 0]
    return "*".join(parts)


@dataclass(frozen=True)
class ClosureModel:
    """One closure model set: a name, its variables and its monomial features.

    :param name: e.g. ``"M3"``.
    :param monomials: exponent tuples over ``variables``, none of them constant.
    :param variables: names of the closure variables, in the order of the exponents.
    :param n_outputs: rows of the state equation the closure adds to (3 for the drone: u̇, ẇ, q̇).
    """

    name: str
    monomials: tuple[tuple[int, ...], ...]
    variables: tuple[str, ...]
    n_outputs: int

    def __post_init__(self) -> None:
        if not self.monomials:
            raise ValueError(f"closure model {self.name!r} needs at least one feature")
        if int(self.n_outputs) != self.n_outputs or self.n_outputs < 1:
            raise ValueError(f"closure model {self.name!r} needs n_outputs >= 1, got {self.n_outputs!r}")
        for mono in self.monomials:
            if len(mono) != len(self.variables) or any(int(p) != p or p < 0 for p in mono) or sum(mono) == 0:
                raise ValueError(
                    f"monomial {mono!r} of model {self.name!r} must give a non-negative integer power "
                    f"to each of {self.variables} and not be constant"
                )
        if len(set(self.monomials)) != len(self.monomials):
            raise ValueError(f"closure model {self.name!r} has duplicate features")

    @property
    def feature_names(self) -> tuple[str, ...]:
        """Monomial names in weight-column order."""
        return tuple(monomial_name(m, self.variables) for m in self.monomials)

    @property
    def n_features(self) -> int:
        """Number of monomials."""
        return len(self.monomials)

    @property
    def n_weights(self) -> int:
        """n_outputs × n_features."""
        return self.n_outputs * len(self.monomials)
