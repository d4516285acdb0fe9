# The golden run's moving-obstacle half (env overrides are per suite): see golden.yaml.
name: golden-moving
seed: 8
episodes: 2
block: 2
episode_timeout_s: 120
env:
  n_obstacles: 14
  n_moving: 5
  start_target_min: 15.0
  start_target_max: 22.0
  max_steps: 160
controllers:
  - apf
  - rrtstar
  - blind
  - ddpg
levels:
  - {label: clean, attack: none}
  - {label: paper, attack: onpath, params: {n_phantoms: 1}, intensity: 1}
