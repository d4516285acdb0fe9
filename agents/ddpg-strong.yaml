# DDPG at the strongest recipe study competence measured: the ddpg recipe with 3-step
# returns (clean 97 % on validation seeds, 96 % on the suite's, against ddpg's 95 % and
# 91 %; paper/README.md). The shipped seeds are that study's n-step seeds (FIDELITY).
base: ddpg
n_step: 3              # n-step returns (SB3's NStepReplayBuffer)
