# The headline cells of `resilience` at 200 episodes per cell: the blockade that evades the
# list checks, and the hiding and displacing list attacker, behind no defense, the two
# list checks it is built to evade and the scan that recovers what the list lacks. Same
# seeds as `resilience` (its 50 episodes are the first 50 here), the same 72-ray scan.
name: resilience-headline
description: >-
  RRT* and DDPG without a defense and behind the consistency, pop-in and scan defenses,
  clean and under the hide, shift and blockade attacks, at 200 episodes per cell.
seed: 0
episodes: 200
block: 25
episode_timeout_s: 300
env: {scan_rays: 72}
controllers: [rrtstar, ddpg]
defenses: [none, consistency, popin, scan]
levels:
  - {label: clean, attack: none, description: no attack}
  - label: hide
    attack: hide
    description: the real obstacles in the way ahead (8 m) removed from the obstacle list
  - label: shift
    attack: shift
    description: the real obstacles across the course shown displaced sideways, off it (up to 4 m)
  - label: blockade
    attack: blockade
    description: 8 world-fixed 2.5 m phantoms that cut or lengthen the route, shown first at the sensor edge
quick:
  episodes: 4
  levels: [clean, blockade]
  controllers: [ddpg]
