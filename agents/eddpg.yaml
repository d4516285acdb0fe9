# Enhanced DDPG: OU noise + prioritized replay + adversarial training (paper Sec. III).
# Each enhancement has its own switch: noise.type (ou|normal), per (true|false),
# adversarial (a table, or null for clean training).
algo: eddpg
total_timesteps: 1200000
n_envs: 4              # DummyVecEnv, one process (8 is 2x faster and costs competence: FIDELITY)
learning_rate: 0.001
learning_rate_final: 0.0001  # linear decay over total_timesteps (null: constant), as ddpg
buffer_size: 200000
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
per: true
per_kwargs: {alpha: 0.6, beta0: 0.4, beta_steps: 1000000}  # beta_steps counts sampled transitions: beta = 1 after ~8,900 env steps (FIDELITY)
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
