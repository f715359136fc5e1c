"""Anytime Nonparametric A* (van den Berg et al. 2011), Algorithm 1 of the dissertation.

With the ε-greedy expansion of Ch. VI §6.4 (Valenzano et al. 2014): with
probability ε the next state is drawn uniformly from OPEN instead of the
argmax of e(s); this never prunes OPEN, so ANA*'s guarantees are kept.

A state of h = +inf is pruned only for a heuristic that declares its infinity
sound (``Heuristic.sound_infinity``); for any other it stays in OPEN after
every state of finite h (e = 0), pruned only once g ≥ G. So ``exhausted``
with no solution means no path exists, whatever the heuristic.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Hashable

from clamber.interfaces.base import StrategyConfig
from clamber.interfaces.search import SearchResult
from clamber.search.base import GraphSearch, SearchRun
from clamber.search.frontier import Frontier
from clamber.interfaces.options import option


@dataclass
class AnaStarConfig(StrategyConfig):
    """ANA* options.

    Attributes
    ----------
    epsilon
        Probability (0 ≤ ε < 1) of expanding a random OPEN state (Ch. VI §6.4; 0.1 there).
    stop_at_first
        Return after the first solution instead of improving until the limits.
    """

    name: str = "ana_star"
    epsilon: float = option(0.0, ge=0, lt=1)
    stop_at_first: bool = False


class AnaStar(GraphSearch):
    """ANA*: e(s) = (G − g(s)) / h(s) (Alg. 1 l.1–2), greedy while G = ∞, then ever more optimal.

    Each solution it finds is reported with its time and cost; when OPEN empties
    the last solution is optimal for an admissible heuristic.
    """

    Config = AnaStarConfig
    anytime = True

    def run(self, run: SearchRun) -> SearchResult:
        config: AnaStarConfig = self.config  # type: ignore[assignment]
        if not 0.0 <= config.epsilon < 1.0:
            from clamber.errors import InputError

            raise InputError(f"search.epsilon must be in [0, 1), got {config.epsilon}")
        rng = self.context.rng
        nodes = run.nodes
        G = math.inf
        open_ = Frontier()

        def priority(key: Hashable) -> tuple[float, float] | None:
            node = nodes[key]
            if node.h == math.inf:
                # sound +inf: unreachable, prune; otherwise kept, after every finite-h state, by g
                if run.hopeless(node) or node.g >= G:
                    return None
                return (math.inf if G == math.inf else 0.0), node.g
            if node.g + node.h >= G:
                return None  # Alg. 1 l.32: prune
            if G == math.inf:
                return node.h, node.g  # e = ∞ for all: lowest h first (depth-first-like)
            e = math.inf if node.h <= 0.0 else (G - node.g) / node.h
            return -e, node.h

        first = priority(run.start_key)
        if first is None:  # h(start) = +inf from a sound-infinity heuristic: the goal is unreachable
            return run.result("exhausted")
        open_.push(run.start_key, *first)
        while len(open_):
            reason = self._improve(run, open_, priority, rng, config.epsilon)
            if reason is not None:
                return run.result(reason)
            G = run.solutions[-1].cost if run.solutions else G
            if config.stop_at_first and run.solutions:
                return run.result("first_solution")
            open_.rebuild(priority)  # Alg. 1 l.32
        return run.result("exhausted")

    @staticmethod
    def _improve(run: SearchRun, open_: Frontier, priority, rng, epsilon: float) -> str | None:
        """ImproveSolution (Alg. 1 l.4–24); returns a stop reason, or None when a solution is found/OPEN empty."""
        nodes = run.nodes
        while len(open_):
            reason = run.stop_reason()
            if reason is not None:
                return reason
            key = open_.random_pick(rng) if epsilon > 0.0 and rng.random() < epsilon else open_.pop()
            node = nodes[key]
            if run.problem.is_goal(node.state):
                if not run.solutions or node.g < run.solutions[-1].cost:
                    run.record_solution(key)
                return None
            for child_key, child in run.successors(key):
                value = priority(child_key)
                if value is not None:
                    open_.push(child_key, *value)
        return None
