"""Score functions of the four planners, as pure functions of arrays.

Each function implements one formula of the paper (Faroni et al., Sec. IV-A) or of
the UA-MCTS-0 baseline (Kohankhaki et al., AAAI 2024; ``docs/planners.md``). They
are exposed so that users and tests can call them directly; each validates its
arguments once per call and then runs the unchecked internal (``_name``) that the
planners' hot path calls with arrays it has already checked.

Conventions: ``q`` is the sum of backed-up values of each child (``Q(v_i)``), ``n``
its visit count (``N(v_i)``), ``n_parent`` the parent's visit count (``N(v)``),
``mde`` the children's model deviation estimates, ``c_uct`` the UCT constant.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uamcts._validation import check_real

__all__ = [
    "keep_probability",
    "softmax",
    "ua0_rollout_weights",
    "ua0_selection_scores",
    "ua0_sibling_weights",
    "ua0_weighted_value",
    "ua_uct_scores",
    "uct_scores",
]


# --------------------------------------------------------------------- checks
def _vector(name: str, value: Any, *, nonnegative: bool = False) -> np.ndarray:
    """``value`` as a 1-d float array of finite numbers (``>= 0`` if ``nonnegative``)."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a 1-d array of real numbers, got {value!r}") from exc
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a 1-d array, got shape {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"{name} must hold at least one value")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must contain only finite numbers (no NaN or inf)")
    if nonnegative and float(arr.min()) < 0.0:
        raise ValueError(f"{name} must be >= 0, got a minimum of {float(arr.min())!r}")
    return arr


def _same_length(**arrays: np.ndarray) -> None:
    sizes = {k: v.size for k, v in arrays.items()}
    if len(set(sizes.values())) > 1:
        listed = ", ".join(f"{k} has {s}" for k, s in sizes.items())
        raise ValueError(f"{', '.join(sizes)} must have the same length; {listed}")


def _tau(tau: Any) -> float:
    return check_real("tau", tau, low=0.0, low_open=True)


def _n_parent(n_parent: Any) -> float:
    return check_real("n_parent", n_parent, low=0.0)


def _c_uct(c_uct: Any) -> float:
    return check_real("c_uct", c_uct, low=0.0)


# ------------------------------------------------------------------ internals
def _softmax(x: np.ndarray, tau: float) -> np.ndarray:
    z = np.exp((x - x.max()) / tau)
    return z / z.sum()


def _uct(q: np.ndarray, n: np.ndarray, n_parent: float, c_uct: float) -> np.ndarray:
    out = np.full(q.shape, np.inf)
    seen = n > 0
    if seen.any():
        ns = n[seen]
        log_np = np.log(n_parent) if n_parent > 0 else 0.0
        out[seen] = q[seen] / ns + c_uct * np.sqrt(log_np / ns)
    return out


def _keep_probability(mde: np.ndarray, h: float) -> np.ndarray:
    if mde.size == 0:
        return mde.copy()
    top = mde.max()
    # Below 1e300 the sum of any array that fits in memory is finite; above, the mean
    # is taken about the largest value so that it cannot overflow.
    theta = mde.mean() if top < 1e300 else top + (mde - top).mean()
    return _sigmoid_keep(mde, theta, h)


def _sigmoid_keep(mde: np.ndarray, theta: float, h: float) -> np.ndarray:
    """Alg. 3's keep probability ``1 / (1 + exp(h (MDE - theta)))``, as ``(1 - tanh(h
    (MDE - theta) / 2)) / 2`` (no overflow for any finite argument)."""
    out: np.ndarray = 0.5 * (1.0 - np.tanh(0.5 * h * (mde - theta)))
    return out


def _ua0_weighted_value(
    value_sum: np.ndarray, n: np.ndarray, wcv: np.ndarray, terminal: np.ndarray
) -> np.ndarray:
    out = np.where(n <= 1, value_sum, value_sum / (wcv + 1.0))
    return np.where(terminal, 0.0, out)


# --------------------------------------------------------------- public API
def softmax(x: np.ndarray, tau: float) -> np.ndarray:
    """Softmax with temperature, ``exp(x_i / tau) / sum_j exp(x_j / tau)``, ``tau > 0``.

    Computed as ``exp((x_i - max x) / tau)`` so that it never overflows, for any scale
    of ``x``.
    """
    return _softmax(_vector("x", x), _tau(tau))


def uct_scores(q: np.ndarray, n: np.ndarray, n_parent: float, c_uct: float) -> np.ndarray:
    """UCT, eq. (3): ``Q(v_i)/N(v_i) + c_uct * sqrt(ln N(v) / N(v_i))``.

    An unvisited child (``N(v_i) = 0``) scores ``+inf``, so every child is tried once
    before any is tried twice.
    """
    qa, na = _vector("q", q), _vector("n", n, nonnegative=True)
    _same_length(q=qa, n=na)
    return _uct(qa, na, _n_parent(n_parent), _c_uct(c_uct))


def ua_uct_scores(
    q: np.ndarray, n: np.ndarray, n_parent: float, mde: np.ndarray, c_uct: float, tau: float
) -> np.ndarray:
    """Uncertainty-aware UCT, eq. (4): ``UCT_i * (1 - delta_i)``.

    ``delta = softmax(MDE / tau)`` over the siblings (Alg. 2), computed without
    overflow. An unvisited child has an infinite UCT term: its score is ``+inf`` while
    ``1 - delta_i > 0`` and ``0`` when ``delta_i`` rounds to 1 (the limit of
    ``c sqrt(ln N / N_i) (1 - delta_i)`` as ``delta_i -> 1`` first). Among several
    ``+inf`` scores the planner prefers the larger ``1 - delta_i`` (the less uncertain
    unvisited child).
    """
    qa, na = _vector("q", q), _vector("n", n, nonnegative=True)
    ma = _vector("mde", mde, nonnegative=True)
    _same_length(q=qa, n=na, mde=ma)
    uct = _uct(qa, na, _n_parent(n_parent), _c_uct(c_uct))
    factor = 1.0 - _softmax(ma, _tau(tau))
    out = np.where(factor > 0.0, uct, 0.0)
    finite = np.isfinite(out)
    out[finite] = out[finite] * factor[finite]
    return out


def keep_probability(mde: np.ndarray, h: float) -> np.ndarray:
    """Probability that Alg. 3 keeps each child: ``1 / (1 + exp(h (MDE_i - theta)))``.

    ``theta`` is the mean MDE of the candidate children and ``h >= 0`` the steepness.
    This is the intended rule of the paper (children with an MDE above the mean are
    likely to be discarded); Alg. 3's literal ``uniform > p''`` test keeps the
    *uncertain* ones instead, which contradicts the text and Fig. 4 (see
    ``docs/defaults.md``). Computed as ``(1 - tanh(h (MDE_i - theta) / 2)) / 2``, which
    cannot overflow.
    """
    return _keep_probability(_vector("mde", mde, nonnegative=True), check_real("h", h, low=0.0))


def ua0_sibling_weights(u: np.ndarray, tau: float) -> np.ndarray:
    """UA-MCTS-0 backup weights ``w_i = softmax(-u_i / tau)`` over siblings."""
    return _softmax(-_vector("u", u, nonnegative=True), _tau(tau))


def ua0_rollout_weights(uncertainty: np.ndarray, tau: float) -> np.ndarray:
    """UA-MCTS-0 simulation weights ``w_j = softmax(-U_j / tau)`` over the rollouts,
    where ``U_j`` is the discounted sum of MDEs along rollout ``j``."""
    return _softmax(-_vector("uncertainty", uncertainty, nonnegative=True), _tau(tau))


def ua0_weighted_value(
    value_sum: np.ndarray | float,
    n: np.ndarray | float,
    weighted_child_visits: np.ndarray | float,
    terminal: np.ndarray | bool,
) -> np.ndarray:
    """UA-MCTS-0 node value ``Vbar``.

    ``0`` for a terminal node; the raw sum of backed-up values when ``N <= 1``;
    otherwise ``sum_values / (sum_c w_c N(c) + 1)`` with ``w_c`` the sibling weights of
    the node's children (``weighted_child_visits`` is that sum).
    """
    vs = _vector("value_sum", np.atleast_1d(value_sum))
    na = _vector("n", np.atleast_1d(n), nonnegative=True)
    wcv = _vector("weighted_child_visits", np.atleast_1d(weighted_child_visits), nonnegative=True)
    term = np.atleast_1d(np.asarray(terminal, dtype=bool))
    _same_length(value_sum=vs, n=na, weighted_child_visits=wcv, terminal=term)
    out = _ua0_weighted_value(vs, na, wcv, term)
    return out if np.ndim(value_sum) else out.reshape(())


def ua0_selection_scores(
    q: np.ndarray, n: np.ndarray, n_parent: float, u: np.ndarray, c_uct: float, tau: float
) -> np.ndarray:
    """UA-MCTS-0 selection score of each (visited) child.

    ``q`` is ``Vbar_i + r_i``, min-max normalised over the siblings (``0.5`` each when
    all are equal); ``delta = softmax(u / tau)``; the score is
    ``(q~_i + c_uct sqrt(ln N(v) / N(v_i))) (1 - delta_i)``. Unvisited children score
    ``+inf`` (the planner takes the first of them).
    """
    qa, na = _vector("q", q), _vector("n", n, nonnegative=True)
    ua = _vector("u", u, nonnegative=True)
    _same_length(q=qa, n=na, u=ua)
    np_, c, t = _n_parent(n_parent), _c_uct(c_uct), _tau(tau)
    lo, hi = qa.min(), qa.max()
    q_norm = np.full(qa.shape, 0.5) if hi == lo else (qa - lo) / (hi - lo)
    out = np.full(qa.shape, np.inf)
    seen = na > 0
    if seen.any():
        log_np = np.log(np_) if np_ > 0 else 0.0
        factor = 1.0 - _softmax(ua, t)
        out[seen] = (q_norm[seen] + c * np.sqrt(log_np / na[seen])) * factor[seen]
    return out
