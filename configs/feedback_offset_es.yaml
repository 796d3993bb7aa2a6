# The ES run of feedback-offset: a linear policy on top of the best constant offsets.
# tqbot train --task feedback-offset --algorithm es --config configs/feedback_offset_es.yaml \
#     --scenario aligned --workers 2 --iterations 1000 --max-wall 7200
env:
  prior: constant_offsets       # tqbot prior-search's result (tqbot_drake/rl/priors)
es:
  population: 12
  sigma0: 0.15
  episodes_per_candidate: 4     # on one tile per generation, own starts and headings
  episode_s: 10.0
  # The body's roll and pitch (balance on the blocks) and the gait's phase as cos/sin (an
  # offset that follows the stride: more knee in swing where the feet catch the block faces):
  # 4 features x 15 + 15 = 75 parameters.
  inputs: {feedback: [attitude, gait_phase]}
  fitness: {feedback: forward}
  fall_penalty_m: 1.0
