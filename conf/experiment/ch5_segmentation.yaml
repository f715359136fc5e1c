# @package _global_
# Ch. V §5.11, Table 5.1 at this machine's scale: the four methods on the two-corridor and two-staircase
# families, 20 environments each (seeds 0-19), 120 s per run (the dissertation: 50 environments, 500 s).
#   clamber bench experiment=ch5_segmentation [bench.select=[pfs_only,seg_pfs]] [seeds=2 time_limit=30]
# runs every (variant, scene, seed) and prints Table 5.1's columns beside the seed's numbers
# (docs/plugins/traversability.md, "Experiment"). The PFS settings are PFS Only's (ch5_corridors_pfs_only):
# ANA*, the Ch. V Dijkstra grid heuristic, the Ch. V distance cost; planner=segmented runs each segment's
# PFS with these same components.
defaults:
  - override /search: ana_star
  - override /heuristic: dijkstra_grid_ch5
  - override /edge_cost: [distance_ch5]
time_limit: 120.0
bench:
  scenes: [two_corridor, two_staircase]
  seeds: 20
  variants:
    # the standard planner: one PFS search over every contact (w_s = 3)
    - name: pfs_only
      overrides: []
      reference:
        two_corridor: {success: 17, runs: 50, pfs: 1, ra: 0, total: 1, time_s: 138.10}
        two_staircase: {success: 23, runs: 50, pfs: 1, ra: 0, total: 1, time_s: 170.79}
    # segments cut only where the guiding path's mode changes (no Eq. 5.9 splitting), all planned by PFS
    - name: seg_pfs
      overrides: [planner=segmented, planner.ra_planner=null, segmenter=eq59, segmenter.split_from=1000000]
      reference:
        two_corridor: {success: 27, runs: 50, pfs: 4.11, ra: 0, total: 4.11, time_s: 163.77}
        two_staircase: {success: 35, runs: 50, pfs: 5.72, ra: 0, total: 5.72, time_s: 139.54}
    # the framework: mode cuts and Eq. 5.9, RA where the segment's mean Δg_tr >= T_tr = 0.3
    - name: framework_mean
      overrides: [planner=segmented, segmenter=eq59, segmenter.decision=mean]
      reference:
        two_corridor: {success: 38, runs: 50, pfs: 4.08, ra: 1.63, total: 5.71, time_s: 124.33}
        two_staircase: {success: 39, runs: 50, pfs: 4.31, ra: 3.18, total: 7.49, time_s: 144.44}
    # the same with the max Δg_tr of the segment
    - name: framework_max
      overrides: [planner=segmented, segmenter=eq59, segmenter.decision=max]
      reference:
        two_corridor: {success: 42, runs: 50, pfs: 2.78, ra: 2.93, total: 5.71, time_s: 152.95}
        two_staircase: {success: 38, runs: 50, pfs: 2.74, ra: 4.75, total: 7.49, time_s: 138.68}
