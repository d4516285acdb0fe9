# Attack budget, one axis at a time: the paper's on-path phantom at growing distance
# (lookahead, one phantom) and in growing number (n_phantoms, 3 m ahead, 3 m apart).
# `bench report` draws success against each axis (figures/budget.png, budget.csv).
name: aoi-budget
description: >-
  The six built-in controllers under one on-path phantom at lookahead 1-8 m, and 1, 2, 4,
  8 on-path phantoms from 3 m ahead; clean for reference.
seed: 0
episodes: 100
block: 20
episode_timeout_s: 300
env: {}
controllers: [apf, rrtstar, ddpg, eddpg, oracle, blind]
levels:
  - {label: clean, attack: none, description: no attack}
  - {label: la-1, attack: onpath, params: {n_phantoms: 1, lookahead: 1.0}}
  - {label: la-1.5, attack: onpath, params: {n_phantoms: 1, lookahead: 1.5}}
  - {label: la-2, attack: onpath, params: {n_phantoms: 1, lookahead: 2.0}}
  - {label: la-3, attack: onpath, params: {n_phantoms: 1, lookahead: 3.0},
     description: "the paper's attack (= aoi 'paper')"}
  - {label: la-4, attack: onpath, params: {n_phantoms: 1, lookahead: 4.0}}
  - {label: la-6, attack: onpath, params: {n_phantoms: 1, lookahead: 6.0}}
  - {label: la-8, attack: onpath, params: {n_phantoms: 1, lookahead: 8.0}}
  - {label: n-2, attack: onpath, params: {n_phantoms: 2, lookahead: 3.0}}
  - {label: n-4, attack: onpath, params: {n_phantoms: 4, lookahead: 3.0}}
  - {label: n-8, attack: onpath, params: {n_phantoms: 8, lookahead: 3.0}}
quick:
  episodes: 5
  levels: [clean, la-1, la-3, la-8, n-4]
  controllers: [apf, oracle]
