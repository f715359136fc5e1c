"""The example plugin passes clamber's own contract suites, like every builtin strategy."""
from clamber import testing
from clamber_example import StraightLine, TiltCost


def test_straight_line_heuristic_contract() -> None:
    testing.check_heuristic(StraightLine, testing.small_context())


def test_tilt_cost_contract() -> None:
    testing.check_edge_cost(TiltCost, testing.small_context("rubble_field"))
