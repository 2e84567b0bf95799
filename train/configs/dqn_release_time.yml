# DQN with release-time exploration (train.exploration.ReleaseTimeDQN): `python train/train.py
# --algo dqn --config train/configs/dqn_release_time.yml ...`.  rl-zoo3 has no such exploration:
# its `--algo dqn` with this file trains plain DQN with no exploration at all (epsilon 0).
handover_gym/ShadowHandover-v1: &hyperparams
  policy: MlpPolicy
  n_envs: 8                 # 2 blocks of 4 (the batched vector env: this process and one worker)
  n_timesteps: !!float 1.0e5
  env_wrapper: train.wrappers.CollapseAfterRelease
  env_kwargs: {observation: features}
  frame_stack: 4
  buffer_size: 100000
  learning_starts: 5000     # gradient steps start here; the behaviour is release-time's from step 0
  batch_size: 64
  train_freq: 1
  gradient_steps: 2
  target_update_interval: 2000
  gamma: 0.995
  learning_rate: !!float 5e-4
  exploration_initial_eps: 0.0   # no epsilon-greedy: the one exploratory release per episode
  exploration_final_eps: 0.0
  policy_kwargs: {net_arch: [64, 64]}
# v2 (the default, train.ENV_ID) starts from v1's settings (issue 18: the world changed, not the agent)
handover_gym/ShadowHandover-v2: *hyperparams
handover_train:
  exploration: release-time
  release_time_max_step: 800  # T ~ U[0, 8 s): the validation pulls start at 0.6-10.6 s (median 3.9)
  release_q_offset: 0.3
  eval_freq: 10000
  eval_episodes: 40
  checkpoint_freq: 10000
