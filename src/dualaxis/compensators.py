"""Cross-coupling compensators ``d = C_c(.)`` acting on the contour error ``eps``.

Each compensator is a small frozen description of its *structure* (settings that are
not tuned) plus a flat parameter vector; a population of candidates is a ``(B, P)``
array of those vectors. The control law (Eq. 3) adds ``C_x d`` to the X drive and
``-C_y d`` to the Y drive.

Kinds
-----
``none``
    ``d = 0`` (the paper's Case 1). No parameters.
``pid``
    Koren's cross-coupling controller, a PID on ``eps``:
    ``d = kp eps + ki int(eps) + kd D(eps)``. Parameters ``(kp, ki, kd)``.
``neural``
    The paper's 2-H-1 network (Eqs. 8-9; H = 3 gives the paper's 10 weights). Inputs
    ``v = (eps, D(eps))`` with ``D`` a filtered derivative, hidden activation
    ``psi(t) = lam tanh(beta t / 2)`` (Eq. 9 rewritten), linear output::

        d = sum_j w2_j [psi(w1_j . v + b) - psi(b)]

    The scalar ``b`` is the paper's bias weight; subtracting ``psi(b)`` makes
    ``C_c(0) = 0`` by construction, and since ``psi`` is globally Lipschitz with
    constant ``lam beta / 2`` the gain bound ``|d| <= gamma_c ||v||`` holds with
    ``gamma_c = (lam beta / 2) ||W2||_2 ||W1||_2`` for every ``b``.
    Parameters: ``W1`` row-major (H x 2), then ``W2`` (H), then ``b``.

The derivative ``D`` used by ``pid`` and ``neural`` is the same backward-Euler filtered
derivative as the axis PID (see :mod:`dualaxis.controllers`), with its own ``N``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import DesignError

__all__ = [
    "KINDS",
    "Compensator",
    "NeuralCompensator",
    "NoCompensator",
    "PIDCompensator",
    "make_compensator",
]


def _check_filter(n: float) -> None:
    if not isinstance(n, int | float) or math.isnan(n) or n <= 0:
        raise DesignError(
            f"compensator derivative filter N must be positive (rad/s) or inf, got {n!r}"
        )


@dataclass(frozen=True)
class Compensator:
    """Base class: the structure of a compensator. Subclasses fix ``kind``."""

    kind = "none"

    @property
    def param_names(self) -> tuple[str, ...]:
        return ()

    @property
    def n_params(self) -> int:
        return len(self.param_names)

    @property
    def filter_time(self) -> float:
        """Time constant ``1/N`` (s) of the derivative input; 0 for an ideal derivative."""
        n = getattr(self, "derivative_filter", math.inf)
        return 0.0 if math.isinf(n) else 1.0 / n

    def check_params(self, params: np.ndarray, what: str = "compensator parameters") -> np.ndarray:
        """Validate and return a ``(B, P)`` float array."""
        p = np.asarray(params, dtype=float)
        if p.ndim == 1:
            p = p[None, :]
        if p.ndim != 2 or p.shape[1] != self.n_params:
            raise DesignError(
                f"{what}: a {self.kind!r} compensator takes {self.n_params} parameters "
                f"({', '.join(self.param_names) or 'none'}), got shape {p.shape}"
            )
        if not np.all(np.isfinite(p)):
            raise DesignError(f"{what} contain a non-finite value (NaN or inf)")
        return p

    def gain_bound(self, params: np.ndarray) -> np.ndarray:
        """``gamma_c`` per candidate (``(B,)`` array): a bound ``|d| <= gamma_c ||v||`` on the
        static map from the compensator's input vector ``v`` to its output ``d``."""
        p = self.check_params(params)
        return np.zeros(p.shape[0])

    def as_dict(self, params: np.ndarray | None = None) -> dict:
        return {"kind": self.kind}


@dataclass(frozen=True)
class NoCompensator(Compensator):
    """No cross-coupling: ``d = 0``."""

    kind = "none"


@dataclass(frozen=True)
class PIDCompensator(Compensator):
    """Koren's cross-coupling PID on the contour error.

    Parameters
    ----------
    derivative_filter
        ``N`` (rad/s) of its derivative term; ``inf`` (default) is the ideal derivative
        as in the paper's Case 4, realised as a backward difference.
    """

    derivative_filter: float = math.inf
    kind = "pid"

    def __post_init__(self) -> None:
        _check_filter(self.derivative_filter)

    @property
    def param_names(self) -> tuple[str, ...]:
        return ("kp", "ki", "kd")

    def gain_bound(self, params: np.ndarray) -> np.ndarray:
        """Static bound from ``v = (eps, I eps, D eps)``: ``|d| <= ||(kp, ki, kd)||_2 ||v||``.

        The compensator is linear, so :mod:`dualaxis.stability` also uses its exact
        H-infinity norm from ``eps`` (infinite with integral action)."""
        p = self.check_params(params)
        return np.linalg.norm(p, axis=1)

    def as_dict(self, params: np.ndarray | None = None) -> dict:
        out: dict = {"kind": self.kind}
        if not math.isinf(self.derivative_filter):
            out["N"] = self.derivative_filter
        if params is not None:
            out.update(dict(zip(self.param_names, map(float, np.ravel(params)), strict=True)))
        return out


@dataclass(frozen=True)
class NeuralCompensator(Compensator):
    """The paper's neural decoupling compensator, a 2-``hidden``-1 network.

    Parameters
    ----------
    hidden
        Number of hidden neurons (3 in the paper).
    lam, beta
        Shape of the activation ``psi(t) = lam (1 - exp(-beta t)) / (1 + exp(-beta t))``;
        its slope is at most ``lam beta / 2``. Defaults ``lam = 1, beta = 2`` give ``tanh``.
    derivative_filter
        ``N`` (rad/s) of the filtered derivative that forms the second input. Default
        100 rad/s: a real contour-error derivative needs a filter, and a finite ``N``
        keeps the gain from ``eps`` to ``v`` (and so the paper's g1-g3) finite.
    """

    hidden: int = 3
    lam: float = 1.0
    beta: float = 2.0
    derivative_filter: float = 100.0
    kind = "neural"

    def __post_init__(self) -> None:
        if not isinstance(self.hidden, int) or isinstance(self.hidden, bool) or self.hidden < 1:
            raise DesignError(f"neural compensator needs hidden >= 1 neurons, got {self.hidden!r}")
        for name in ("lam", "beta"):
            v = getattr(self, name)
            if not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
                raise DesignError(
                    f"neural compensator {name} must be positive and finite, got {v!r}"
                )
        _check_filter(self.derivative_filter)

    @property
    def param_names(self) -> tuple[str, ...]:
        h = self.hidden
        w1 = tuple(f"w1_{i}{j}" for i in range(1, h + 1) for j in (1, 2))
        w2 = tuple(f"w2_{i}" for i in range(1, h + 1))
        return (*w1, *w2, "bias")

    @property
    def slope(self) -> float:
        """Maximum slope ``lam beta / 2`` of the hidden activation."""
        return self.lam * self.beta / 2.0

    def unpack(self, params: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Split ``(B, P)`` parameters into ``W1 (B, H, 2)``, ``W2 (B, H)``, ``bias (B,)``."""
        p = self.check_params(params)
        h = self.hidden
        return p[:, : 2 * h].reshape(-1, h, 2), p[:, 2 * h : 3 * h], p[:, 3 * h]

    def activation(self, t: np.ndarray) -> np.ndarray:
        """``psi(t) = lam tanh(beta t / 2)``, identical to Eq. 9 and overflow-free."""
        return self.lam * np.tanh(0.5 * self.beta * t)

    def output(self, params: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Network output ``d`` for inputs ``v`` of shape ``(B, 2)``; returns ``(B,)``."""
        w1, w2, b = self.unpack(params)
        pre = np.einsum("bhi,bi->bh", w1, np.asarray(v, dtype=float)) + b[:, None]
        act = self.activation(pre) - self.activation(b)[:, None]
        return np.einsum("bh,bh->b", w2, act)

    def gain_bound(self, params: np.ndarray, input_scale=1.0) -> np.ndarray:
        """``gamma_c = (lam beta/2) ||W2||_2 ||W1 diag(1, 1/alpha)||_2``: the bound from the
        rescaled input ``(eps, alpha D eps)`` (``alpha = input_scale``, 1 by default; any
        ``alpha > 0`` gives a valid bound, which :mod:`dualaxis.stability` exploits).
        ``input_scale`` may be an array of shape ``(A,)``; the result is then ``(B, A)``."""
        w1, w2, _ = self.unpack(params)
        alpha = np.asarray(input_scale, dtype=float)
        scale = np.stack([np.ones_like(alpha), 1.0 / alpha], axis=-1)  # (..., 2)
        w1s = w1.reshape(w1.shape[0], *([1] * alpha.ndim), *w1.shape[1:]) * scale[..., None, :]
        # Largest singular value of each (H, 2) matrix in closed form: the largest
        # eigenvalue of the 2x2 Gram matrix (an SVD per candidate and scaling is ~50x slower).
        a = np.einsum("...i,...i->...", w1s[..., 0], w1s[..., 0])
        c = np.einsum("...i,...i->...", w1s[..., 1], w1s[..., 1])
        b = np.einsum("...i,...i->...", w1s[..., 0], w1s[..., 1])
        spec = np.sqrt(0.5 * (a + c) + np.sqrt(0.25 * (a - c) ** 2 + b * b))
        return self.slope * np.linalg.norm(w2, axis=1).reshape(-1, *([1] * alpha.ndim)) * spec

    def as_dict(self, params: np.ndarray | None = None) -> dict:
        out: dict = {
            "kind": self.kind,
            "hidden": self.hidden,
            "lambda": self.lam,
            "beta": self.beta,
            "N": self.derivative_filter,
        }
        if params is not None:
            w1, w2, b = self.unpack(params)
            out["w1"] = w1[0].tolist()
            out["w2"] = w2[0].tolist()
            out["bias"] = float(b[0])
        return out


KINDS = {"none": NoCompensator, "pid": PIDCompensator, "neural": NeuralCompensator}


def make_compensator(kind: str, **settings) -> Compensator:
    """Build a compensator structure by kind name (``none``, ``pid``, ``neural``)."""
    try:
        cls = KINDS[kind]
    except KeyError:
        raise DesignError(
            f"unknown compensator kind {kind!r}; choose one of {', '.join(KINDS)}"
        ) from None
    try:
        return cls(**settings)
    except TypeError as exc:
        raise DesignError(f"compensator {kind!r}: {exc}") from None
