# Gaussian DDPG, the paper's baseline: trained on the clean env only.
algo: ddpg
total_timesteps: 1000000
n_envs: 4              # DummyVecEnv, one process (8 is 2x faster and costs competence: FIDELITY)
learning_rate: 0.001
learning_rate_final: 0.0001  # linear decay over total_timesteps (null: constant); see FIDELITY
buffer_size: 200000
learning_starts: 5000
batch_size: 256
tau: 0.005
gamma: 0.99
train_freq: 1          # vec-env steps between updates (= n_envs transitions)
gradient_steps: 2      # updates per train_freq
net_arch: [64, 64]
optimizer_kwargs: {fused: true}  # fused Adam: ~3x faster updates on small nets (bench perf --train)
noise: {type: normal, sigma: 0.15}
frame_stack: 1         # RL vectors per state (1 = the paper's single frame)
per: false
adversarial: null      # clean training
eval: {freq: 20000, episodes: 100}
target: {clean: 0.9}
stop_on_target: false  # run the whole budget; the best validation checkpoint is kept
tensorboard: false     # true: SB3 also writes TensorBoard logs (pip install tensorboard)
env: {}
