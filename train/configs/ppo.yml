# PPO on the `features` observation, rl-zoo3's format (python -m rl_zoo3.train --algo ppo
# --env handover_gym/ShadowHandover-v2 --gym-packages handover_gym --conf-file train/configs/ppo.yml)
handover_gym/ShadowHandover-v1: &hyperparams
  policy: MlpPolicy
  n_envs: 8               # 2 blocks of 4 (the batched vector env: this process and one worker)
  n_timesteps: !!float 1.0e5
  env_wrapper: train.wrappers.CollapseAfterRelease
  env_kwargs: {observation: features}
  frame_stack: 4          # 4 windows (40 ms apart): how the load evolves over the last 0.08 s
  n_steps: 256            # x 8 envs = 2048 steps (~6 episodes) per update
  batch_size: 256
  n_epochs: 10
  gamma: 0.995            # horizon ~200 steps = 2 s, the pull's patience
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  ent_coef: 0.01          # keeps p(release) from collapsing to 0 before a pull's reward is seen
  policy_kwargs: {net_arch: [64, 64]}
# v2 (the default, train.ENV_ID) starts from v1's settings (issue 18: the world changed, not the agent)
handover_gym/ShadowHandover-v2: *hyperparams
# read by train/train.py only (rl-zoo3 reads the env id's entry); see its module docstring
handover_train:
  release_prior: 0.02     # ~1 release per 50 steps (0.005 never released on v1: its pilot)
  eval_freq: 10000
  eval_episodes: 40
  checkpoint_freq: 10000
