"""The search refuses edge costs it cannot trust, from any strategy, in one line and at once."""
from __future__ import annotations

import math
import subprocess
import sys
import time
from dataclasses import dataclass

import numpy as np
import pytest

from clamber.builtin.distance.euclidean import Euclidean
from clamber.builtin.pfs import Pfs
from clamber.builtin.quasistatic.checker import QuasiStatic
from clamber.builtin.transition import ContactProjection
from clamber.errors import InputError
from clamber.interfaces import EdgeCost, SearchLimits, StrategyConfig
from clamber.search import AnaStar, AStar
from clamber.search.base import GraphSearch, SearchRun
from clamber.search.frontier import Frontier
from clamber.testing import check_search_algorithm, small_context
from clamber.testing.search import ExplicitGraph


class _Context:
    rng = np.random.default_rng(0)


@pytest.mark.parametrize("cost", [-1.0, math.nan, math.inf])
@pytest.mark.parametrize("cls", [AStar, AnaStar])
def test_third_party_problem_with_bad_edge_cost_is_refused(cls, cost: float) -> None:  # type: ignore[no-untyped-def]
    """A negative cycle used to loop for ever in record_solution; now the first bad edge is refused."""
    graph = ExplicitGraph(3, [(0, 1, 1.0), (1, 0, cost), (1, 2, 1.0)], {2}, [0.0, 0.0, 0.0])
    with pytest.raises(InputError, match=r"search problem explicit graph: edge cost .*finite and >= 0"):
        cls(cls.Config(), _Context()).search(graph, SearchLimits(time_limit=3.0))


def test_path_reconstruction_refuses_a_parent_cycle() -> None:
    graph = ExplicitGraph(3, [(0, 1, 1.0), (1, 2, 1.0)], {2}, [0.0, 0.0, 0.0])
    run = SearchRun(graph, SearchLimits(time_limit=3.0))
    run.successors(0)
    run.successors(1)
    run.nodes[0].parent = 2  # a cycle 2 -> 1 -> 0 -> 2, as negative costs could make
    with pytest.raises(RuntimeError, match="parent cycle"):
        run.record_solution(2)


@dataclass
class RefundConfig(StrategyConfig):
    name: str = "refund"
    value: float = -1.0


class Refund(EdgeCost):
    """A third party's edge cost with a bad value."""

    Config = RefundConfig

    def terms(self, transitions):  # type: ignore[no-untyped-def]
        return {"refund": np.full(len(transitions), self.config.value)}  # type: ignore[attr-defined]


@pytest.mark.parametrize("value", [-20.0, math.nan, math.inf])
def test_pfs_names_the_edge_cost_strategy_and_term(value: float) -> None:
    context = small_context("flat")
    planner = Pfs(Pfs.Config(), context, search=AnaStar(AnaStar.Config(), context),
                  transition=ContactProjection(ContactProjection.Config(), context),
                  feasibility=[QuasiStatic(QuasiStatic.Config(), context)],
                  edge_cost=[Refund(RefundConfig(value=value), context)],
                  heuristic=Euclidean(Euclidean.Config(), context))
    start = time.monotonic()
    with pytest.raises(InputError, match=r"^edge_cost 'refund': term 'refund' is .* transition; edge costs must"):
        planner.plan(SearchLimits(time_limit=3.0))
    assert time.monotonic() - start < 1.0


def test_cli_negative_step_weight_exits_2_in_one_line(tmp_path) -> None:  # type: ignore[no-untyped-def]
    start = time.monotonic()
    result = subprocess.run([sys.executable, "-m", "clamber.app.cli", "plan", "edge_cost.distance.w_step=-20",
                             "time_limit=3", f"out={tmp_path / 'p.json'}", "plot=null"],
                            cwd=tmp_path, capture_output=True, text=True, timeout=30)
    assert time.monotonic() - start < 3.0 + 1.0 + 5.0  # interpreter start-up and imports: a few seconds
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("clamber: error:") and "w_step" in lines[0]


class GreedyClaimingOptimal(GraphSearch):
    """Greedy best-first on h that stops at the first goal but says ``exhausted``: a broken claim."""

    Config = StrategyConfig

    def run(self, run: SearchRun):  # type: ignore[no-untyped-def]
        open_ = Frontier()
        open_.push(run.start_key, run.nodes[run.start_key].h)
        while len(open_):
            key = open_.pop()
            if run.problem.is_goal(run.nodes[key].state):
                run.record_solution(key)
                break
            for child_key, child in run.successors(key):
                open_.push(child_key, child.h)
        return run.result("exhausted")


def test_check_search_algorithm_catches_a_false_optimality_claim() -> None:
    with pytest.raises(AssertionError, match="claims optimal"):
        check_search_algorithm(GreedyClaimingOptimal, graphs=150)
