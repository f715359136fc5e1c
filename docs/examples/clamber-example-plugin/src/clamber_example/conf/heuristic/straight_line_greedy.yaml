# A preset shipped by the plugin: an inflated (greedy) straight-line heuristic.
name: straight_line
weight: 3.0
