"""Compiled kernels for the model-free part of a search (optional: needs numba).

Most iterations of a pouring search end at a terminal leaf: they select a path,
back up the rewards on it, and never call the model. These kernels run such
iterations, and the selection and backup of the others, in compiled code on the
tree's blocks (:attr:`Tree.ints`, :attr:`Tree.floats`). Each one is a line-by-line
transcription of the numpy strategies in :mod:`uamcts.engine.strategies` with the
same floating-point operations in the same order, so the compiled path and the
numpy path build bit-identical trees (``tests/test_fast_vs_naive.py`` checks it).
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
from typing import Any

import numpy as np

__all__ = [
    "HAVE_NUMBA",
    "KIND_UA0",
    "KIND_UA1",
    "KIND_UCT",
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

KIND_UCT = 0  #: UCTSelection + SumBackup (mcts, mcts-inflated)
KIND_UA1 = 1  #: UncertaintyAwareSelection + SumBackup (ua-mcts-1)
KIND_UA0 = 2  #: UA0Selection + UA0Backup (ua-mcts-0)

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


# Rows of Tree.ints and Tree.floats (see Tree._INT_ROWS and Tree._FLOAT_ROWS).
_PARENT, _DEPTH, _FIRST, _NCH = 0, 2, 3, 4
_N, _W, _REWARD, _WCV, _TB, _FACTOR, _SIBW, _SCRATCH = 0, 1, 2, 3, 4, 6, 7, 8


def _argmax_tiebreak(score: np.ndarray, key: np.ndarray, s: int, e: int) -> int:
    """``strategies._argmax_tiebreak`` on ``score[s:e]``: the first largest score; exact
    ties go to the first largest key."""
    best = score[s]
    for i in range(s + 1, e):
        if score[i] > best:
            best = score[i]
    count = 0
    first = -1
    for i in range(s, e):
        if score[i] == best:
            count += 1
            if first < 0:
                first = i
    if count == 1:
        return first
    pick = -1
    best_key = -np.inf
    for i in range(s, e):
        if score[i] == best and (pick < 0 or key[i] > best_key):
            pick = i
            best_key = key[i]
    return pick


def _select_uct(ints: np.ndarray, floats: np.ndarray, node: int, c: float, lg: float) -> int:
    """``UCTSelection.select_child``."""
    s = ints[_FIRST, node]
    e = s + ints[_NCH, node]
    n = floats[_N]
    key = floats[_TB]
    count = 0
    first = -1
    for i in range(s, e):
        if n[i] == 0.0:
            count += 1
            if first < 0:
                first = i
    if count == 1:
        return first
    if count > 1:
        pick = -1
        best_key = -np.inf
        for i in range(s, e):
            if n[i] == 0.0 and (pick < 0 or key[i] > best_key):
                pick = i
                best_key = key[i]
        return pick
    w = floats[_W]
    sc = floats[_SCRATCH]  # a row for the scores of one child block
    for i in range(s, e):
        sc[i] = w[i] / n[i] + c * np.sqrt(lg / n[i])
    return _argmax_tiebreak(sc, key, s, e)


def _select_ua1(ints: np.ndarray, floats: np.ndarray, node: int, c: float, lg: float) -> int:
    """``UncertaintyAwareSelection.select_child``."""
    s = ints[_FIRST, node]
    e = s + ints[_NCH, node]
    n = floats[_N]
    w = floats[_W]
    key = floats[_TB]
    factor = floats[_FACTOR]
    sc = floats[_SCRATCH]
    any_unvisited = False
    any_key = False
    for i in range(s, e):
        if n[i] == 0.0:
            any_unvisited = True
            if factor[i] > 0.0:
                any_key = True
                sc[i] = factor[i]
            else:
                sc[i] = -np.inf
        else:
            sc[i] = -np.inf
    if any_unvisited and any_key:
        return _argmax_tiebreak(sc, key, s, e)
    for i in range(s, e):
        uct = np.inf if n[i] == 0.0 else w[i] / n[i] + c * np.sqrt(lg / n[i])
        out = uct if factor[i] > 0.0 else 0.0
        if np.isfinite(out):
            out = out * factor[i]
        sc[i] = out
    return _argmax_tiebreak(sc, key, s, e)


def _select_ua0(
    ints: np.ndarray, floats: np.ndarray, terminal: np.ndarray, node: int, c: float, lg: float
) -> int:
    """``UA0Selection.select_child``."""
    s = ints[_FIRST, node]
    e = s + ints[_NCH, node]
    n = floats[_N]
    for i in range(s, e):
        if n[i] == 0.0:
            return i
    w = floats[_W]
    wcv = floats[_WCV]
    reward = floats[_REWARD]
    factor = floats[_FACTOR]
    sc = floats[_SCRATCH]
    for i in range(s, e):
        vbar = w[i] if n[i] <= 1.0 else w[i] / (wcv[i] + 1.0)
        if terminal[i]:
            vbar = 0.0
        sc[i] = vbar + reward[i]
    lo = sc[s]
    hi = sc[s]
    for i in range(s + 1, e):
        if sc[i] < lo:
            lo = sc[i]
        if sc[i] > hi:
            hi = sc[i]
    for i in range(s, e):
        q_norm = 0.5 if hi == lo else (sc[i] - lo) / (hi - lo)
        sc[i] = (q_norm + c * np.sqrt(lg / n[i])) * factor[i]
    return _argmax_tiebreak(sc, floats[_TB], s, e)


def _backup(
    ints: np.ndarray,
    floats: np.ndarray,
    path: np.ndarray,
    plen: int,
    value: float,
    kind: int,
    gamma: float,
) -> None:
    """``SumBackup.backup`` (kinds UCT and UA1) or ``UA0Backup.backup`` (kind UA0)."""
    n = floats[_N]
    w = floats[_W]
    reward = floats[_REWARD]
    if kind != KIND_UA0:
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
    wcv = floats[_WCV]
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
        wcv[p] += wv
        g = (gamma * g + reward[v]) * wv


def _descend(
    ints: np.ndarray,
    floats: np.ndarray,
    terminal: np.ndarray,
    logtab: np.ndarray,
    path: np.ndarray,
    kind: int,
    c: float,
    gamma: float,
    max_depth: int,
    limit: int,
) -> tuple[int, int]:
    """Run up to ``limit`` iterations of the planner loop that need no model call (the
    selected leaf is terminal or at the depth limit: no expansion, value 0, backup).
    Stop early at the first leaf that needs the model. Return ``(iterations done,
    path length)``; the path length is 0 when ``limit`` iterations were done, else
    ``path[:length]`` is the selected path of the next iteration (not done yet)."""
    n = floats[_N]
    nch = ints[_NCH]
    depth = ints[_DEPTH]
    done = 0
    while done < limit:
        v = 0
        path[0] = 0
        plen = 1
        while nch[v] > 0:
            npar = n[v]
            lg = logtab[int(npar)] if npar > 0.0 else 0.0
            if kind == KIND_UCT:
                v = _select_uct(ints, floats, v, c, lg)
            elif kind == KIND_UA1:
                v = _select_ua1(ints, floats, v, c, lg)
            else:
                v = _select_ua0(ints, floats, terminal, v, c, lg)
            path[plen] = v
            plen += 1
        if terminal[v] or depth[v] >= max_depth:
            _backup(ints, floats, path, plen, 0.0, kind, gamma)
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
    global _warm, descend, backup, _argmax_tiebreak, _select_uct, _select_ua1, _select_ua0
    global _backup, _descend
    if _warm or not _enabled:
        return
    import numba  # only here: importing numba takes a good part of a second

    jit: Any = numba.njit(cache=True, nogil=True)
    # The kernels call each other through these module globals: compile the callees
    # first so that the callers see compiled functions.
    _argmax_tiebreak = jit(_argmax_tiebreak)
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
    for kind in (KIND_UCT, KIND_UA1, KIND_UA0):
        f = floats.copy()
        descend(ints, f, terminal, log_table(16), path, kind, 1.0, 1.0, 5, 8)
        backup(ints, f, path, 2, 1.0, kind, 1.0)
    _warm = True
