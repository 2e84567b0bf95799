handover_gym/ShadowHandover-v3:
  batch_size: 4096
  ent_coef: 0.01
  env_kwargs:
    observation: features
  frame_stack: 4
  gae_lambda: 0.95
  gamma: 1.0
  learning_rate: 0.0003
  n_envs: 256
  n_epochs: 4
  n_steps: 64
  n_timesteps: 1000000.0
  policy: MlpPolicy
  policy_kwargs:
    net_arch:
    - 64
    - 64
handover_train:
  asymmetric_critic: false
  checkpoint_freq: 100000
  eval_episodes: 200
  eval_freq: 100000
  normalize: true
  release_prior: 0.002
  replay_dataset: recordings/train-v3.h5
  replay_shaping: none
  validation_dataset:
  - recordings/validation-v3.h5
  - recordings/validation-gentle-v3.h5
