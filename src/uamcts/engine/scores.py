"""Score functions of the four planners, as pure functions of arrays.

Each function implements one formula of the paper (Faroni et al., Sec. IV-A)
or of the UA-MCTS-0 baseline (Kohankhaki et al., AAAI 2024, as restated in
``shared/specs/ua-mcts-0.md``). They are exposed so that users and tests can
call them directly; the planners call the same functions.

Conventions: ``q`` is the sum of backed-up values of each child (``Q(v_i)``),
``n`` its visit count (``N(v_i)``), ``n_parent`` the parent's visit count
(``N(v)``), ``mde`` the children's model deviation estimates.
"""

from __future__ import annotations

import numpy as np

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


def softmax(x: np.ndarray, tau: float) -> np.ndarray:
    """Softmax with temperature, ``exp(x_i / tau) / sum_j exp(x_j / tau)``.

    Computed as ``exp((x_i - max x) / tau)`` so that it never overflows, for
    any scale of ``x`` and any ``tau > 0``.
    """
    x = np.asarray(x, dtype=np.float64)
    z = np.exp((x - x.max()) / tau)
    return z / z.sum()


def uct_scores(q: np.ndarray, n: np.ndarray, n_parent: float, c: float) -> np.ndarray:
    """UCT, eq. (3): ``Q(v_i)/N(v_i) + c * sqrt(ln N(v) / N(v_i))``.

    An unvisited child (``N(v_i) = 0``) scores ``+inf``, so every child is tried
    once before any is tried twice.
    """
    q = np.asarray(q, dtype=np.float64)
    n = np.asarray(n, dtype=np.float64)
    out = np.full(q.shape, np.inf)
    seen = n > 0
    if seen.any():
        ns = n[seen]
        log_np = np.log(n_parent) if n_parent > 0 else 0.0
        out[seen] = q[seen] / ns + c * np.sqrt(log_np / ns)
    return out


def ua_uct_scores(
    q: np.ndarray, n: np.ndarray, n_parent: float, mde: np.ndarray, c: float, tau: float
) -> np.ndarray:
    """Uncertainty-aware UCT, eq. (4): ``UCT_i * (1 - delta_i)``.

    ``delta = softmax(MDE / tau)`` over the siblings (Alg. 2), computed without
    overflow. An unvisited child has an infinite UCT term: its score is
    ``+inf`` while ``1 - delta_i > 0`` and ``0`` when ``delta_i`` rounds to 1
    (the limit of ``c sqrt(ln N / N_i) (1 - delta_i)`` as ``delta_i -> 1``
    first). Among several ``+inf`` scores the planner prefers the larger
    ``1 - delta_i`` (the less uncertain unvisited child).
    """
    uct = uct_scores(q, n, n_parent, c)
    factor = 1.0 - softmax(mde, tau)
    out = np.where(factor > 0.0, uct, 0.0)
    finite = np.isfinite(out)
    out[finite] = out[finite] * factor[finite]
    return out


def keep_probability(mde: np.ndarray, h: float) -> np.ndarray:
    """Probability that Alg. 3 keeps each child: ``1 / (1 + exp(h (MDE_i - theta)))``.

    ``theta`` is the mean MDE of the candidate children. This is the intended
    rule of the paper (children with an MDE above the mean are likely to be
    discarded); Alg. 3's literal ``uniform > p''`` test keeps the *uncertain*
    ones instead, which contradicts the text and Fig. 4 (see
    ``docs/defaults.md``). Computed as ``(1 - tanh(h (MDE_i - theta) / 2)) / 2``,
    which cannot overflow.
    """
    mde = np.asarray(mde, dtype=np.float64)
    if mde.size == 0:
        return mde.copy()
    theta = mde.mean()
    return 0.5 * (1.0 - np.tanh(0.5 * h * (mde - theta)))


def ua0_sibling_weights(u: np.ndarray, tau: float) -> np.ndarray:
    """UA-MCTS-0 backup weights ``w_i = softmax(-u_i / tau)`` over siblings."""
    return softmax(-np.asarray(u, dtype=np.float64), tau)


def ua0_rollout_weights(uncertainty: np.ndarray, tau: float) -> np.ndarray:
    """UA-MCTS-0 simulation weights ``w_j = softmax(-U_j / tau)`` over the rollouts,
    where ``U_j`` is the discounted sum of MDEs along rollout ``j``."""
    return softmax(-np.asarray(uncertainty, dtype=np.float64), tau)


def ua0_weighted_value(
    value_sum: np.ndarray | float,
    n: np.ndarray | float,
    weighted_child_visits: np.ndarray | float,
    terminal: np.ndarray | bool,
) -> np.ndarray:
    """UA-MCTS-0 node value ``Vbar``.

    ``0`` for a terminal node; the raw sum of backed-up values when ``N <= 1``;
    otherwise ``sum_values / (sum_c w_c N(c) + 1)`` with ``w_c`` the sibling
    weights of the node's children (``weighted_child_visits`` is that sum).
    """
    value_sum = np.asarray(value_sum, dtype=np.float64)
    n = np.asarray(n, dtype=np.float64)
    wcv = np.asarray(weighted_child_visits, dtype=np.float64)
    out = np.where(n <= 1, value_sum, value_sum / (wcv + 1.0))
    return np.where(np.asarray(terminal, dtype=bool), 0.0, out)


def ua0_selection_scores(
    q: np.ndarray, n: np.ndarray, n_parent: float, u: np.ndarray, c: float, tau: float
) -> np.ndarray:
    """UA-MCTS-0 selection score of each (visited) child.

    ``q`` is ``Vbar_i + r_i``, min-max normalised over the siblings (``0.5``
    each when all are equal); ``delta = softmax(u / tau)``; the score is
    ``(q~_i + C sqrt(ln N(v) / N(v_i))) (1 - delta_i)``. Unvisited children
    score ``+inf`` (the planner takes the first of them).
    """
    q = np.asarray(q, dtype=np.float64)
    n = np.asarray(n, dtype=np.float64)
    lo, hi = q.min(), q.max()
    q_norm = np.full(q.shape, 0.5) if hi == lo else (q - lo) / (hi - lo)
    out = np.full(q.shape, np.inf)
    seen = n > 0
    if seen.any():
        log_np = np.log(n_parent) if n_parent > 0 else 0.0
        factor = 1.0 - softmax(u, tau)
        out[seen] = (q_norm[seen] + c * np.sqrt(log_np / n[seen])) * factor[seen]
    return out
