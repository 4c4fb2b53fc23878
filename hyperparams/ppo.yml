# rl-zoo3 hyperparameters for the residual ids (10 s episodes of 1000 agent steps, the agent at
# 100 Hz on top of the analytic controller)
#   python -m rl_zoo3.train --algo ppo --env lc_envs/FrictionArmResidual-v0 --gym-packages lc_envs \
#       --conf-file hyperparams/ppo.yml
lc_envs/ElasticArmResidual-v0: &residual
  n_timesteps: !!float 2e5
  policy: MlpPolicy
  normalize: true
  n_envs: 1
  n_steps: 2048
  batch_size: 64
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  # a residual explores near zero: std exp(-2) ≈ 0.14 of the action range
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-2.0)"
lc_envs/FrictionArmResidual-v0: *residual
