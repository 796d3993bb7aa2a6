# The ES run of spine-trot: the spine's offsets, amplitudes and phases as a linear function
# of the commanded speed, on top of the fastest measured roll-yaw motion at half amplitude
# (tqbot_drake/rl/priors/trot_fast_spine.json: 0.035 m/s still, 0.088 at half, 0.124 at 5°).
# The command range is what that motion reaches (docs/learning.md). Trained at the default
# 1 ms: at 1/600 s the same cell goes 0.124 against 0.106 m/s at 1 ms, a 15 % bias in the
# very quantity tracked.
# tqbot train --task spine-trot --algorithm es --config configs/spine_trot_es.yaml \
#     --workers 1 --iterations 30
env:
  prior: trot_fast_spine
  spine_action_scale: {phase: 3.1416}   # ±π: every phase shift is in reach
  commands: {trot: [0.03, 0.11]}
es:
  population: 8                 # pycma: 4 + 3 ln 18 = 12; 8 halves a generation
  sigma0: 0.1
  episodes_per_candidate: 4     # commands stratified over the range, one per quarter
  episode_s: 10.0
  inputs: {spine: [command]}    # 9 x 1 + 9 = 18 parameters
  fitness: {spine: tracking}
  fall_penalty_m: 1.0
