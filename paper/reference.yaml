# The paper's Table I ("Trustworthy Cyber-Resilient Reinforcement Learning for Secure
# Navigation under Adversarial Attack", Sec. V), keyed by our controller names.
# The paper gives success rates as percentages and steps to target only as words with
# a rough number ("High (>450 steps)"); `steps` keeps the paper's wording, `steps_value`
# the number, `steps_relation` whether it is a bound (">") or approximate ("~").
source: "Table I, Sec. V (one phantom obstacle continuously placed on the optimal path)"
level: paper            # the suite level that reproduces the paper's attack
episodes: null          # the paper does not say how many evaluation episodes
controllers:
  apf:
    label: APF
    success_rate: 0.30
    steps: "High (>450 steps)"
    steps_value: 450
    steps_relation: ">"
    stability: "Sensitive to local minima"
  ddpg:
    label: Gaussian DDPG
    success_rate: 0.85
    steps: "Medium (~150 steps)"
    steps_value: 150
    steps_relation: "~"
    stability: "Converged, No Adversarial Training"
  eddpg:
    label: Proposed EDDPG
    success_rate: 0.98
    steps: "Low (~100 steps)"
    steps_value: 100
    steps_relation: "~"
    stability: "Stable, Adversarial Training"
