# The PPO run of feedback-offset with the prior: rsl-rl's PPO (the thesis's learner) on top of
# the best constant offsets, its actor's last layer zeroed (iteration 0 is the prior) and a
# smaller initial exploration std (0.2 instead of 0.5: around a prior that already walks, 0.5
# action units is 0.075 rad of noise on every joint).
# tqbot train --task feedback-offset --envs 16 --workers 2 --config configs/feedback_offset_ppo.yaml
env:
  prior: constant_offsets
ppo:
  actor:
    distribution_cfg: {class_name: GaussianDistribution, init_std: 0.2, std_type: scalar}
