"""Graph-search algorithms: ANA* (Algorithm 1) with ε-greedy expansion, A*, weighted A*."""
from clamber.search.anastar import AnaStar
from clamber.search.bestfirst import AStar, WeightedAStar

__all__ = ["AnaStar", "AStar", "WeightedAStar"]
