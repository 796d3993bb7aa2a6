# Issue 29, PPO in Drake on the moving tiles (after the terrain fix of 2026-12-22 Drake's
# blocks move, so a Drake run finally sees the curriculum's heights and many tiles):
# residual on the trot_rough_all prior as configs/feedback_full_ppo.yaml (69 actions with the
# swing ones, stance weights and foot contacts observed, the actor's last layer zeroed:
# iteration 0 is the prior), at 1 ms, the evaluation's step.
#
# The reward changed from the default's: with it, the prior's per-step penalties (the yaw
# rate's alone -4.38 per 20 s episode against +0.36 of forward progress, measured in
# experiment 3) outweigh the progress in almost every step, so only_positive_rewards clips
# nearly every step to 0 (the prior's mean return 0.127 where its terms sum to -4.67): the
# gradient then sees only rare steps. Here the return is the episode's net forward, small
# rate penalties, 1 per fall, nothing clipped (the terms stay below the progress: falling
# early does not pay).
# tqbot train --task feedback-full --algorithm ppo --config configs/feedback_full_ppo_drake.yaml \
#     --engine drake --scenario configs/randomized_fast.yaml --envs 32 --workers 2 \
#     --iterations 100000 --max-wall 5400 --out out/train/feedback_full_drake
env:
  prior: trot_rough_all
  observation_extras: [stance_weight, foot_contact]
  # the evaluation's heights: from ±4 cm, up after a 0.3 m episode without a fall
  curriculum: {enabled: true, levels: 5, start_level: 4, promote_forward_m: 0.3}
  only_positive_rewards: false
  rewards:
    feedback:
      forward_velocity: 1.0
      yaw_rate: -0.02
      roll_pitch_rate: -0.02
      vertical_velocity: -0.005
      joint_acceleration: -2.5e-7
      feet_air_time: 0.0
      action_rate: -0.005
      body_collision: -1.0
      termination: -50.0
ppo:
  num_steps_per_env: 24
  actor:
    distribution_cfg: {class_name: GaussianDistribution, init_std: 0.2, std_type: scalar}
  algorithm:
    schedule: adaptive
    learning_rate: 0.0003
    desired_kl: 0.01
