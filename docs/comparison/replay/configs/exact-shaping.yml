handover_gym/ShadowHandover-v2:
  batch_size: 512
  ent_coef: 0.01
  env_kwargs:
    observation: features
  frame_stack: 4
  gae_lambda: 0.95
  gamma: 1.0
  learning_rate: 0.0003
  n_envs: 16
  n_epochs: 10
  n_steps: 256
  n_timesteps: 1000000.0
  policy: MlpPolicy
  policy_kwargs:
    net_arch:
    - 64
    - 64
handover_train:
  asymmetric_critic: true
  checkpoint_freq: 100000
  eval_episodes: 200
  eval_freq: 100000
  normalize: true
  release_prior: 0.002
  replay_dataset: recordings/train-a.h5
  replay_shaping: exact
  validation_dataset: recordings/validation.h5
