# The ES run of spine-bound: the spine's offsets, amplitudes and phases as a linear function
# of the commanded speed, on top of 5° of pitch at a phase shift halfway between the slow and
# the fast cell of `tqbot spine-probe --task spine-bound --spine pitch` (the prior
# bound_pitch_spine: 0.099 m/s at 0.5π, 0.286 at 0.75π; the still bound 0.147 m/s, spread
# 0.13 m/s between episodes, and 1 fall in 8). Two runs from the still spine (σ 0.3 at 1/600 s,
# σ 0.15 at 1 ms; 6 generations each) had their mean fall in 2-3 of 4 episodes in most
# generations (policies/README.md).
# Trained at the default 1 ms: at 1/600 s the still bound goes 0.074 m/s.
# tqbot train --task spine-bound --algorithm es --config configs/spine_bound_es.yaml \
#     --workers 2 --iterations 30
env:
  prior: bound_pitch_spine
  spine_action_scale: {phase: 3.1416}   # ±π: every phase shift is in reach
es:
  population: 8
  sigma0: 0.1
  episodes_per_candidate: 4
  episode_s: 10.0
  inputs: {spine: [command]}
  fitness: {spine: tracking}
  fall_penalty_m: 1.0
