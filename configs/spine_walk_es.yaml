# The ES run of spine-walk: the spine's offsets, amplitudes and phases as a linear function of
# the commanded speed, on the phases of the walk's fastest robust roll-yaw cell at zero
# amplitude (tqbot_drake/rl/priors/walk_roll_phase.json: `tqbot spine-probe --task spine-walk`
# on both engines: roll shift 1.5π, yaw 0 at 5° goes 0.163 m/s, negated 0.012-0.019, still
# 0.118 = the middle of the command range). Trained on MuJoCo (the probe's walk speeds agree
# with Drake's within 0.002 m/s in 6 of 7 cells compared), evaluated in Drake at 1 ms.
# tqbot train --task spine-walk --algorithm es --config configs/spine_walk_es.yaml \
#     --engine mujoco --workers 2 --iterations 60 --max-wall 1800
env:
  prior: walk_roll_phase
  spine_action_scale: {phase: 3.1416}   # ±π: every phase shift is in reach
es:
  population: 8
  sigma0: 0.1
  episodes_per_candidate: 4     # commands stratified over the range, its two ends included
  episode_s: 10.0
  inputs: {spine: [command]}    # 9 x 1 + 9 = 18 parameters
  fitness: {spine: tracking}
  fall_penalty_m: 1.0
