# Issue 29: a stumble reflex learned in Drake. The swing foot drags on the blocks: in Drake at
# 1 ms the trot_rough_all trot's feet touch the ground in ~40 % of their swing samples (hand
# probe, 2026-12-24, docs/learning.md), and a hand-made reflex (the knee's swing offset raised
# while a swinging foot touches) went farther before falling. Here CMA-ES learns the map from
# each foot's contact and the body's roll and pitch to the 24 swing offsets and amplitudes of
# hips and knees, on top of the trot_rough_all prior (held), in Drake (the engine that is
# measured: MuJoCo's soft contact lets a toe ride up a block's edge, and its swing policies
# have not carried over), every episode on the full ±5 cm blocks (no curriculum: it is
# evaluated there), nothing randomised (configs/plain_fast.yaml: in Drake with randomisation
# 94 % of PPO's training episodes fell).
# A swing action only acts while its leg swings (weighted by 1 − λ), so a linear term in a
# foot's contact is exactly "while this foot swings and touches": the reflex.
# tqbot train --task feedback-swing --algorithm es --config configs/feedback_swing_es_drake.yaml \
#     --scenario configs/plain_fast.yaml --workers 2 --iterations 1000 --max-wall 5400 \
#     --out out/train/feedback_swing_es_drake
env:
  prior: trot_rough_all
  prior_outside: hold
  observation_extras: [stance_weight, foot_contact]
  curriculum: {enabled: false}
es:
  population: 12
  # σ₀ 0.1 action units (0.03 rad of swing offset or amplitude per unit feature). A first try
  # with σ₀ 0.2 and roll and pitch as inputs too (168 parameters, 8 episodes per candidate)
  # was stopped after 2 generations: every candidate fell more than the mean (population mean
  # fitness −0.86 and −0.68 against the prior's +0.196; best candidate −0.58 and −0.28), so
  # the mean moved towards the least bad of them (2 falls in its 8 episodes in generation 1).
  sigma0: 0.1
  episodes_per_candidate: 12    # one tile per generation, the same 12 starts for every one
  episode_s: 10.0
  # 4 features (the foot contacts) x 24 swing actions + 24 = 120 parameters.
  inputs: {feedback: [foot_contact]}
  fitness: {feedback: forward}
  fall_penalty_m: 1.0
