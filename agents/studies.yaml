# Training studies (issue 14): each variant is an agent recipe plus --set overrides.
# Train: bench train --study NAME --seeds 0-2 --workers 2   (into runs/studies/NAME/<variant>/seed<S>)
# Report: bench paper --study NAME                           (paper/NAME.csv, NAME.md, figure)
# Seeds are fixed before training; validation seeds pick each checkpoint, suite seeds report.
# shipped: true = the agent's shipped checkpoints (agents/checkpoints/<agent>), not trained here.
ablation:
  description: "EDDPG's three enhancements, one removed at a time (ddpg: all three off)"
  levels: [clean, paper]           # aoi levels evaluated on suite seeds
  baseline: eddpg                  # probability of improvement is against this variant
  variants:
    eddpg: {agent: eddpg}
    gaussian-noise: {agent: eddpg, set: ["noise.type=normal", "noise.sigma=0.15"]}
    no-per: {agent: eddpg, set: ["per=false"]}
    no-adversarial: {agent: eddpg, set: ["adversarial=null"]}
    ddpg: {agent: ddpg}
transfer:
  description: "which training attack generalises to which test attack (eddpg recipe)"
  levels: [clean, paper, onpath-close, onpath-2, onpath-4, static-1, static-3, clean-moving,
           paper-moving, leapfrog]   # every aoi level, plus resilience's leapfrog
  baseline: onpath
  variants:
    onpath: {agent: eddpg}
    static: {agent: eddpg, set: ["adversarial.kind=static"]}
    random: {agent: eddpg, set: ["adversarial.kind=random"]}
    leapfrog: {agent: eddpg, set: ["adversarial.kind=leapfrog"]}
    none: {agent: eddpg, set: ["adversarial=null"]}
motion:
  description: "does seeing obstacle motion let EDDPG tell the paper's phantom from a real obstacle? (issue 14 item 6; creep is the attack built against it)"
  levels: [clean, paper, onpath-close, onpath-2, static-1, clean-moving, paper-moving, leapfrog,
           creep]
  baseline: eddpg                  # the same recipe without the motion features
  variants:
    eddpg-motion: {agent: eddpg-motion, shipped: true}   # agents/checkpoints/eddpg-motion
    eddpg: {agent: eddpg}
    eddpg-shipped: {agent: eddpg, shipped: true}   # trained with the previous recipe (study recipe)
    ddpg-shipped: {agent: ddpg, shipped: true}
recipe:
  description: "the training recipe before issue 14 (4 envs, 2 updates per 4 env steps) against the shipped one (8 envs, 2 updates per 8 env steps)"
  levels: [clean, paper]
  baseline: eddpg-previous
  variants:
    ddpg-previous: {agent: ddpg, set: ["n_envs=4", "buffer_size=200000"]}
    ddpg: {agent: ddpg, vs: ddpg-previous}     # vs: the variant P(improvement) compares with
    eddpg-previous: {agent: eddpg, set: ["n_envs=4", "buffer_size=200000"]}
    eddpg: {agent: eddpg}
