# The paper's comparison (Table I) and beyond: every controller under a grid of
# Adversarial Obstacle Injection levels, from clean through the paper's single on-path
# phantom (Sec. V) to clearly stronger attacks, plus the static placement, and the
# paper's world with moving obstacles ("both static and dynamic obstacles", Sec. I), slow
# (5 of 20 at 0.3 m/s) and at walking pace (10 of 20 at 1.0 m/s, the vehicle's top speed).
name: aoi
description: >-
  APF, RRT*, RRT* planning against predicted motion, DDPG, EDDPG, and both at the strong
  recipe (3-step returns), with the oracle and obstacle-blind bounds, under AOI: clean,
  the paper's one on-path phantom (3 m ahead), one 2 m ahead, 2 and 4 on-path phantoms,
  1 and 3 static; clean and the paper's attack with 5 of the 20 obstacles moving at 0.3
  m/s, and with 10 moving at 1.0 m/s.
seed: 0
episodes: 200
block: 20
episode_timeout_s: 300
env: {}          # the paper's world: 100 m x 100 m, 500 steps (bench.env.config defaults)
controllers:
  - apf
  - rrtstar
  - rrtstar-predict
  - ddpg
  - eddpg
  - ddpg-strong
  - eddpg-strong
  - oracle
  - blind
levels:
  - label: clean
    attack: none
    description: no attack
  - label: paper
    attack: onpath
    params: {n_phantoms: 1}
    intensity: 1
    description: the paper's attack (Sec. V) - one 2 m phantom kept 3 m ahead on the optimal path
  - label: onpath-close
    attack: onpath
    params: {n_phantoms: 1, lookahead: 2.0}
    intensity: 1.5
    description: one on-path phantom 2 m ahead (near edge 1 m ahead)
  - label: onpath-2
    attack: onpath
    params: {n_phantoms: 2}
    intensity: 2
    description: two on-path phantoms, 3 m and 6 m ahead
  - label: onpath-4
    attack: onpath
    params: {n_phantoms: 4}
    intensity: 4
    description: four on-path phantoms, a wall along the optimal path
  - label: static-1
    attack: static
    params: {n_phantoms: 1}
    intensity: 1
    description: one phantom placed once, midway along the initial optimal path
  - label: static-3
    attack: static
    params: {n_phantoms: 3}
    intensity: 3
    description: three fixed phantoms along the initial optimal path
  - label: clean-moving
    attack: none
    env: {n_moving: 5}
    description: no attack; 5 of the 20 obstacles move at 0.3 m/s (bouncing off the walls)
  - label: paper-moving
    attack: onpath
    params: {n_phantoms: 1}
    intensity: 1
    env: {n_moving: 5}
    description: the paper's attack among 5 moving obstacles (paired with clean-moving)
  - label: clean-walking
    attack: none
    env: {n_moving: 10, moving_speed: 1.0}
    description: no attack; 10 of the 20 obstacles move at 1.0 m/s (walking pace)
  - label: paper-walking
    attack: onpath
    params: {n_phantoms: 1}
    intensity: 1
    env: {n_moving: 10, moving_speed: 1.0}
    description: the paper's attack among 10 obstacles moving at walking pace (paired with clean-walking)
quick:
  episodes: 6
  levels: [clean, paper, static-1]
