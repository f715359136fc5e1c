"""Graph search over states: the problem a search sees, its limits, and its result."""
from __future__ import annotations

import threading
from abc import abstractmethod
from dataclasses import dataclass, field
from typing import Any, Callable, ClassVar, Hashable, Protocol, Sequence

import numpy as np

from clamber.interfaces.base import Strategy


@dataclass(frozen=True)
class Edge:
    """One feasible edge produced by an expansion: child, cost Δg and what made it (kept for the plan)."""

    child: Any
    cost: float
    info: Any = None


class SearchProblem(Protocol):
    """What a :class:`SearchAlgorithm` needs; built by the planner from the strategies.

    Edge costs must be finite and ≥ 0 (the searches refuse others with an
    :class:`~clamber.errors.InputError`). ``heuristic`` gives one value ≥ 0
    or +inf per state. A problem may carry ``sound_infinity = True`` when its
    heuristic's +inf proves a state cannot reach the goal
    (:attr:`Heuristic.sound_infinity`); absent means ``False``. An optional
    ``name`` names it in error messages.
    """

    start: Any

    def key(self, state: Any) -> Hashable: ...

    def is_goal(self, state: Any) -> bool: ...

    def expand(self, state: Any) -> Sequence[Edge]: ...

    def heuristic(self, states: Sequence[Any]) -> np.ndarray: ...


@dataclass(frozen=True)
class Solution:
    """A start-to-goal path found at ``time_s`` seconds: states and the edges between them."""

    states: tuple[Any, ...]
    edges: tuple[Edge, ...]
    cost: float
    time_s: float


@dataclass
class SearchLimits:
    """Hard limits: wall-clock seconds, expansions, and an event that interrupts (SIGINT).

    ``started`` (``time.monotonic()``) is when the clock of ``time_limit``
    started; ``None`` starts it with the search. The CLI starts it before the
    strategies are built, so setup (e.g. a heuristic's grid) counts too.
    """

    time_limit: float = 30.0
    started: float | None = None
    max_expansions: int | None = None
    stop: threading.Event = field(default_factory=threading.Event)
    on_solution: Callable[[Solution], None] | None = None
    on_progress: Callable[[dict[str, Any]], None] | None = None
    progress_every: float = 1.0


@dataclass
class SearchResult:
    """Every improving solution in order, why the search ended, and counters.

    ``reason`` is ``exhausted`` (OPEN emptied: the last solution is optimal for
    an admissible heuristic), ``time_limit``, ``interrupted``, ``expansion_limit``
    or ``first_solution``.
    """

    solutions: list[Solution]
    reason: str
    expansions: int
    generated: int
    elapsed_s: float

    @property
    def best(self) -> Solution | None:
        return self.solutions[-1] if self.solutions else None


class SearchAlgorithm(Strategy):
    """Finds start-to-goal paths in a :class:`SearchProblem` within :class:`SearchLimits`.

    Attributes
    ----------
    anytime
        Reports improving solutions until the limits (else stops at the first).
    optimal_when_exhausted
        The last solution is optimal once OPEN is empty, for admissible heuristics.
    """

    anytime: ClassVar[bool] = False
    optimal_when_exhausted: ClassVar[bool] = True

    def suboptimality_bound(self) -> float | None:
        """w such that a ``first_solution`` result costs at most w × optimum (admissible heuristic).

        ``None`` (the default) claims nothing for a first solution; A* claims
        1, weighted A* its weight. ``clamber.testing.check_search_algorithm``
        holds a search to what it claims here and by ``optimal_when_exhausted``.
        """
        return None

    @abstractmethod
    def search(self, problem: SearchProblem, limits: SearchLimits) -> SearchResult:
        """Run until the limits or exhaustion, reporting each improved solution."""
