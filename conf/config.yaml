# clamber's primary config. Strategy groups are filled from the plugins' Config
# dataclasses (Hydra ConfigStore); YAML here holds only presets and top-level keys.
defaults:
  - robot: talos
  - search: ana_star
  - heuristic: euclidean
  - edge_cost: [distance]
  - transition: contact_projection
  - feasibility: [quasistatic]
  - planner: pfs
  # groups a planner may take as components (selected by it when null: planner=pfs_ra picks its library)
  - motion_generator: null
  - plan_library: null
  - capturability: null
  - traversability: null
  - segmenter: null
  - plugin_options     # the top-level options that installed plugins declare (clamber_config_options)
  - _self_
  - experiment: null   # a preset of conf/experiment/ (scenes, seeds, time limit, strategies)

env: flat            # builtin scene name (see `clamber envs`) or an environment file path
seed: 0              # seeds the scene generator and the search
time_limit: 30.0     # seconds; the search stops and returns its best plan
max_expansions: null
out: plan.json
plot: plan.png       # PNG picture of the plan; null for none
progress: true       # progress line on stderr
bench:               # what `clamber bench` runs when no scenes=/seeds= are given (set by experiments)
  scenes: null
  seeds: null
  variants: null     # named plan-override sets run side by side (clamber.app.bench_variants)
  select: null       # the names of the variants to run (null: all)
plugins:
  block: []          # plugin names not to load
