"""The interfaces of clamber: one abstract class per file, one narrow abstract method each."""
from clamber.interfaces.base import PlanningContext, Strategy, StrategyConfig
from clamber.interfaces.dynamics_model import DynamicsModel, TransitionDynamics
from clamber.interfaces.edge_cost import EdgeCost
from clamber.interfaces.feasibility import FeasibilityChecker
from clamber.interfaces.heuristic import Heuristic
from clamber.interfaces.capturability_model import CaptureOption, CaptureQueries, CapturabilityModel
from clamber.interfaces.motion_generator import TIME_LIMIT, JointTrajectory, MotionGenerator
from clamber.interfaces.plan_library import LibraryPlan, PlanCluster, PlanLibrary, RetrievedPlan
from clamber.interfaces.segmenter import CONTACT_MODES, GuidingPath, Segment, Segmenter
from clamber.interfaces.traversability_model import TraversabilityModel
from clamber.interfaces.planner import PlanOutcome, Planner, PlanStep
from clamber.interfaces.search import (
    Edge,
    SearchAlgorithm,
    SearchLimits,
    SearchProblem,
    SearchResult,
    Solution,
)
from clamber.interfaces.transition_model import TransitionModel

__all__ = [
    "Edge", "EdgeCost", "FeasibilityChecker", "Heuristic", "PlanOutcome", "PlanStep", "Planner",
    "PlanningContext", "SearchAlgorithm", "SearchLimits", "SearchProblem", "SearchResult",
    "Solution", "Strategy", "StrategyConfig", "TransitionModel",
]
__all__ += ["CONTACT_MODES", "CaptureOption", "CaptureQueries", "CapturabilityModel", "DynamicsModel",
            "GuidingPath", "JointTrajectory", "LibraryPlan", "MotionGenerator", "PlanCluster", "PlanLibrary",
            "RetrievedPlan", "Segment", "Segmenter", "TIME_LIMIT", "TransitionDynamics", "TraversabilityModel"]
