# What a moving world costs, and what copes with it: the snapshot planners against the
# predicting ones, and the consistency check's two modes (speed: flags any box moving
# faster than 0.2 m/s; motion: flags what moves with the vehicle or implausibly), on
# static, slow (5 of 20 obstacles at 0.3 m/s) and walking-pace (10 of 20 at 1.0 m/s, the
# vehicle's top speed) worlds, clean and under the paper's attack, whose optimal path is
# re-planned every 10 steps (5 s) around the obstacles where they are then.
name: moving
description: >-
  APF, RRT*, RRT* planning against predicted motion, DDPG, EDDPG and the oracle with and
  without its motion awareness, each without a defense and behind consistency (motion and
  speed modes) and the combined defense, on static, slow-moving and walking-pace worlds, clean
  and under the paper's attack.
seed: 0
episodes: 50
block: 25
episode_timeout_s: 300
env: {scan_rays: 72}
controllers:
  - apf
  - rrtstar
  - rrtstar-predict
  - ddpg
  - eddpg
  - oracle
  - {name: oracle-snapshot, spec: oracle, params: {predict: 0.0, evade: 0.0}}
defenses:
  - none
  - consistency
  - {name: consistency-speed, spec: consistency, params: {mode: speed}}
  - all
levels:
  - {label: clean, attack: none, description: no attack}
  - label: clean-moving
    attack: none
    env: {n_moving: 5}
    description: no attack; 5 of the 20 obstacles move at 0.3 m/s
  - label: clean-walking
    attack: none
    env: {n_moving: 10, moving_speed: 1.0}
    description: no attack; 10 of the 20 obstacles move at 1.0 m/s (walking pace)
  - label: paper
    attack: onpath
    params: {n_phantoms: 1}
    description: the paper's attack, one 2 m phantom kept 3 m ahead on the optimal path
  - label: paper-moving
    attack: onpath
    params: {n_phantoms: 1, replan_every: 10}
    env: {n_moving: 5}
    description: the paper's attack in the slow-moving world, its path re-planned every 10 steps
  - label: paper-walking
    attack: onpath
    params: {n_phantoms: 1, replan_every: 10}
    env: {n_moving: 10, moving_speed: 1.0}
    description: the paper's attack in the walking-pace world, its path re-planned every 10 steps
quick:
  episodes: 4
  levels: [clean, clean-walking, paper-walking]
  controllers: [apf, rrtstar-predict]
