"""Contract checks for every interface, for clamber's own tests and for third-party plugins.

Each ``check_*`` function takes a strategy class and a :class:`PlanningContext`
(or a small problem) and raises ``AssertionError`` when the strategy breaks
its interface's contract. A plugin's test suite can run them on its own
strategies::

    from clamber.testing import check_heuristic, small_context
    def test_my_heuristic():
        check_heuristic(MyHeuristic, small_context())
"""
from clamber.testing.capturability import check_capturability_model
from clamber.testing.datasets import SUPPORT_POINTS, check_dataset_spec
from clamber.testing.library import check_plan_library
from clamber.testing.models import check_dynamics_model, check_motion_generator, check_state_extensions
from clamber.testing.search import check_search_algorithm
from clamber.testing.strategies import (
    check_edge_cost,
    check_feasibility_checker,
    check_heuristic,
    check_transition_model,
    sample_transitions,
    small_context,
)
from clamber.testing.traversability import check_segmenter, check_traversability_model

__all__ = [
    "check_edge_cost", "check_feasibility_checker", "check_heuristic", "check_search_algorithm",
    "check_transition_model", "sample_transitions", "small_context",
    "SUPPORT_POINTS", "check_dataset_spec", "check_plan_library",
    "check_capturability_model",
]
