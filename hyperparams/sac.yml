# rl-zoo3 hyperparameters for the residual ids (their defaults: 10 s episodes of 1000 agent
# steps, the agent at 100 Hz on top of the analytic controller):
#   python -m rl_zoo3.train --algo sac --env lc_envs/FrictionArmResidual-v0 --gym-packages lc_envs \
#       --conf-file hyperparams/sac.yml
lc_envs/ElasticArmResidual-v0: &residual
  n_timesteps: !!float 1e5
  policy: MlpPolicy
  normalize: true
  learning_rate: !!float 3e-4
  buffer_size: 200000
  learning_starts: 2000
  batch_size: 256
  gamma: 0.99
  policy_kwargs: "dict(net_arch=[64, 64])"
lc_envs/FrictionArmResidual-v0: *residual
