# The ES run of spine-bound: the bound has no spine motion of its own (gaits/bound.yaml), so
# the learner starts at the still spine (0.184 m/s at 1 ms, 10 s). A probe of constant pitch
# motion (docs/learning.md) reaches 0.006-0.324 m/s, so the range can be followed by spine
# pitch alone. Trained at the default 1 ms: at 1/600 s the still bound goes 0.074 m/s.
# tqbot train --task spine-bound --algorithm es --config configs/spine_bound_es.yaml \
#     --workers 1 --iterations 30
env:
  spine_action_scale: {phase: 3.1416}   # ±π: every phase shift is in reach
es:
  population: 8
  sigma0: 0.15
  episodes_per_candidate: 4
  episode_s: 10.0
  inputs: {spine: [command]}
  fitness: {spine: tracking}
  fall_penalty_m: 1.0
