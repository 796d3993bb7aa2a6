# Issue 29: the stumble reflex (policies/tried/feedback_swing_es_mujoco: +0.949 m in Drake on
# the 50 held-out episodes against the trot_rough_all prior's +0.364, but 17 falls against 6)
# continued as feedback-full, on MuJoCo, with the falls weighted three times as much.
# Generation 0's mean is the reflex (`tqbot train --init-from`, tqbot_drake/rl/es.py
# `warm_start`): its 24 swing actions from the reflex's map, the 45 offsets, amplitudes and
# phases acted on from the prior (which the reflex held) — now also a linear map of the foot
# contacts, so a stance can answer a stumble (12 of the reflex's 17 Drake falls were a trunk
# segment touching a block, 5 a tilt; the prior's 6: 3 and 3).
# tqbot train --task feedback-full --algorithm es --config configs/feedback_full_es_mujoco.yaml \
#     --engine mujoco --workers 2 --iterations 1000 --max-wall 5700 \
#     --init-from policies/tried/feedback_swing_es_mujoco \
#     --out out/train/feedback_full_es_mujoco     # policies/feedback_full until 2026-12-24's
#     continuation (configs/feedback_full_robust_es_mujoco.yaml); now tried/feedback_full_es_mujoco
env:
  prior: trot_rough_all
  observation_extras: [stance_weight, foot_contact]
  curriculum: {enabled: false}  # the reflex it starts from walks the full blocks already
es:
  population: 16
  # σ₀ 0.08 (the reflex ended at σ 0.094): per unit contact 0.012 rad of stance offset or
  # amplitude, 0.06 rad of phase, 0.024 rad of swing offset or amplitude.
  sigma0: 0.08
  episodes_per_candidate: 16   # common starts on one tile per generation, as the reflex's
  episode_s: 10.0
  # 4 features (the foot contacts) x 69 actions + 69 = 345 parameters.
  inputs: {feedback: [foot_contact]}
  fitness: {feedback: forward}
  # [m] per fall (the reflex's run: 1.0). Its mean fell in ~9 % of its 10 s training episodes
  # and walked ~0.7 m in each: at 1.0 a fall cost less than 1.5 episodes of progress.
  fall_penalty_m: 3.0
