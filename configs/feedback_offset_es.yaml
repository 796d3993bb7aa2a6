# The ES run of feedback-offset: a linear policy on top of the best constant offsets.
# tqbot train --task feedback-offset --algorithm es --config configs/feedback_offset_es.yaml
env:
  prior: constant_offsets       # tqbot prior-search's result (tqbot_drake/rl/priors)
es:
  population: 16
  sigma0: 0.15
  episodes_per_candidate: 6     # on one tile per generation, own starts and headings
  episode_s: 10.0
  inputs: {feedback: [attitude, angular_velocity, gait_phase]}  # 7 features x 15 + 15 = 120
  fitness: {feedback: forward}
  fall_penalty_m: 1.0
