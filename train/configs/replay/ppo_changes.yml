# PPO on the electrodes' changes over 50-800 ms, on recordings: `handover train --algo ppo --config
# train/configs/replay/ppo_changes.yml --seed 0 --out runs/replay-c/ppo/seed-0`, from the repository
# root, after recording the files below (docs/policies.md, "The v3 campaign").  It is ppo_raw.yml
# with the observation `raw_changes` over 81 samples (the newest tared PDC and 19 electrodes of
# each finger, and their changes over the last 5, 10, 20, 40 and 80 samples: 360 inputs) and a
# wider net for them; the supervised classifier's pilot on the same inputs (docs/policies.md,
# "Changes over longer windows") chose them.
handover_gym/ShadowHandover-v3:
  policy: MlpPolicy
  n_envs: 256
  n_timesteps: !!float 1.0e6
  env_kwargs: {observation: raw_changes, window: 81}
  frame_stack: 1
  n_steps: 64
  batch_size: 4096
  n_epochs: 4
  gamma: 1.0
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  ent_coef: 0.01
  policy_kwargs: {net_arch: [256, 256]}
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
