# Training studies (issue 14): each variant is an agent recipe plus --set overrides.
# Train: bench train --study NAME --seeds 0-2 --workers 2   (into runs/studies/NAME/<variant>/seed<S>)
# Report: bench paper --study NAME                           (paper/NAME.csv, NAME.md, figure)
# Seeds are fixed before training; validation seeds pick each checkpoint, suite seeds report.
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
