# Training studies: each variant is an agent recipe plus --set overrides.
# Train: bench train --study NAME --seeds 0-2 --workers 2   (into runs/studies/NAME/<variant>/seed<S>)
# Report: bench paper --study NAME                           (paper/NAME.csv, NAME.md, figure)
# Seeds are fixed before training; validation seeds pick each checkpoint, suite seeds report.
# shipped: true = the agent's shipped checkpoints (agents/checkpoints/<agent>), not trained here;
# from: STUDY/VARIANT = that variant's seeds (the same agent and set), not trained again.
ablation:
  description: "EDDPG's three enhancements, one removed at a time (ddpg: all three off)"
  levels: [clean, paper]           # aoi levels evaluated on suite seeds
  baseline: eddpg                  # probability of improvement is against this variant
  variants:
    eddpg: {agent: eddpg, shipped: true}   # agents/checkpoints/eddpg
    gaussian-noise: {agent: eddpg, set: ["noise.type=normal", "noise.sigma=0.15"]}
    no-per: {agent: eddpg, set: ["per=false"]}
    no-adversarial: {agent: eddpg, set: ["adversarial=null"]}
    ddpg: {agent: ddpg, shipped: true}
transfer:
  description: "which training attack generalises to which test attack (eddpg recipe)"
  levels: [clean, paper, onpath-close, onpath-2, onpath-4, static-1, static-3, clean-moving,
           paper-moving, leapfrog]   # every aoi level, plus resilience's leapfrog
  baseline: onpath
  variants:
    onpath: {agent: eddpg, shipped: true}   # the shipped eddpg trains on onpath
    static: {agent: eddpg, set: ["adversarial.kind=static"]}
    random: {agent: eddpg, set: ["adversarial.kind=random"]}
    leapfrog: {agent: eddpg, set: ["adversarial.kind=leapfrog"]}
    none: {agent: eddpg, set: ["adversarial=null"], from: ablation/no-adversarial}
motion:
  description: "does seeing obstacle motion let EDDPG tell the paper's phantom from a real obstacle? (creep is the attack built against it)"
  levels: [clean, paper, onpath-close, onpath-2, static-1, clean-moving, paper-moving, leapfrog,
           creep]
  baseline: eddpg-8env             # eddpg-motion's recipe without the motion features
  variants:
    eddpg-motion: {agent: eddpg-motion, shipped: true}   # agents/checkpoints/eddpg-motion (8 envs)
    eddpg-8env: {agent: eddpg, set: ["n_envs=8", "buffer_size=100000"], from: recipe/eddpg-8env}
    eddpg: {agent: eddpg, shipped: true}   # the shipped eddpg (4 envs)
    ddpg: {agent: ddpg, shipped: true}
recipe:
  description: "the shipped training recipe (4 envs, 2 updates per 4 env steps, 1.2M steps) against two 2x levers: 8 envs (2 updates per 8 env steps) and half the steps"
  levels: [clean, paper]
  baseline: eddpg
  variants:
    ddpg: {agent: ddpg, shipped: true}   # agents/checkpoints/ddpg
    ddpg-8env: {agent: ddpg, set: ["n_envs=8", "buffer_size=100000"], vs: ddpg}  # vs: its own baseline
    eddpg: {agent: eddpg, shipped: true}   # agents/checkpoints/eddpg
    eddpg-8env: {agent: eddpg, set: ["n_envs=8", "buffer_size=100000"]}
    eddpg-600k: {agent: eddpg, set: ["total_timesteps=600000"]}  # half the steps (and the lr decay over them): half the CPU of a run
competence:
  description: "what makes a learned controller as competent as the planners: the algorithm, the width, n-step returns, the budget and how many obstacles it observes, one lever at a time on the ddpg recipe"
  levels: [clean, paper]
  baseline: ddpg
  variants:
    ddpg: {agent: ddpg, shipped: true}   # agents/checkpoints/ddpg ([64, 64], 1M steps)
    td3: {agent: ddpg, set: ["td3=true"]}
    wide: {agent: ddpg, set: ["net_arch=[256, 256]"]}   # ~3x the CPU per step of [64, 64] (bench perf lever wide_256)
    n-step: {agent: ddpg, set: ["n_step=3"]}
    obs-10: {agent: ddpg, set: ["env.n_closest=10"]}   # the controller rebuilds its vector in 5-obstacle suites
    budget-2x: {agent: ddpg, set: ["total_timesteps=2000000"]}
    td3-n-step: {agent: ddpg, set: ["td3=true", "n_step=3"]}   # the two levers that lifted clean competence, together
    n-step-2x: {agent: ddpg, set: ["n_step=3", "total_timesteps=2000000"]}   # the two levers closest to the target, together
ablation-strong:
  description: "EDDPG's three enhancements, one removed at a time, at the strong recipe (3-step returns; ddpg-strong: all three off)"
  levels: [clean, paper]
  baseline: eddpg-strong
  variants:
    eddpg-strong: {agent: eddpg-strong, shipped: true}   # agents/checkpoints/eddpg-strong
    gaussian-noise: {agent: eddpg-strong, set: ["noise.type=normal", "noise.sigma=0.15"]}
    no-per: {agent: eddpg-strong, set: ["per=false"]}
    no-adversarial: {agent: eddpg-strong, set: ["adversarial=null"]}
    ddpg-strong: {agent: ddpg-strong, shipped: true}   # agents/checkpoints/ddpg-strong
