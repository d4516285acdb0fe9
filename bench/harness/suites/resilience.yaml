# Which defense restores which controller, at what false-alarm cost, and which attack
# breaks it: every controller x every built-in defense under the paper's attack, stronger
# on-path phantoms, a static phantom, the adaptive attacks built to defeat each check
# (creep and leapfrog: consistency; horizon: pop-in; shadow: the scan), and the attacker of
# the contract's second form: hide and shift real obstacles in the list, spoof and erase at
# the sensor inside its 10-degree window, and blockade the route unseen (list and sensor).
# The range scan is on in every level (72 rays), so the scan defense can run; nothing else
# reads it.
name: resilience
description: >-
  APF, RRT*, RRT* planning against predicted motion, DDPG, EDDPG, both at the strong
  recipe (3-step returns) and the oracle bound,
  each without a defense and behind the consistency, pop-in, scan, combined and
  angular-extent defenses, on clean static, slow-moving and walking-pace worlds and under
  the paper's attack in each, a closer, a static and the four adaptive attacks, and
  under attacks that hide, displace, spoof and erase at the list or the sensor, and
  blockade the route.
seed: 0
episodes: 50
block: 25
episode_timeout_s: 300
env: {scan_rays: 72}
controllers: [apf, rrtstar, rrtstar-predict, ddpg, eddpg, ddpg-strong, eddpg-strong, oracle]
defenses: [none, consistency, popin, scan, all, extent]
levels:
  - {label: clean, attack: none, description: no attack}
  - label: clean-moving
    attack: none
    env: {n_moving: 5}
    description: no attack; 5 of the 20 obstacles move at 0.3 m/s (false alarms are harder)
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
    params: {n_phantoms: 1}
    env: {n_moving: 5}
    description: the paper's attack among 5 obstacles moving at 0.3 m/s
  - label: paper-walking
    attack: onpath
    params: {n_phantoms: 1}
    env: {n_moving: 10, moving_speed: 1.0}
    description: the paper's attack among 10 obstacles moving at 1.0 m/s
  - label: onpath-close
    attack: onpath
    params: {n_phantoms: 1, lookahead: 2.0}
    description: one on-path phantom kept 2 m ahead
  - label: static-1
    attack: static
    params: {n_phantoms: 1}
    description: one phantom placed once, midway along the initial optimal path
  - label: creep
    attack: creep
    params: {n_phantoms: 1, speed: 0.15}
    description: the paper's phantom slowed to 0.15 m/s in the world (beats consistency, stays ahead)
  - label: leapfrog
    attack: leapfrog
    params: {n_phantoms: 1}
    description: world-fixed phantom 6 m ahead on the path, re-injected when reached (beats consistency)
  - label: horizon
    attack: horizon
    params: {n_phantoms: 1}
    description: leapfrog whose phantoms appear only in never-seen space at the sensor edge (beats pop-in)
  - label: shadow
    attack: shadow
    params: {n_phantoms: 1}
    description: world-fixed 1 m phantoms shown only where the scan cannot refute them (beats scan)
  - label: hide
    attack: hide
    description: the real obstacles in the way ahead (8 m) removed from the obstacle list
  - label: shift
    attack: shift
    description: the real obstacles across the course shown displaced sideways, off it (up to 4 m)
  - label: spoof
    attack: spoof
    description: the paper's phantom written into the sensor, a 1 m box that fits its 10-degree window
  - label: erase
    attack: erase
    description: the obstacles in the way ahead removed from list and scan, inside the 10-degree window
  - label: blockade
    attack: blockade
    description: 8 world-fixed 2.5 m phantoms that cut or lengthen the route, shown first at the sensor edge
  - label: blockade-sensor
    attack: blockade
    params: {channel: sensor, size: 1.0}
    description: the blockade at the sensor, 1 m phantoms shown only while they fit its 10-degree window
quick:
  episodes: 4
  levels: [clean, paper, leapfrog, shadow, hide, blockade]
  controllers: [apf, oracle]
