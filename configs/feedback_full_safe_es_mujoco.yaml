# Issue 29's falls goal: policies/feedback_full then, now tried/feedback_full_es_mujoco (ES on MuJoCo, 10.6 M steps; in Drake +0.737 m
# on experiment 3's 50 held-out episodes, 8 falls against its trot_rough_all prior's 6)
# continued with a fall costing 8 m of forward instead of 3. Its last generations fell in ~6 %
# of their 10 s training episodes (1 of 16) and walked ~0.8 m in each: at 3 m a fall cost under
# four episodes of progress. Generation 0's mean is feedback_full's mean (`--init-from`), σ₀ a
# little above the 0.025 it ended at.
# tqbot train --task feedback-full --algorithm es --config configs/feedback_full_safe_es_mujoco.yaml \
#     --engine mujoco --workers 2 --iterations 30 --max-wall 1800 \
#     --init-from policies/tried/feedback_full_es_mujoco --out out/train/feedback_full_safe
# Kept as policies/tried/feedback_full_safe_es_mujoco, not shipped: generation 19's mean,
# chosen on evaluation stream 6 (docs/validation_feedback_full_safe_drake.json); held out it
# fell no less than feedback_full (docs/learning.md).
env:
  prior: trot_rough_all
  observation_extras: [stance_weight, foot_contact]
  curriculum: {enabled: false}
es:
  population: 16
  sigma0: 0.04
  episodes_per_candidate: 16   # common starts on one tile per generation
  episode_s: 10.0
  inputs: {feedback: [foot_contact]}
  fitness: {feedback: forward}
  fall_penalty_m: 8.0
