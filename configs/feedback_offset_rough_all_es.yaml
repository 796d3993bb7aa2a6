# The ES run of feedback-offset on the trot_rough_all prior: the prior's offsets are the
# action's starting point, its hip amplitudes and knee phases (tqbot feedback-probe) are held
# constant (env.prior_outside: hold), and a linear policy learns offsets on top of both.
# tqbot train --task feedback-offset --algorithm es --config configs/feedback_offset_rough_all_es.yaml \
#     --scenario aligned --workers 2 --iterations 1000 --max-wall 5700
env:
  prior: trot_rough_all         # tqbot feedback-probe's result (tqbot_drake/rl/priors)
  prior_outside: hold
es:
  population: 12
  sigma0: 0.1                   # the prior already walks (+0.197 m, 2/50 falls): smaller steps
  episodes_per_candidate: 6     # on one tile per generation, own starts and headings
  episode_s: 10.0
  # As configs/feedback_offset_es.yaml: roll and pitch and the gait's phase as cos/sin,
  # 4 features x 15 + 15 = 75 parameters.
  inputs: {feedback: [attitude, gait_phase]}
  fitness: {feedback: forward}
  fall_penalty_m: 1.0
