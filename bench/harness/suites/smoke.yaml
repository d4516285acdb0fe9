# Seconds, for tests and a first try: the fast controllers on a small, short world.
name: smoke
description: blind and APF, clean vs one on-path and one static phantom, 4 short episodes
seed: 0
episodes: 4
block: 2
episode_timeout_s: 60
env:
  n_obstacles: 12
  start_target_min: 15.0
  start_target_max: 20.0
  max_steps: 150
controllers:
  - blind
  - apf
levels:
  - label: clean
    attack: none
  - label: paper
    attack: onpath
    params: {n_phantoms: 1}
    intensity: 1
  - label: static-1
    attack: static
    params: {n_phantoms: 1}
    intensity: 1
quick:
  episodes: 2
