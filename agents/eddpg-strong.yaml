# EDDPG at the strong recipe: the eddpg recipe (OU noise, prioritized replay, adversarial
# training) with ddpg-strong's 3-step returns, so the two differ only in EDDPG's three
# enhancements, as eddpg and ddpg do.
base: eddpg
n_step: 3              # n-step returns on prioritized replay (agents.per.NStepPrioritizedReplayBuffer)
