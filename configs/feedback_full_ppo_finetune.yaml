# 2026-12-24: the run this file started (policies/tried/feedback_full_ppo_mujoco_finetune)
# trained on the fall cost ALONE: until then a reward set given here replaced the default's
# whole, so it had no forward reward (its config.yaml shows it). Loaded now, this file layers
# the fall cost over the default reward, as it meant; to repeat the run as it was, give every
# other feedback term weight 0. The Drake figures below were measured with the curriculum in the
# evaluation, void where the run's own curriculum was on (docs/learning.md, "On the full
# blocks"; feedback_full there: +0.198 m, 41 falls of 50, against the prior's +0.365 m, 6).
# Issue 29: the feedback_full_ppo run (configs/feedback_full_ppo.yaml, 347,136 MuJoCo steps)
# fine-tuned for fewer falls. After Drake's terrain fix it walks +1.157 m in 20 s on experiment
# 3's 50 held-out ±5 cm episodes in Drake (its prior +0.365), but falls in 22 of them (the
# prior 6). Same actions, observations and reward but a fall costs 3 (dt·150) instead of 1,
# and the curriculum starts at ±4 cm (level 4 of 5: the evaluation's heights).
# tqbot train --task feedback-full --algorithm ppo --config configs/feedback_full_ppo_finetune.yaml \
#     --init-from policies/tried/feedback_full_ppo --engine mujoco \
#     --scenario configs/randomized.yaml --envs 32 --workers 2 --iterations 100000 \
#     --max-wall 4500 --out out/train/feedback_full_finetune
env:
  prior: trot_rough_all
  observation_extras: [stance_weight, foot_contact]
  curriculum: {enabled: true, levels: 5, start_level: 4, promote_forward_m: 0.3}
  rewards:
    feedback:
      termination: -150.0
ppo:
  num_steps_per_env: 24
  actor:
    distribution_cfg: {class_name: GaussianDistribution, init_std: 0.2, std_type: scalar}
