# 2026-12-24: the run this file started (policies/tried/feedback_full_ppo_drake_finetune)
# trained on the fall cost ALONE: until then a reward set given here replaced the default's
# whole, so it had no forward reward (its config.yaml shows it). Loaded now, this file layers
# the fall cost over the default reward, as it meant; to repeat the run as it was, give every
# other feedback term weight 0. The Drake figures below were measured with the curriculum in the
# evaluation, void where the run's own curriculum was on (docs/learning.md, "On the full
# blocks"; feedback_full there: +0.198 m, 41 falls of 50, against the prior's +0.365 m, 6).
# Issue 29: feedback_full (PPO on MuJoCo, 347,136 steps; configs/feedback_full_ppo.yaml)
# fine-tuned in Drake at 1 ms, the evaluation's engine and step, on the moving tiles (Drake's
# blocks move since the terrain fix of 2026-12-22). The policy walks +1.157 m in 20 s on
# experiment 3's 50 held-out ±5 cm episodes in Drake (its prior +0.365) but falls in 22 (the
# prior 6); fine-tuned on MuJoCo for fewer falls (configs/feedback_full_ppo_finetune.yaml) it
# fell as often in Drake and went less far. Here: the same actions, observations and reward
# but a fall costs 3 (dt·150) instead of 1, the curriculum from ±4 cm (the evaluation's
# heights), and the exploration's std held at most 0.3 (the source ended at 0.27; on MuJoCo
# it grew to 0.64 and the training episodes fell again).
# 16 envs: a Drake env on the 48 x 48 tile holds ~1 GB (docs/speed.md); 32 did not fit here.
# With domain randomisation on (--scenario configs/randomized_fast.yaml) 94 % of the training
# episodes fell (mean 6.7 s long; 252 iterations, 96,768 steps, 861 s; stopped): Drake with
# randomised friction, payload, PD strength and latency is much harsher for this policy than
# MuJoCo was (there its episodes averaged 12 s at the end). This run is without it, as evaluated:
# tqbot train --task feedback-full --algorithm ppo --config configs/feedback_full_ppo_drake.yaml \
#     --init-from policies/tried/feedback_full_ppo --engine drake \
#     --scenario configs/plain_fast.yaml --envs 16 --workers 2 --iterations 100000 \
#     --max-wall 1800 --out out/train/feedback_full_drake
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
    distribution_cfg: {class_name: GaussianDistribution, init_std: 0.2, std_type: scalar,
                       std_range: [0.05, 0.3]}
