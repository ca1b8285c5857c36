"""The robot interface: execute one pour, report its completion or a fault.

A :class:`Robot` is what a closed pouring loop drives: it brings a full bottle and an empty
container (:meth:`Robot.reset`), reads the level (:meth:`Robot.measure`) and executes an action
``(alpha, d)`` (:meth:`Robot.execute`), which either returns a :class:`PourCompletion` or
raises a :class:`RobotFault`. Every robot is also a
:class:`~uamcts.pouring.episode.PourExecutor` (``pour`` is ``execute``), so
:func:`~uamcts.pouring.episode.run_episode` drives any of them unchanged.

Implementations:

- :class:`SimulatedRobot`: the simulated plant (:class:`~uamcts.pouring.plant.PouringPlant`),
  optionally measured by a sensor such as the camera in the loop
  (:func:`~uamcts.pouring.camera.camera_sensor`).
- :class:`uamcts.ros.client.RosRobot`: a ROS 1 client of a robot node (the simulated robot
  node of :mod:`uamcts.ros` or a real robot speaking the same topics, ``docs/ros.md``).

Faults. :class:`RobotFault` has a :attr:`~RobotFault.kind`:

``"rejected"``
    the action was refused before anything moved (outside the limits, not finite, the robot
    busy or the command stale); the robot is where it was.
``"aborted"``
    the execution started and failed (a protective stop, a planning failure of the arm, an
    injected fault); the robot may have moved and liquid may have been poured.
``"timeout"``
    no report came in time; the robot may or may not have moved.
``"unavailable"``
    the robot cannot be reached or has no measurement to give; nothing was commanded.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

from uamcts._validation import check_real, plain
from uamcts.pouring.plant import PouringPlant, SeedLike

__all__ = [
    "FAULT_KINDS",
    "PourCompletion",
    "Robot",
    "RobotFault",
    "SimulatedRobot",
]

FAULT_KINDS = ("rejected", "aborted", "timeout", "unavailable")


class RobotFault(RuntimeError):
    """The robot did not execute an action, or did not finish it (see the module docstring
    for the kinds). ``reason`` is the robot's own explanation; ``alpha`` and ``d`` the action
    concerned, if any."""

    def __init__(
        self,
        kind: str,
        reason: str,
        *,
        alpha: float | None = None,
        d: float | None = None,
    ) -> None:
        if kind not in FAULT_KINDS:
            raise ValueError(f"kind must be one of {', '.join(FAULT_KINDS)}; got {kind!r}")
        self.kind = kind
        self.reason = str(reason)
        self.alpha = alpha
        self.d = d
        action = "" if alpha is None or d is None else f" (alpha {alpha:g} rad, d {d:g} s)"
        super().__init__(f"robot {kind}{action}: {self.reason}")

    @property
    def may_have_moved(self) -> bool:
        """Whether the robot may have moved (and poured): ``aborted`` or ``timeout``."""
        return self.kind in ("aborted", "timeout")


@dataclass(frozen=True)
class PourCompletion:
    """The report of one completed pour.

    ``measured_level_pct`` is the level measured after the pour (what a planner may see).
    ``true_level_pct``, ``poured_ml`` and ``spilled_ml`` are the simulation's hidden truth,
    ``nan`` where the robot cannot know them (a real robot). ``pour_index`` counts the pours
    since the last reset, this one included.
    """

    alpha: float
    d: float
    measured_level_pct: float
    true_level_pct: float = math.nan
    duration_s: float = math.nan
    poured_ml: float = math.nan
    spilled_ml: float = math.nan
    pour_index: int = 0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


class Robot(ABC):
    """A robot that pours: reset, measure, execute ``(alpha, d)``.

    Subclasses give the action limits and the three operations; :meth:`check_action` and
    :meth:`pour` are shared. A robot may hold resources (connections): use it as a context
    manager or call :meth:`close`.
    """

    @property
    @abstractmethod
    def alpha_range(self) -> tuple[float, float]:
        """Allowed tilts ``(alpha_min, alpha_max)`` in rad."""

    @property
    @abstractmethod
    def d_range(self) -> tuple[float, float]:
        """Allowed hold durations ``(d_min, d_max)`` in s."""

    def check_action(self, alpha: Any, d: Any) -> tuple[float, float]:
        """The action as floats; raises :class:`RobotFault` (kind ``"rejected"``) for a value
        that is not a finite real inside :attr:`alpha_range` / :attr:`d_range`. Moves
        nothing."""
        (a_lo, a_hi), (d_lo, d_hi) = self.alpha_range, self.d_range
        try:
            a = check_real("alpha", alpha, low=a_lo, high=a_hi)
            dd = check_real("d", d, low=d_lo, high=d_hi)
        except (TypeError, ValueError) as exc:
            raise RobotFault(
                "rejected",
                str(exc),
                alpha=alpha if isinstance(alpha, float) else None,
                d=d if isinstance(d, float) else None,
            ) from exc
        return a, dd

    @abstractmethod
    def reset(self, seed: SeedLike = None) -> float:
        """Bring a full bottle and an empty container; return the measured level (%)."""

    @abstractmethod
    def measure(self) -> float:
        """A fresh level measurement (% of the maximum fill)."""

    @abstractmethod
    def execute(self, alpha: float, d: float) -> PourCompletion:
        """Execute one pour: tilt to ``alpha`` rad, hold ``d`` s, return upright; then
        measure. Returns the completion, or raises :class:`RobotFault`. An invalid action is
        refused (``"rejected"``) before anything moves."""

    def pour(self, alpha: float, d: float) -> PourCompletion:
        """Same as :meth:`execute` (the :class:`~uamcts.pouring.episode.PourExecutor`
        method)."""
        return self.execute(alpha, d)

    def close(self) -> None:  # noqa: B027 - optional hook, a no-op by default
        """Release the robot's resources (nothing by default)."""

    def __enter__(self) -> Robot:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class SimulatedRobot(Robot):
    """The simulated plant as a robot.

    Parameters
    ----------
    plant:
        The plant (default: a fresh :class:`~uamcts.pouring.plant.PouringPlant`).
    sensor:
        Optional level sensor ``sensor(true_level_pct) -> measured level``, for example
        :func:`~uamcts.pouring.camera.camera_sensor`; by default the plant's own noisy
        measurement. A sensor's errors (such as
        :class:`~uamcts.pouring.perception.NoLiquidFound`) propagate; a pour that was
        executed before its measurement failed still counts in :attr:`n_pours`.

    :meth:`inject_fault` makes the next :meth:`execute` fail, for tests of the fault path.
    :meth:`snapshot` / :meth:`restore_snapshot` save and restore the whole simulated world
    (volumes, pour count, random state), so a robot process can be restarted mid-episode.
    """

    def __init__(
        self,
        plant: PouringPlant | None = None,
        *,
        sensor: Callable[[float], float] | None = None,
    ) -> None:
        if plant is None:
            plant = PouringPlant()
        if not isinstance(plant, PouringPlant):
            raise TypeError(f"plant must be a PouringPlant, got {type(plant).__name__}")
        if sensor is not None and not callable(sensor):
            raise TypeError(f"sensor must be callable(true_level_pct) -> level, got {sensor!r}")
        self._plant = plant
        self._sensor = sensor
        self._n_pours = 0
        self._history: list[PourCompletion] = []
        self._fault: tuple[str, str] | None = None

    # -- properties -------------------------------------------------------------------------
    @property
    def plant(self) -> PouringPlant:
        """The simulated plant (its hidden state is the robot's world)."""
        return self._plant

    @property
    def alpha_range(self) -> tuple[float, float]:
        return self._plant.alpha_range

    @property
    def d_range(self) -> tuple[float, float]:
        return self._plant.d_range

    @property
    def n_pours(self) -> int:
        """Pours executed since the last reset."""
        return self._n_pours

    @property
    def history(self) -> tuple[PourCompletion, ...]:
        """The completions since the last reset, in order."""
        return tuple(self._history)

    @property
    def true_level_pct(self) -> float:
        """The true level (hidden state)."""
        return float(self._plant.state.true_level_pct)

    # -- operations -------------------------------------------------------------------------
    def inject_fault(self, reason: str = "injected fault", kind: str = "aborted") -> None:
        """Make the next :meth:`execute` raise :class:`RobotFault` of ``kind`` (``"aborted"``
        or ``"rejected"``) with ``reason``, without moving. Cleared by that call or by
        :meth:`reset`."""
        if kind not in ("aborted", "rejected"):
            raise ValueError(f"kind must be 'aborted' or 'rejected', got {kind!r}")
        self._fault = (kind, str(reason))

    def reset(self, seed: SeedLike = None) -> float:
        level = float(self._plant.reset(seed=seed))
        self._n_pours = 0
        self._history = []
        self._fault = None
        return level if self._sensor is None else self.measure()

    def measure(self) -> float:
        if self._sensor is None:
            return float(self._plant.measure())
        return float(self._sensor(self.true_level_pct))

    def execute(self, alpha: float, d: float) -> PourCompletion:
        a, dd = self.check_action(alpha, d)
        if self._fault is not None:
            kind, reason = self._fault
            self._fault = None
            raise RobotFault(kind, reason, alpha=a, d=dd)
        result = self._plant.pour(a, dd)
        self._n_pours += 1
        measured = (
            float(result.measured_level_pct)
            if self._sensor is None
            else float(self._sensor(float(result.true_level_pct)))
        )
        done = PourCompletion(
            alpha=a,
            d=dd,
            measured_level_pct=measured,
            true_level_pct=float(result.true_level_pct),
            duration_s=float(result.duration_s),
            poured_ml=float(result.poured_ml),
            spilled_ml=float(result.spilled_ml),
            pour_index=self._n_pours,
        )
        self._history.append(done)
        return done

    # -- persistence ------------------------------------------------------------------------
    def snapshot(self) -> dict[str, Any]:
        """The simulated world as a JSON-serializable dict (see :meth:`restore_snapshot`)."""
        state = self._plant.state
        return {
            "bottle_ml": state.bottle_ml,
            "received_ml": state.received_ml,
            "spilled_ml": state.spilled_ml,
            "n_pours": self._n_pours,
            "history": [c.to_dict() for c in self._history],
            "rng_state": _jsonable(self._plant.rng.bit_generator.state),
        }

    def restore_snapshot(self, doc: Any) -> None:
        """Put the world back into the state of a :meth:`snapshot`. Raises
        :class:`ValueError` for a document that does not fit this plant."""
        if not isinstance(doc, dict):
            raise ValueError(f"a robot snapshot must be a JSON object, got {type(doc).__name__}")
        try:
            n = doc["n_pours"]
            if isinstance(n, bool) or not isinstance(n, int) or n < 0:
                raise ValueError(f"n_pours must be a non-negative integer, got {plain(n)}")
            history = [PourCompletion(**h) for h in doc.get("history", [])]
            rng_state = doc["rng_state"]
            self._plant.restore(doc["bottle_ml"], doc["received_ml"], doc["spilled_ml"])
        except (KeyError, TypeError) as exc:
            raise ValueError(f"not a robot snapshot: {exc!r}") from exc
        bit_gen = self._plant.rng.bit_generator
        try:
            bit_gen.state = rng_state
        except (TypeError, ValueError, KeyError) as exc:
            raise ValueError(f"rng_state does not fit the plant's generator: {exc}") from exc
        self._n_pours = n
        self._history = history
        self._fault = None


def _jsonable(obj: Any) -> Any:
    """numpy's bit-generator state with plain Python ints (it may hold numpy integers)."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if hasattr(obj, "item") and not isinstance(obj, str | bytes):
        return obj.item()
    return obj
