# The run of policies/tried/feedback_full_ppo_drake_prior (policies/feedback_full until the ES
# run replaced it; 2026-12-24: 1,089,792 steps in 84 min; docs/learning.md,
# "PPO from the prior on the full blocks"): +0.324 m, 14 falls of 50 on the full blocks against
# the prior's +0.365 m, 6 falls.
# Issue 29, after the evaluation fix of 2026-12-24 (every evaluation on the full blocks; before
# it, runs trained with the curriculum were measured on their own lowered blocks): PPO in Drake
# at 1 ms on the evaluation's own ground, residual on the trot_rough_all prior from iteration 0
# (the actor's last layer zeroed: it starts as the prior, not as feedback_full, which on the
# full ±5 cm walks +0.198 m and falls in 41 of 50 against the prior's +0.365 m and 6).
# Every training episode on the full blocks (curriculum off). The reward is brought to what the
# evaluation measures, net forward and falls:
# - the default's per-episode terms for the prior on these blocks (experiment 3's 50 held-out
#   episodes, full blocks) are forward +0.366, yaw rate -4.38, roll/pitch rate -0.21, air time
#   -0.25, the rest -0.08: the yaw-rate penalty (ω_z², weight -0.5) outweighs the progress
#   twelvefold, and with legged_gym's only_positive clipping an episode's clipped step sum is
#   +0.25, two thirds of its forward term. Here the yaw rate weighs -0.1 (-0.88 an episode) and
#   nothing is clipped. (Chosen from the stream-11 evaluation's figures, +0.39 against -3.93,
#   before that was found to have run the curriculum; the full-block figures say the same.)
# - a fall costs 5 (dt·250: ~14 of the prior's episodes' net forward, ~3.5 episodes' worth of
#   every penalty), so ending an episode early never pays (what the clipping was for).
# Updates small and steady as in feedback_full_ppo_drake_fixed (48 steps × 16 envs, learning
# rate 1e-4, no entropy bonus), exploration std 0.1 (at most 0.15) around a prior that walks.
# tqbot train --task feedback-full --algorithm ppo --config configs/feedback_full_ppo_drake_prior.yaml \
#     --engine drake --scenario configs/plain_fast.yaml --envs 16 --workers 2 \
#     --iterations 100000 --max-wall 5100 --out out/train/feedback_full_drake_prior
env:
  prior: trot_rough_all
  observation_extras: [stance_weight, foot_contact]
  curriculum: {enabled: false}
  only_positive_rewards: false
  rewards:
    feedback:
      yaw_rate: -0.1
      termination: -250.0
ppo:
  num_steps_per_env: 48
  actor:
    distribution_cfg: {class_name: GaussianDistribution, init_std: 0.1, std_type: scalar,
                       std_range: [0.05, 0.15]}
  algorithm: {learning_rate: 0.0001, entropy_coef: 0.0}
