"""The GP's settings: kernel and noise choices, their validation, the fitted hyperparameters.

:class:`_Settings` checks the constructor arguments of
:class:`~uamcts.models.gp.GPModel` (and the settings of a saved file);
:func:`_latent_kernel` builds the scikit-learn kernel they describe. The choices
and their reasons are in ``docs/model.md``, "Choices the paper leaves open".
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass, fields
from typing import Any, Final

import numpy as np
from sklearn.gaussian_process.kernels import (
    ConstantKernel,
    DotProduct,
    Kernel,
    RationalQuadratic,
    WhiteKernel,
)

from uamcts._params import check_fields, setting
from uamcts._validation import check_real

__all__ = ["JITTER", "KERNELS", "NOISE_MODES", "GPHyperparameters"]

KERNELS: Final[tuple[str, ...]] = ("dotproduct+rq", "c*dotproduct+c*rq")
"""Kernel names: the paper's DotProduct + RationalQuadratic, and the same with amplitudes."""

NOISE_MODES: Final[tuple[str, ...]] = ("white", "fixed", "none")
"""Noise models: fitted WhiteKernel, known fixed variance, jitter only (paper-literal)."""

JITTER: Final[float] = 1e-10
"""Value added to the diagonal of the training kernel matrix (scikit-learn's default ``alpha``)."""

_MAX_SEED: Final[int] = 2**32 - 1
_MAX_RESTARTS: Final[int] = 1000


def _quoted(names: Sequence[str]) -> str:
    return ", ".join(repr(n) for n in names)


def _check_choice(name: str, value: Any, choices: Sequence[str]) -> str:
    if not isinstance(value, str):
        raise TypeError(f"{name} must be one of {_quoted(choices)}, got {value!r}")
    if value not in choices:
        raise ValueError(f"{name} must be one of {_quoted(choices)}, got {value!r}")
    return value


def _check_bool(name: str, value: Any) -> bool:
    if not isinstance(value, bool | np.bool_):
        raise TypeError(f"{name} must be a bool (True or False), got {value!r}")
    return bool(value)


@dataclass(frozen=True)
class _Settings:
    """The GP's settings, each checked on construction (the ranges declared here)."""

    kernel: str
    noise: str
    noise_level: float = setting(low=0.0, low_open=True)
    noise_bounds: tuple[float, float] = setting()
    normalize_y: bool = setting()
    n_restarts_optimizer: int = setting(integer=True, low=0, high=_MAX_RESTARTS)
    random_state: int = setting(integer=True, low=0, high=_MAX_SEED)
    scale_features: bool = setting()
    include_noise: bool = setting()

    def __post_init__(self) -> None:
        object.__setattr__(self, "kernel", _check_choice("kernel", self.kernel, KERNELS))
        object.__setattr__(self, "noise", _check_choice("noise", self.noise, NOISE_MODES))
        check_fields(self, store=True)
        bounds = self.noise_bounds
        if isinstance(bounds, str | bytes) or not isinstance(bounds, Sequence):
            raise TypeError(
                f"noise_bounds must be a pair (low, high) with 0 < low < high, got {bounds!r}"
            )
        if len(bounds) != 2:
            raise ValueError(
                "noise_bounds must be a pair (low, high) with 0 < low < high, "
                f"got {len(bounds)} value(s): {bounds!r}"
            )
        low = check_real("noise_bounds[0]", bounds[0], low=0.0, low_open=True)
        high = check_real("noise_bounds[1]", bounds[1], low=low, low_open=True)
        object.__setattr__(self, "noise_bounds", (low, high))
        if self.noise == "white" and not low <= self.noise_level <= high:
            raise ValueError(
                f"noise_level must be in noise_bounds [{low:g}, {high:g}] when noise='white' "
                f"(it is the optimizer's starting value), got {self.noise_level!r}"
            )
        for name in ("normalize_y", "scale_features", "include_noise"):
            object.__setattr__(self, name, _check_bool(name, getattr(self, name)))

    def to_json(self) -> dict[str, Any]:
        return {**asdict(self), "noise_bounds": list(self.noise_bounds)}


_SETTING_NAMES: Final[tuple[str, ...]] = tuple(f.name for f in fields(_Settings))


# ------------------------------------------------------------- hyperparameters


@dataclass(frozen=True)
class GPHyperparameters:
    """Fitted kernel hyperparameters, in the model's scaled feature / normalised target space.

    The kernel is ``a_dp * (sigma_0^2 + z.z') + a_rq * (1 + |z - z'|^2 / (2 alpha l^2))^(-alpha)``
    (DotProduct + RationalQuadratic) plus, for ``noise="white"``, ``white_noise``
    on the diagonal. ``dot_amplitude`` and ``rq_amplitude`` are 1 for the kernel
    ``"dotproduct+rq"``; ``white_noise`` is 0 unless ``noise="white"``.
    """

    sigma_0: float
    length_scale: float
    rq_alpha: float
    dot_amplitude: float = 1.0
    rq_amplitude: float = 1.0
    white_noise: float = 0.0

    def to_json(self, kernel: str, noise: str) -> dict[str, float]:
        return {k: float(getattr(self, k)) for k in _hyper_keys(kernel, noise)}


def _hyper_keys(kernel: str, noise: str) -> tuple[str, ...]:
    keys: tuple[str, ...] = ("sigma_0", "length_scale", "rq_alpha")
    if kernel == "c*dotproduct+c*rq":
        keys += ("dot_amplitude", "rq_amplitude")
    if noise == "white":
        keys += ("white_noise",)
    return keys


def _latent_kernel(kernel: str, hp: GPHyperparameters | None) -> Kernel:
    """The scikit-learn kernel without noise, with ``hp`` values or the defaults (all 1)."""
    h = hp if hp is not None else GPHyperparameters(1.0, 1.0, 1.0)
    dp = DotProduct(sigma_0=h.sigma_0)
    rq = RationalQuadratic(length_scale=h.length_scale, alpha=h.rq_alpha)
    if kernel == "c*dotproduct+c*rq":
        return ConstantKernel(h.dot_amplitude) * dp + ConstantKernel(h.rq_amplitude) * rq
    return dp + rq


def _kernel_leaves(kernel: Kernel) -> Iterator[Kernel]:
    if hasattr(kernel, "k1") and hasattr(kernel, "k2"):
        yield from _kernel_leaves(kernel.k1)
        yield from _kernel_leaves(kernel.k2)
    else:
        yield kernel


def _extract_hyperparameters(kernel: Kernel, kernel_name: str) -> GPHyperparameters:
    leaves = list(_kernel_leaves(kernel))
    dps = [k for k in leaves if isinstance(k, DotProduct)]
    rqs = [k for k in leaves if isinstance(k, RationalQuadratic)]
    consts = [k for k in leaves if isinstance(k, ConstantKernel)]
    whites = [k for k in leaves if isinstance(k, WhiteKernel)]
    if len(dps) != 1 or len(rqs) != 1 or len(whites) > 1:
        raise RuntimeError(f"unexpected fitted kernel structure: {kernel}")
    amps = (1.0, 1.0)
    if kernel_name == "c*dotproduct+c*rq":
        if len(consts) != 2:
            raise RuntimeError(f"unexpected fitted kernel structure: {kernel}")
        amps = (float(consts[0].constant_value), float(consts[1].constant_value))
    return GPHyperparameters(
        sigma_0=float(dps[0].sigma_0),
        length_scale=float(rqs[0].length_scale),
        rq_alpha=float(rqs[0].alpha),
        dot_amplitude=amps[0],
        rq_amplitude=amps[1],
        white_noise=float(whites[0].noise_level) if whites else 0.0,
    )
