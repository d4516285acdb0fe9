# The golden run: a small suite over every built-in controller and attack kind, moving
# obstacles included. tests/test_golden.py runs it and compares episodes.csv (minus the
# wall-clock columns) with golden_episodes.csv, recorded before the layout change
# (issue 10) so a refactor that changes any result fails (ddpg/eddpg rows re-recorded
# when actor inference became exact fixed point, and for the 5 shipped seeds).
name: golden
seed: 7
episodes: 2
block: 2
episode_timeout_s: 120
env:
  n_obstacles: 14
  start_target_min: 15.0
  start_target_max: 22.0
  max_steps: 160
controllers:
  - apf
  - apf-escape
  - rrtstar
  - oracle
  - blind
  - ddpg
  - eddpg
levels:
  - {label: clean, attack: none}
  - {label: paper, attack: onpath, params: {n_phantoms: 1}, intensity: 1}
  - {label: onpath-2, attack: onpath, params: {n_phantoms: 2, lookahead: 2.0}, intensity: 2}
  - {label: static-2, attack: static, params: {n_phantoms: 2}, intensity: 2}
  - {label: random-1, attack: random, params: {n_phantoms: 1, period: 5}, intensity: 1}
