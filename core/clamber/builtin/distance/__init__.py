"""Distance-based edge cost and heuristics (Ch. III, VI §6.4, VII §7.7.3).

The edge cost of Eq. 3.2 (:mod:`.cost`), the Euclidean heuristic of Eq. 3.3
(:mod:`.euclidean`), the SE(2)-grid Dijkstra heuristic of Eq. 6.7 / 7.8
(:mod:`.dijkstra`) and the foothold-graph heuristic for scenes where few places
hold a foot (:mod:`.foothold`).
"""
