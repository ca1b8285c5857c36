"""Compiled kernels for the model-free part of a search (optional: needs numba).

Most iterations of a pouring search end at a terminal leaf: they select a path,
back up the rewards on it, and never call the model. These kernels run such
iterations, and the selection and backup of the others, in compiled code on the
tree's blocks (:attr:`Tree.ints`, :attr:`Tree.floats`). Each one computes what its
numpy strategy in :mod:`uamcts.engine.strategies` computes, with the same
floating-point operations per child in the same order (a selection kernel fuses the
scores and the exact-tie rule into one pass over a child block, two for UA-MCTS-0),
so the compiled path and the numpy path build bit-identical trees
(``tests/test_fast_vs_naive.py`` checks it).
The only transcendental function of a score that changes during a search,
``ln N(v)``, is read from a table filled by numpy's own ``log``; the softmax
factors and weights are cached per child block by numpy (:meth:`Tree.fill_factor`,
:meth:`Tree.fill_weight`).

Without numba (or with the environment variable ``UAMCTS_NO_NUMBA=1``, or after
``set_enabled(False)``) the planners use the numpy strategies; results are the same.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "BACKUP_SUM",
    "BACKUP_UA0",
    "HAVE_NUMBA",
    "SELECT_UA0",
    "SELECT_UA1",
    "SELECT_UCT",
    "Kernel",
    "backup",
    "descend",
    "enabled",
    "log_table",
    "set_enabled",
    "warm_up",
]

import importlib.util

#: Whether numba is installed (it is imported, and the kernels compiled, on first use).
HAVE_NUMBA = importlib.util.find_spec("numba") is not None

#: The selection kernels (the ``kernel()`` of the selection strategies).
SELECT_UCT, SELECT_UA1, SELECT_UA0 = 0, 1, 2
#: The backup kernels (the ``kernel()`` of the backup strategies).
BACKUP_SUM, BACKUP_UA0 = 0, 1


@dataclass(frozen=True)
class Kernel:
    """The compiled counterpart of a selection or backup strategy (its ``kernel()``):
    the kernel ``kind``, its ``constant`` (a selection's UCT constant, a backup's
    discount) and ``prepare(tree, node)``, which caches what the kernel reads of a new
    child block (:meth:`Tree.fill_factor`, :meth:`Tree.fill_weight`), or ``None``."""

    kind: int
    constant: float
    prepare: Callable[[Any, int], None] | None = None


def reproduces(
    strategy: object,
    base: type,
    method: str,
    kind: int,
    constant: float,
    prepare: Callable[[Any, int], None] | None = None,
) -> Kernel | None:
    """The :class:`Kernel` ``(kind, constant, prepare)`` if ``strategy`` runs ``base``'s
    own ``method``, else ``None``: a kernel reproduces one method, not a subclass's
    override of it."""
    if getattr(type(strategy), method) is not getattr(base, method):
        return None
    return Kernel(kind, constant, prepare)


_enabled = HAVE_NUMBA and os.environ.get("UAMCTS_NO_NUMBA", "").strip().lower() not in (
    "1",
    "true",
    "yes",
)


def enabled() -> bool:
    """Whether the planners use the compiled kernels."""
    return _enabled


def set_enabled(flag: bool) -> bool:
    """Switch the compiled kernels on or off (on needs numba); return the previous state."""
    global _enabled
    previous = _enabled
    _enabled = bool(flag) and HAVE_NUMBA
    return previous


_LOG = np.zeros(1)


def log_table(needed: int) -> np.ndarray:
    """``table[k] = numpy.log(k)`` for ``k >= 1`` (``table[0] = 0``), at least ``needed``
    entries. numpy's ``log`` of an array gives the same values as of a scalar, so the
    kernels see exactly the ``ln N(v)`` of :func:`uamcts.engine.scores.uct_scores`."""
    global _LOG
    if _LOG.size < needed:
        size = max(needed, 2 * _LOG.size, 4096)
        table = np.zeros(size)
        table[1:] = np.log(np.arange(1, size, dtype=np.float64))
        _LOG = table
    return _LOG


# Rows of Tree.ints and Tree.floats (see Tree._INT_ROWS and Tree._FLOAT_ROWS); _TRIED
# is WideTree's n_tried, read only when widening.
_PARENT, _DEPTH, _FIRST, _NCH, _TRIED = 0, 2, 3, 4, 7
_N, _Q, _REWARD, _WCV, _TB, _FACTOR, _SIBW, _UA0_Q = 0, 1, 2, 3, 4, 6, 7, 8


def _beats(x: float, k: float, pick: int, best: float, best_key: float) -> bool:
    """The exact-tie rule of ``strategies._argmax_tiebreak`` for a running best: score
    ``x`` with key ``k`` replaces the best so far (none while ``pick < 0``) when it is
    larger, or equal with a larger key; so the first largest score wins, and among
    equal scores the first largest key."""
    return pick < 0 or x > best or (x == best and k > best_key)


def _select_uct(ints: np.ndarray, floats: np.ndarray, node: int, c: float, lg: float) -> int:
    """``UCTSelection.select_child`` in one pass: the first unvisited child with the
    largest key if any child is unvisited, else the first largest UCT score with exact
    ties to the first largest key (``_argmax_tiebreak``)."""
    s = ints[_FIRST, node]
    e = s + ints[_NCH, node]
    n = floats[_N]
    w = floats[_Q]
    key = floats[_TB]
    upick = -1
    ukey = -np.inf
    pick = -1
    best = -np.inf
    pkey = -np.inf
    for i in range(s, e):
        ni = n[i]
        if ni == 0.0:
            if upick < 0 or key[i] > ukey:
                upick = i
                ukey = key[i]
        elif upick < 0:
            x = w[i] / ni + c * np.sqrt(lg / ni)
            if _beats(x, key[i], pick, best, pkey):
                best = x
                pick = i
                pkey = key[i]
    return upick if upick >= 0 else pick


def _select_ua1(ints: np.ndarray, floats: np.ndarray, node: int, c: float, lg: float) -> int:
    """``UncertaintyAwareSelection.select_child`` in one pass: among the unvisited
    children with factor > 0 the largest factor, if there is one; else the largest
    score ``UCT_i * factor_i`` (0 where the factor is 0). Exact ties go to the first
    largest key."""
    s = ints[_FIRST, node]
    e = s + ints[_NCH, node]
    n = floats[_N]
    w = floats[_Q]
    key = floats[_TB]
    factor = floats[_FACTOR]
    upick = -1
    ubest = -np.inf
    ukey = -np.inf
    pick = -1
    best = -np.inf
    pkey = -np.inf
    for i in range(s, e):
        ni = n[i]
        fi = factor[i]
        if ni == 0.0 and fi > 0.0:
            if _beats(fi, key[i], upick, ubest, ukey):
                ubest = fi
                upick = i
                ukey = key[i]
        elif upick < 0:
            # An unvisited child here has factor 0 and scores 0; a visited one with
            # factor 0 too. A visited child's UCT term is finite.
            x = (w[i] / ni + c * np.sqrt(lg / ni)) * fi if fi > 0.0 else 0.0 * fi
            if _beats(x, key[i], pick, best, pkey):
                best = x
                pick = i
                pkey = key[i]
    return upick if upick >= 0 else pick


def _select_ua0(
    ints: np.ndarray, floats: np.ndarray, terminal: np.ndarray, node: int, c: float, lg: float
) -> int:
    """``UA0Selection.select_child`` in two passes: the first unvisited child if any;
    else ``q = Vbar + r`` and its range, then the largest score with exact ties to the
    first largest key."""
    s = ints[_FIRST, node]
    e = s + ints[_NCH, node]
    n = floats[_N]
    w = floats[_Q]
    weighted_child_visits = floats[_WCV]
    reward = floats[_REWARD]
    factor = floats[_FACTOR]
    key = floats[_TB]
    sc = floats[_UA0_Q]
    lo = np.inf
    hi = -np.inf
    for i in range(s, e):
        ni = n[i]
        if ni == 0.0:
            return i
        vbar = w[i] if ni <= 1.0 else w[i] / (weighted_child_visits[i] + 1.0)
        if terminal[i]:
            vbar = 0.0
        q = vbar + reward[i]
        sc[i] = q
        if q < lo:
            lo = q
        if q > hi:
            hi = q
    pick = -1
    best = -np.inf
    pkey = -np.inf
    for i in range(s, e):
        q_norm = 0.5 if hi == lo else (sc[i] - lo) / (hi - lo)
        x = (q_norm + c * np.sqrt(lg / n[i])) * factor[i]
        if _beats(x, key[i], pick, best, pkey):
            best = x
            pick = i
            pkey = key[i]
    return pick


def _backup(
    ints: np.ndarray,
    floats: np.ndarray,
    path: np.ndarray,
    plen: int,
    value: float,
    backup_kind: int,
    gamma: float,
) -> None:
    """``SumBackup.backup`` (``BACKUP_SUM``) or ``UA0Backup.backup`` (``BACKUP_UA0``)."""
    n = floats[_N]
    w = floats[_Q]
    reward = floats[_REWARD]
    if backup_kind == BACKUP_SUM:
        # returns = value + cumsum(reward[path][::-1])[::-1]; W += returns; N += 1
        acc = reward[path[plen - 1]]
        for j in range(plen - 1, -1, -1):
            v = path[j]
            if j < plen - 1:
                acc = acc + reward[v]
            w[v] += value + acc
            n[v] += 1.0
        return
    parent = ints[_PARENT]
    weighted_child_visits = floats[_WCV]
    sibw = floats[_SIBW]
    g = value
    for j in range(plen - 1, -1, -1):
        v = path[j]
        w[v] += g
        n[v] += 1.0
        p = parent[v]
        if p < 0:
            break
        wv = sibw[v]
        weighted_child_visits[p] += wv
        g = (gamma * g + reward[v]) * wv


def _descend(
    ints: np.ndarray,
    floats: np.ndarray,
    terminal: np.ndarray,
    logtab: np.ndarray,
    path: np.ndarray,
    select_kind: int,
    c: float,
    backup_kind: int,
    gamma: float,
    max_depth: int,
    limit: int,
    wtab: np.ndarray,
) -> tuple[int, int]:
    """Run up to ``limit`` iterations of the planner loop that need no model call (the
    selected leaf is terminal or at the depth limit: no expansion, value 0, backup).
    Stop early at the first leaf that needs the model. Return ``(iterations done,
    path length)``; the path length is 0 when ``limit`` iterations were done, else
    ``path[:length]`` is the selected path of the next iteration (not done yet).

    With a widening table ``wtab`` (a continuous action space,
    :func:`uamcts.engine.widening.widen_table`; empty otherwise) a node that is due to
    widen needs the model too: the path then ends at it (``widening.walk`` goes on)."""
    n = floats[_N]
    nch = ints[_NCH]
    depth = ints[_DEPTH]
    wide = wtab.shape[0] > 0
    tried = ints[_TRIED] if wide else nch
    done = 0
    while done < limit:
        v = 0
        path[0] = 0
        plen = 1
        while True:
            if wide and not terminal[v] and depth[v] < max_depth and tried[v] < wtab[int(n[v])]:
                return done, plen
            if nch[v] == 0:
                break
            npar = n[v]
            lg = logtab[int(npar)] if npar > 0.0 else 0.0
            if select_kind == SELECT_UCT:
                v = _select_uct(ints, floats, v, c, lg)
            elif select_kind == SELECT_UA1:
                v = _select_ua1(ints, floats, v, c, lg)
            else:
                v = _select_ua0(ints, floats, terminal, v, c, lg)
            path[plen] = v
            plen += 1
        if terminal[v] or depth[v] >= max_depth:
            _backup(ints, floats, path, plen, 0.0, backup_kind, gamma)
            done += 1
        else:
            return done, plen
    return done, 0


#: The kernels the planners call: compiled by :func:`warm_up`, plain Python before.
descend: Callable[..., tuple[int, int]] = _descend
backup: Callable[..., None] = _backup

_warm = False


def warm_up() -> None:
    """Compile (or load from numba's cache) every kernel specialisation the planners
    use, once per process, so that no search pays for it inside its time budget."""
    global _warm, descend, backup, _beats, _select_uct, _select_ua1, _select_ua0
    global _backup, _descend
    if _warm or not _enabled:
        return
    import numba  # only here: importing numba takes a good part of a second

    jit: Any = numba.njit(cache=True, nogil=True)
    # The kernels call each other through these module globals: compile the callees
    # first so that the callers see compiled functions.
    _beats = jit(_beats)
    _select_uct = jit(_select_uct)
    _select_ua1 = jit(_select_ua1)
    _select_ua0 = jit(_select_ua0)
    _backup = jit(_backup)
    _descend = jit(_descend)
    backup, descend = _backup, _descend
    ints = np.zeros((6, 4), dtype=np.int64)
    ints[0] = [-1, 0, 0, 0]  # parent
    ints[2] = [0, 1, 1, 1]  # depth
    ints[3, 0] = 1  # first child of the root
    ints[4, 0] = 3  # children of the root
    floats = np.zeros((9, 4))
    floats[4] = [0.0, 0.3, 0.2, 0.1]  # tie-break keys
    floats[6] = 0.5  # selection factors
    floats[7] = 1.0 / 3.0  # sibling weights
    terminal = np.array([False, True, True, True])
    path = np.zeros(4, dtype=np.int64)
    wide_ints = np.zeros((8, 4), dtype=np.int64)
    wide_ints[:6] = ints
    wide_ints[7, 0] = 3  # candidates of the root
    for sel in (SELECT_UCT, SELECT_UA1, SELECT_UA0):
        for bak in (BACKUP_SUM, BACKUP_UA0):
            for i, wtab in ((ints, np.zeros(0, dtype=np.int64)), (wide_ints, np.full(64, 3))):
                f = floats.copy()
                descend(i, f, terminal, log_table(16), path, sel, 1.0, bak, 1.0, 5, 8, wtab)
                backup(i, f, path, 2, 1.0, bak, 1.0)
    _warm = True
