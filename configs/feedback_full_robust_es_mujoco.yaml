# Issue 29's falls goal, a second try: the 10.6 M-step feedback_full (ES on MuJoCo; now
# policies/tried/feedback_full_es_mujoco; in Drake +0.737 m on experiment 3's 50 held-out
# episodes, 8 falls against its trot_rough_all prior's 6, 5 of them a tilt beyond the fall
# angle) reads only the four foot contacts: it cannot see itself tipping. Continued here with
# the IMU's roll, pitch and body rate as inputs as well (their weights start at zero:
# generation 0's mean is its source's, `warm_start`), domain randomisation on (`--scenario
# configs/randomized.yaml`: the feet's friction, a payload, the PD strength, 0-2 ticks of
# latency) so that what it learns does not lean on MuJoCo's contact alone, and a fall costing
# 8 m (tried/feedback_full_safe_es_mujoco's).
# tqbot train --task feedback-full --algorithm es --config configs/feedback_full_robust_es_mujoco.yaml \
#     --scenario configs/randomized.yaml --engine mujoco --workers 2 --iterations 45 \
#     --max-wall 2700 --init-from policies/tried/feedback_full_es_mujoco \
#     --out out/train/feedback_full_robust
# Shipped as policies/feedback_full (2026-12-24): 37 generations, 4,743,949 env steps; its last
# mean, chosen on evaluation stream 6 (docs/validation_feedback_full_robust_drake.json); on
# experiment 3 in Drake +0.617 m, 4 falls against the prior's +0.364 m, 6 (docs/learning.md).
env:
  prior: trot_rough_all
  observation_extras: [stance_weight, foot_contact]
  curriculum: {enabled: false}
es:
  population: 16
  sigma0: 0.04
  episodes_per_candidate: 16   # common starts on one tile per generation
  episode_s: 10.0
  # 9 features (4 foot contacts, roll and pitch, 3 body rates) x 69 actions + 69 = 690
  # parameters; a unit feature is a contact, 0.1 rad of tilt or 1 rad/s.
  inputs: {feedback: [foot_contact, attitude, angular_velocity]}
  fitness: {feedback: forward}
  fall_penalty_m: 8.0
