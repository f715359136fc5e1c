# @package _global_
# Ch. IV §4.6 / Fig. 4.6 at this machine's scale: the PFS || RA framework (planner=pfs_ra) on random
# tilted-quadrilateral environments, with PFS configured as experiment=ch4_random_surfaces (the library's
# plans were made with it) and the shipped Talos library (plugins/clamber_library/libraries/talos).
# The test environments are the reserved seeds 100000.. (clamber_library.datagen.TEST_SEEDS), disjoint
# from the library's seeds 0..299.
# Usage:
#   clamber plan experiment=ch4_library seed=100003                  # the race on one test environment
#   clamber plan experiment=ch4_library planner=ra plan_library.limit=20 seed=100003   # RA, 20-plan library
#   clamber bench experiment=ch4_library                             # the race on the 30 test seeds
#   python benchmarks/bench_library.py                               # Fig. 4.6: PFS, RA(20/100/200), race
# Every transition passes the feasibility pipeline of PFS, quasi-static and whole-body kinematics (the
# kinematics plugin's IK check: joint limits, balance, self and environment collision at lift-off and
# touch-down), in PFS's search and in RA's replay and repair alike; feasibility=[quasistatic] for the
# quasi-static pipeline alone. Then every plan, RA's candidates and PFS's plan in the race, must pass the
# motion generator, CES (planner.motion=ces, the kinematics plugin's; planner.motion='' for none): a plan
# that fails it is an optimisation failure (Fig. 4.6). planner=pfs is PFS alone, without motion
# (benchmarks/bench_library.py --motion ces applies CES to its plan).
# Full scale (the dissertation's 100 environments, 5 min each, every library size; docs/plugins/library.md):
#   clamber plan -m hydra/launcher=submitit_slurm hydra.launcher.partition=cpu hydra.launcher.cpus_per_task=2 \
#     hydra.launcher.timeout_min=10 hydra.launcher.mem_gb=4 experiment=ch4_library time_limit=300 \
#     planner=pfs,ra,pfs_ra plan_library.limit=20,40,60,80,100,120,140,160,180,200 \
#     seed='range(100000,100100)' plot=null progress=false
# Strategy options live in each group's own preset (conf/<group>/*.yaml), as in ch4_random_surfaces.
defaults:
  - override /search: weighted_astar_ch4
  - override /heuristic: foothold_grid
  - override /edge_cost: [distance]
  - override /feasibility: [quasistatic, kinematics]
  - override /planner: pfs_ra
  - override /plan_library: sqlite
env: random_surfaces
time_limit: 60.0
bench:
  scenes: [random_surfaces]
  seeds: [100000, 100001, 100002, 100003, 100004, 100005, 100006, 100007, 100008, 100009, 100010, 100011, 100012, 100013, 100014, 100015, 100016, 100017, 100018, 100019, 100020, 100021, 100022, 100023, 100024, 100025, 100026, 100027, 100028, 100029]
