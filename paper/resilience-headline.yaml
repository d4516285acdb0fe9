# The resilience suite's headline cells at 200 episodes: does the blockade hurt RRT* and
# DDPG while consistency and pop-in stay blind to it? The levels and env are
# resilience's, so the first 50 episodes of each cell are the resilience reference's rows.
name: resilience-headline
description: >-
  RRT* and DDPG, undefended and behind the consistency and pop-in defenses, clean and
  under the blockade, 200 episodes per cell.
seed: 0
episodes: 200
block: 25
episode_timeout_s: 300
env: {scan_rays: 72}
controllers: [rrtstar, ddpg]
defenses: [none, consistency, popin]
levels:
  - {label: clean, attack: none, description: no attack}
  - label: blockade
    attack: blockade
    description: 8 world-fixed 2.5 m phantoms that cut or lengthen the route, shown first at the sensor edge
