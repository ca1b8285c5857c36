"""The ``mcts`` package from PyPI as a yardstick: plain UCT driving the same GP through
its state interface (``docs/performance.md``, ``ratio_vs_mcts_package``)."""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from uamcts.bench.timed import timed_task
from uamcts.engine.config import PlannerConfig

if TYPE_CHECKING:
    from uamcts.models.gp import GPModel

__all__ = ["mcts_package_version", "package_search"]


def mcts_package_version() -> str | None:
    """Version of the ``mcts`` package on PyPI, or ``None`` when it is not installed."""
    try:
        from importlib.metadata import PackageNotFoundError, version

        import mcts  # noqa: F401
    except ImportError:
        return None
    try:
        return version("mcts")
    except PackageNotFoundError:  # pragma: no cover
        return "unknown"


def package_search(
    model: GPModel,
    x_ref: float,
    level: float,
    rng: np.random.Generator,
    *,
    seconds: float | None = None,
    iterations: int | None = None,
    c_uct: float = PlannerConfig.c_uct,
) -> tuple[int, float, float, int, int, float, int]:
    """Plain UCT from the ``mcts`` package on the pouring task for ``iterations`` if given,
    else ``seconds``: the library a user would otherwise pick, driving the same GP (the
    task's batched ``step``, one transition per call) through the package's state
    interface, with uniformly random rollouts drawn from ``rng``. Returns the arguments
    of :meth:`~uamcts.bench.timed.Tally.add` (iterations, seconds, model
    seconds, model calls, no growing iterations, the tree size). The package breaks ties
    with Python's ``random``. ``c_uct``: the UCT constant of eq. (3), default the
    planners'."""
    import mcts as mcts_pkg

    task: Any = timed_task(model, x_ref)
    actions = task.actions
    names = list(range(actions.shape[0]))

    class State:
        __slots__ = ("k", "level", "terminal", "total")

        def __init__(self, level: float, k: int, terminal: bool, total: float) -> None:
            self.level = level
            self.k = k
            self.terminal = terminal
            self.total = total

        def getPossibleActions(self) -> list[int]:
            return names

        def takeAction(self, a: int) -> State:
            s = np.array([[self.level]])
            u = actions[a : a + 1]
            nxt, _ = task.step(s, u)
            r = float(task.reward(s, u, nxt, self.k)[0])
            t = bool(task.is_terminal(s, u, nxt, self.k)[0])
            return State(float(nxt[0, 0]), self.k + 1, t, self.total + r)

        def isTerminal(self) -> bool:
            return self.terminal

        def getReward(self) -> float:
            return self.total

    def rollout(state: State) -> float:
        while not state.isTerminal():
            state = state.takeAction(names[int(rng.integers(len(names)))])
        return state.getReward()

    class Counting(mcts_pkg.mcts):
        rounds = 0

        def executeRound(self) -> None:
            self.rounds += 1
            super().executeRound()

    # The package's UCT term is C sqrt(2 ln N / n): C = c / sqrt(2) is eq. (3) with c.
    if iterations is None and seconds is None:
        raise ValueError("a budget is required: iterations or seconds")
    limit = {"iterationLimit": iterations} if iterations else {"timeLimit": 1e3 * (seconds or 0)}
    searcher = Counting(
        **limit,
        explorationConstant=c_uct / math.sqrt(2.0),
        rolloutPolicy=rollout,
    )
    t0 = time.perf_counter()
    searcher.search(initialState=State(level, 0, False, 0.0))
    elapsed = time.perf_counter() - t0
    nodes, stack = 0, [searcher.root]
    while stack:
        nodes += 1
        stack.extend(stack.pop().children.values())
    return searcher.rounds, elapsed, task.model_s, task.model_calls, 0, 0.0, nodes
