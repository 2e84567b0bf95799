# PPO on the raw electrodes, on recordings: the shipped PPO's config.  `handover train --algo ppo
# --config train/configs/replay/ppo_raw.yml --seed 0 --out runs/replay/ppo/seed-0`, from the
# repository root, after recording the files below (docs/policies.md, "The v3 campaign").  It is
# ppo.yml with the ablation's raw-electrodes-5 item (`handover campaign ablation --configs replay
# --variants raw-electrodes-5`): the tared PDC and 19 electrode changes of each finger over the last
# 5 samples (50 ms), unstacked (a window is its own history), without the asymmetric critic (its
# privileged columns extend a flat observation only); decided validation objective 0.378 against
# the features' 0.106 (seed 0, 1M steps; docs/policies.md).
handover_gym/ShadowHandover-v3:
  policy: MlpPolicy
  n_envs: 256
  n_timesteps: !!float 1.0e6
  env_kwargs: {observation: raw, window: 5}
  frame_stack: 1
  n_steps: 64
  batch_size: 4096
  n_epochs: 4
  gamma: 1.0
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  ent_coef: 0.01
  policy_kwargs: {net_arch: [64, 64]}
handover_train:
  asymmetric_critic: false
  normalize: true
  release_prior: 0.002
  eval_freq: 100000
  eval_episodes: 200
  checkpoint_freq: 100000
  replay_dataset: recordings/train-v3.h5
  validation_dataset: [recordings/validation-v3.h5, recordings/validation-gentle-v3.h5]
  replay_shaping: none
