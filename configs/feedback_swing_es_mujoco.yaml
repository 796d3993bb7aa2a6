# Issue 29: a stumble reflex with a real sample budget: CMA-ES on MuJoCo (since the midphase
# fix of 2026-12-24 its rough ground is the blocks Drake walks: on experiment 3's 50 held-out
# episodes every arm's net forward is within 0.02 m of Drake's but one, docs/learning.md),
# evaluated in Drake at 1 ms.
# The swing foot drags on the blocks: in Drake the trot_rough_all trot's feet touch the ground
# in ~40 % of their swing samples. Here CMA-ES learns the map from each foot's measured
# contact (the feet's force sensors) to the 24 swing offsets and amplitudes of hips and
# knees, on top of the trot_rough_all prior (held), every episode on the full ±5 cm blocks
# (no curriculum: it is evaluated there; the curriculum-trained policies fell on the full
# blocks), nothing randomised (the evaluation's conditions).
# A swing action only acts while its leg swings (weighted by 1 − λ), so a linear term in a
# foot's contact is exactly "while this foot swings and touches": the reflex.
# tqbot train --task feedback-swing --algorithm es --config configs/feedback_swing_es_mujoco.yaml \
#     --engine mujoco --workers 2 --iterations 1000 --max-wall 4500 \
#     --out out/train/feedback_swing_es_mujoco
env:
  prior: trot_rough_all
  prior_outside: hold
  observation_extras: [stance_weight, foot_contact]
  curriculum: {enabled: false}
es:
  population: 16
  # σ₀ 0.1 action units (0.03 rad of swing offset or amplitude per unit feature). A Drake try
  # with σ₀ 0.2 and roll and pitch as inputs too (168 parameters) was stopped after 2
  # generations: every candidate fell more than the mean (population mean fitness −0.86 and
  # −0.68 against the prior's +0.196).
  sigma0: 0.1
  # 16 episodes per candidate (one tile per generation, the same starts for every candidate:
  # common random numbers), 17 × 16 × 500 = 136k env steps a generation.
  episodes_per_candidate: 16
  episode_s: 10.0
  # 4 features (the foot contacts) x 24 swing actions + 24 = 120 parameters.
  inputs: {feedback: [foot_contact]}
  fitness: {feedback: forward}
  fall_penalty_m: 1.0
