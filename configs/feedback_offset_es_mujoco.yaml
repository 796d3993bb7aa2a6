# Issue 29's budget for feedback-offset: CMA-ES on MuJoCo's fast loop, evaluated in Drake at
# 1 ms. As configs/feedback_all_es_mujoco.yaml but acting on the 15 offsets F^x alone: a
# linear map of the four feet's measured contacts on top of the trot_rough_all prior
# (generation 0), the prior's hip amplitudes and knee phases held constant under it
# (env.prior_outside: hold), every episode on the full ±5 cm blocks (no curriculum), nothing
# randomised (the ES envs draw the per-env randomisation once per run).
# tqbot train --task feedback-offset --algorithm es --config configs/feedback_offset_es_mujoco.yaml \
#     --engine mujoco --workers 2 --iterations 78 --max-wall 4800 \
#     --out policies/tried/feedback_offset_es_mujoco     # shipped as policies/feedback_offset
env:
  prior: trot_rough_all
  prior_outside: hold
  observation_extras: [foot_contact]
  curriculum: {enabled: false}
es:
  population: 16
  sigma0: 0.1
  episodes_per_candidate: 16   # common starts on one tile per generation
  episode_s: 10.0
  # 4 features (the foot contacts) x 15 actions + 15 = 75 parameters.
  inputs: {feedback: [foot_contact]}
  fitness: {feedback: forward}
  fall_penalty_m: 3.0          # [m] per fall, as configs/feedback_full_es_mujoco.yaml
