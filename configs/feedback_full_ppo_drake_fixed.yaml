# 2026-12-24: the run this file started (policies/tried/feedback_full_ppo_drake_fixed) trained
# on the fall cost ALONE: until then a reward set given here replaced the default's whole, so it
# had no forward reward (its config.yaml shows it). Loaded now, this file layers the fall cost
# over the default reward, as it meant; to repeat the run as it was, give every other feedback
# term weight 0. The Drake figures below were measured with the curriculum in the evaluation,
# void where the run's own curriculum was on (docs/learning.md, "On the full blocks";
# feedback_full there: +0.198 m, 41 falls of 50, against the prior's +0.365 m, 6).
# Issue 29: feedback_full fine-tuned in Drake at 1 ms on the evaluation's ground, the whole
# ±5 cm (curriculum off), for fewer falls. Last fine-tune (configs/feedback_full_ppo_drake.yaml,
# curriculum from ±4 cm, a fall costing 3) went further and fell more (+1.587 m, 42 falls of
# 50): a fall lowered that env's blocks, so the ground was easiest right after a fall. Here
# every training episode is on the full blocks and a fall costs 5 (dt·250; the forward reward
# of an episode is its net forward, so ~14 of the prior's episodes on the held-out tiles, 0.365 m).
# Tried first with a fall costing 6, the std held at most 0.3 and the default PPO (3e-4, 24
# steps x 16 envs = 384 samples per update, entropy 0.001): the training episodes' mean length
# rose 140 -> 470 steps by iteration 100, then fell to 180 by iteration 300 (the std 0.27 ->
# 0.30, the mean episode reward -5.8: almost every episode fell; stopped after 20 min). So
# here the updates are smaller and less noisy: twice the rollout (48 steps, 768 samples),
# a third of the learning rate, no entropy bonus, and the exploration's std at most 0.15.
# tqbot train --task feedback-full --algorithm ppo --config configs/feedback_full_ppo_drake_fixed.yaml \
#     --init-from policies/tried/feedback_full_ppo --engine drake \
#     --scenario configs/plain_fast.yaml --envs 16 --workers 2 --iterations 100000 \
#     --max-wall 3300 --out out/train/feedback_full_drake_fixed
env:
  prior: trot_rough_all
  observation_extras: [stance_weight, foot_contact]
  curriculum: {enabled: false}
  rewards:
    feedback:
      termination: -250.0
ppo:
  num_steps_per_env: 48
  actor:
    distribution_cfg: {class_name: GaussianDistribution, init_std: 0.2, std_type: scalar,
                       std_range: [0.05, 0.15]}
  algorithm: {learning_rate: 0.0001, entropy_coef: 0.0}
