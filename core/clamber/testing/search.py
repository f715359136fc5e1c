"""Contract check of a :class:`~clamber.interfaces.SearchAlgorithm` against exhaustive Dijkstra.

:func:`check_search_algorithm` runs a search on small random graphs with
parallel (duplicate) edges, zero-cost edges, self-loops and dead ends, with an
admissible but inconsistent heuristic that is +inf exactly where the goal is
unreachable, and compares with Dijkstra's algorithm run to exhaustion over the
whole graph. It holds the search to what it claims: a path that exists and
costs the sum of its edges; the optimum when it ends ``exhausted`` and
declares ``optimal_when_exhausted``; at most ``suboptimality_bound()`` × the
optimum when it ends with ``first_solution``; ``exhausted`` without a
solution only when no path exists. It needs no hypothesis (graphs come from a
seeded NumPy generator), so a third-party plugin's tests can call it.
"""
from __future__ import annotations

import heapq
import math
from typing import Any, Hashable, Sequence

import numpy as np

from clamber.interfaces import (
    Edge,
    Heuristic,
    PlanningContext,
    SearchAlgorithm,
    SearchLimits,
    SearchResult,
    Solution,
    StrategyConfig,
    TransitionModel,
)
from clamber.model.types import State

Arc = tuple[int, int, float]


class ExplicitGraph:
    """A :class:`~clamber.interfaces.SearchProblem` over nodes ``0..n-1`` from an arc list.

    ``expand`` yields the arcs of a node in list order, duplicates included;
    each :class:`~clamber.interfaces.Edge` carries its arc ``(u, v, w)`` as
    ``info``. ``h`` is the heuristic per node; ``sound_infinity`` is passed to
    the search as the problem's claim.
    """

    name = "explicit graph"

    def __init__(self, n: int, arcs: Sequence[Arc], goals: set[int], h: Sequence[float],
                 start: int = 0, sound_infinity: bool = True) -> None:
        self.n = n
        self.arcs = [(int(u), int(v), float(w)) for u, v, w in arcs]
        self.goals = set(goals)
        self.h = np.asarray(h, dtype=float)
        self.start = start
        self.sound_infinity = sound_infinity
        self.out: dict[int, list[Arc]] = {u: [] for u in range(n)}
        for arc in self.arcs:
            self.out[arc[0]].append(arc)

    def key(self, state: int) -> Hashable:
        return state

    def is_goal(self, state: int) -> bool:
        return state in self.goals

    def expand(self, state: int) -> list[Edge]:
        return [Edge(v, w, (u, v, w)) for u, v, w in self.out[state]]

    def heuristic(self, states: Sequence[int]) -> np.ndarray:
        return self.h[list(states)]


def dijkstra_to_goals(n: int, arcs: Sequence[Arc], goals: set[int]) -> np.ndarray:
    """Exact cost-to-go h*(u) of every node, by Dijkstra from the goals over reversed arcs."""
    into: dict[int, list[tuple[int, float]]] = {v: [] for v in range(n)}
    for u, v, w in arcs:
        into[v].append((u, w))
    dist = np.full(n, math.inf)
    queue = [(0.0, g) for g in goals]
    for g in goals:
        dist[g] = 0.0
    heapq.heapify(queue)
    while queue:
        d, v = heapq.heappop(queue)
        if d > dist[v]:
            continue
        for u, w in into[v]:
            if d + w < dist[u]:
                dist[u] = d + w
                heapq.heappush(queue, (d + w, u))
    return dist


def random_graph(rng: np.random.Generator, sound_infinity: bool = True) -> ExplicitGraph:
    """A random small multigraph (2–9 nodes) with parallel and zero-cost arcs, self-loops and dead ends.

    The heuristic is h*(u) times a factor drawn per node in [0, 1]: admissible,
    usually inconsistent, and +inf exactly where h* is. Without
    ``sound_infinity`` it is also +inf on a random third of the nodes that can
    reach a goal (an unproven +inf: no longer admissible).
    """
    n = int(rng.integers(2, 10))
    arcs: list[Arc] = []
    for _ in range(int(rng.integers(0, 3 * n))):
        u, v = (int(x) for x in rng.integers(0, n, size=2))
        w = 0.0 if rng.random() < 0.2 else float(rng.choice([1.0, 2.0, 5.0])) if rng.random() < 0.4 \
            else float(rng.uniform(0.0, 10.0))
        arcs.append((u, v, w))
        while rng.random() < 0.3:  # a parallel arc to the same child
            arcs.append((u, v, float(rng.uniform(0.0, 10.0))))
    goals = {int(g) for g in rng.choice(np.arange(1, n), size=int(rng.integers(1, min(3, n - 1) + 1)),
                                        replace=False)}
    h = dijkstra_to_goals(n, arcs, goals) * rng.uniform(0.0, 1.0, size=n)
    h[np.isnan(h)] = math.inf  # inf × 0
    if not sound_infinity:
        h[rng.random(n) < 1.0 / 3.0] = math.inf
    rng.shuffle(arcs)
    return ExplicitGraph(n, arcs, goals, h, sound_infinity=sound_infinity)


def issue_graph() -> ExplicitGraph:
    """The four-node graph of issue 9: S→A costs 1 and 5, S→B 1, A→T 1, B→T 10; optimum 2 (S=0, A=1, B=2, T=3)."""
    arcs = [(0, 1, 1.0), (0, 1, 5.0), (0, 2, 1.0), (1, 3, 1.0), (2, 3, 10.0)]
    return ExplicitGraph(4, arcs, {3}, [2.0, 1.0, 1.0, 0.0])


class _Context:
    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)


def check_solution_path(problem: Any, result: SearchResult) -> None:
    """Every solution starts at the start, ends at a goal, links its states and costs the sum of its edges."""
    for solution in result.solutions:
        assert solution.states and problem.key(solution.states[0]) == problem.key(problem.start)
        assert problem.is_goal(solution.states[-1]), "a solution must end at a goal"
        assert len(solution.edges) == len(solution.states) - 1
        for parent, edge, child in zip(solution.states, solution.edges, solution.states[1:]):
            assert problem.key(edge.child) == problem.key(child)
            offered = [e.cost for e in problem.expand(parent) if problem.key(e.child) == problem.key(child)]
            assert any(math.isclose(c, edge.cost, rel_tol=1e-12, abs_tol=1e-12) for c in offered), \
                f"edge {problem.key(parent)!r} -> {problem.key(child)!r} of cost {edge.cost} is not in the graph"
        total = math.fsum(e.cost for e in solution.edges)
        assert math.isclose(total, solution.cost, rel_tol=1e-9, abs_tol=1e-9), (total, solution.cost)


def check_against_optimum(algorithm: SearchAlgorithm, problem: Any, optimum: float,
                          result: SearchResult, admissible: bool = True) -> None:
    """The claims of ``result`` hold given the true ``optimum`` (+inf: no path).

    Optimality and the suboptimality bound are claims for an admissible
    heuristic only; path validity and "no solution when exhausted means no
    path" hold for any heuristic.
    """
    check_solution_path(problem, result)
    best = result.best
    if best is None:
        if result.reason == "exhausted":
            assert math.isinf(optimum), f"exhausted without a solution, but a path of cost {optimum} exists"
        return
    assert best.cost >= optimum - 1e-9, f"cost {best.cost} below the optimum {optimum}"
    if not admissible:
        return
    if result.reason == "exhausted" and type(algorithm).optimal_when_exhausted:
        assert math.isclose(best.cost, optimum, rel_tol=1e-9, abs_tol=1e-9), \
            f"exhausted (claims optimal) with cost {best.cost}, optimum {optimum}"
    bound = algorithm.suboptimality_bound()
    if result.reason == "first_solution" and bound is not None:
        assert best.cost <= bound * optimum + 1e-9, f"cost {best.cost} > {bound} × optimum {optimum}"


def check_search_algorithm(cls: type[SearchAlgorithm], problem: Any = None, optimum: float | None = None,
                           *, graphs: int = 150, seed: int = 0) -> None:
    """Hold a search to its claims on ``problem`` (if given, with its true ``optimum``) and on random graphs.

    Runs ``cls(cls.Config(), context)`` on the four-node graph of issue 9 and
    on ``graphs`` random graphs from :func:`random_graph` (half of them with a
    heuristic whose +inf is not declared sound), each compared with an
    exhaustive Dijkstra. Raises ``AssertionError`` on the first broken claim.
    """
    algorithm = cls(cls.Config(), _Context(seed))  # type: ignore[arg-type]
    cases: list[tuple[Any, float, bool]] = [(issue_graph(), 2.0, True)]
    if problem is not None:
        assert optimum is not None, "give the optimum of the problem"
        cases.append((problem, optimum, True))
    rng = np.random.default_rng(seed)
    for i in range(graphs):
        sound = bool(i % 2)
        graph = random_graph(rng, sound_infinity=sound)
        cases.append((graph, float(dijkstra_to_goals(graph.n, graph.arcs, graph.goals)[graph.start]), sound))
    for case, best, admissible in cases:
        result = algorithm.search(case, SearchLimits(time_limit=60.0))
        assert result.reason != "time_limit", "a graph of a few nodes must not take a minute"
        check_against_optimum(algorithm, case, best, result, admissible)


class BlindHeuristic(Heuristic):
    """h = 0: the heuristic of an exhaustive search."""

    admissible = True
    sound_infinity = True

    def estimate(self, states: Sequence[State]) -> np.ndarray:
        return np.zeros(len(states))


def check_sound_infinity(heuristic: Heuristic, transitions: TransitionModel, context: PlanningContext,
                         time_limit: float = 30.0) -> tuple[float, Solution | None]:
    """Compare the +inf claims of ``heuristic`` (bound to ``transitions``) with an exhaustive search.

    The exhaustive search expands every state ``transitions`` can reach from
    the start (no feasibility checker: a superset of what any planner
    explores), with zero edge costs and h = 0. If it finds a goal, no state of
    that path may have h = +inf; if h(start) = +inf and the heuristic
    declares ``sound_infinity``, it must find none. Returns h(start) and the
    exhaustive search's path to the goal (``None`` if there is none).
    """
    from clamber.builtin.pfs import ContactGraph
    from clamber.search import AStar

    heuristic.bind(transitions)
    h_start = float(np.asarray(heuristic.estimate([State(context.environment.start)]), dtype=float)[0])
    blind = BlindHeuristic(StrategyConfig(name="blind"), context)
    graph = ContactGraph(context, transitions, [], [], blind)
    result = AStar(AStar.Config(), context).search(graph, SearchLimits(time_limit=time_limit))
    assert result.reason in ("first_solution", "exhausted"), f"exhaustive search ended with {result.reason}"
    if heuristic.sound_infinity and result.best is not None:
        values = np.asarray(heuristic.estimate(list(result.best.states)), dtype=float)
        assert np.all(np.isfinite(values)), "h = +inf (declared sound) on a state of a path to the goal"
    if heuristic.sound_infinity and h_start == math.inf:
        assert result.best is None and result.reason == "exhausted", \
            "h(start) = +inf is declared sound, but the goal is reachable"
    return h_start, result.best
