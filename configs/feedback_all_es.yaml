# The ES run of feedback-all: a linear policy on top of the trot_rough_all prior (the constant
# offsets plus a short hip swing and earlier knees, found by `tqbot feedback-probe`).
# tqbot train --task feedback-all --algorithm es --config configs/feedback_all_es.yaml \
#     --scenario aligned --workers 2 --iterations 1000 --max-wall 7200
env:
  prior: trot_rough_all         # tqbot_drake/rl/priors/trot_rough_all.json
es:
  population: 12
  sigma0: 0.15
  episodes_per_candidate: 4     # on one tile per generation, own starts and headings
  episode_s: 10.0
  # The body's roll and pitch and the gait's phase as cos/sin: 4 features x 45 + 45 = 225
  # parameters (offsets, amplitudes and phases of the 15 output oscillators).
  inputs: {feedback: [attitude, gait_phase]}
  fitness: {feedback: forward}
  fall_penalty_m: 1.0
