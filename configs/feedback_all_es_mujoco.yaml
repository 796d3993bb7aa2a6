# Issue 29's budget for feedback-all: CMA-ES on MuJoCo's fast loop (its rough ground is
# Drake's since the midphase fix), evaluated in Drake at 1 ms. As the stumble reflex
# (configs/feedback_swing_es_mujoco.yaml) but acting on the 45 offsets, amplitudes and phases
# of feedback-all (stance and swing alike): a linear map of the four feet's measured
# contacts, on top of the trot_rough_all prior (generation 0), every episode on the full ±5 cm
# blocks (no curriculum: it is evaluated there; the curriculum-trained policies fell on the
# full blocks), nothing randomised (the ES envs draw the per-env randomisation once per run).
# tqbot train --task feedback-all --algorithm es --config configs/feedback_all_es_mujoco.yaml \
#     --engine mujoco --workers 2 --iterations 1000 --max-wall 4800 \
#     --out policies/tried/feedback_all_es_mujoco     # shipped as policies/feedback_all
env:
  prior: trot_rough_all
  observation_extras: [foot_contact]
  curriculum: {enabled: false}
es:
  population: 16
  sigma0: 0.1
  episodes_per_candidate: 16   # common starts on one tile per generation
  episode_s: 10.0
  # 4 features (the foot contacts) x 45 actions + 45 = 225 parameters.
  inputs: {feedback: [foot_contact]}
  fitness: {feedback: forward}
  # [m] per fall, as configs/feedback_full_es_mujoco.yaml (the reflex's run: 1.0, and it fell
  # in 17 of 50 held-out episodes in Drake against its prior's 6).
  fall_penalty_m: 3.0
