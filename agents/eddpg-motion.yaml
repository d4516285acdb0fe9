# EDDPG that sees obstacle motion: eddpg.yaml plus obs_motion: true and
# the 8-env lever (n_envs 8, buffer 100k per env), as the shipped seeds were trained; its
# control is eddpg with --set n_envs=8 --set buffer_size=100000 (study motion).
algo: eddpg
total_timesteps: 1200000
n_envs: 8              # the 8-env lever (eddpg: 4); trained this way, see FIDELITY
learning_rate: 0.001
learning_rate_final: 0.0001  # linear decay over total_timesteps (null: constant), as ddpg
buffer_size: 100000    # transitions per env (800,000 in all, as with 4 x 200,000)
learning_starts: 5000
batch_size: 256
tau: 0.005
gamma: 0.99
train_freq: 1
gradient_steps: 2
net_arch: [64, 64]
optimizer_kwargs: {fused: true}  # fused Adam: ~3x faster updates on small nets (bench perf --train)
noise: {type: ou, sigma: 0.08, theta: 0.15, dt: 0.5}  # stationary std 0.15 = ddpg's Gaussian sigma
frame_stack: 2         # RL vectors per state (1 = the paper's single frame); see FIDELITY
obs_motion: true       # + each closest obstacle's world-frame displacement since the last step (agents/motion.py)
per: true
per_kwargs: {alpha: 0.6, beta0: 0.4, beta_steps: 1000000}  # beta_steps counts sampled transitions: beta = 1 after ~12,800 env steps with 8 envs (FIDELITY)
adversarial:
  p_attack: 0.25       # share of attacked training episodes (see FIDELITY)
  kind: onpath
  n_phantoms: [1, 2]
  size: [1.5, 2.5]     # m, phantom side
  lookahead: [2.0, 6.0]  # m; the paper level uses 3 m (near edge 2 m ahead)
  near_target: vanish
  ramp_steps: 0        # > 0: curriculum, p_attack rises linearly from 0 over this many env steps
eval: {freq: 20000, episodes: 100}
target: {clean: 0.9, attack: 0.9}
stop_on_target: false  # run the whole budget; the best validation checkpoint is kept
tensorboard: false     # true: SB3 also writes TensorBoard logs (pip install tensorboard)
env: {}
