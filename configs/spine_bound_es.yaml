# The ES run of spine-bound: the bound has no spine motion of its own (gaits/bound.yaml), so
# the learner starts at the still spine.
# tqbot train --task spine-bound --algorithm es --config configs/spine_bound_es.yaml \
#     --scenario aligned --workers 1 --iterations 20
es:
  population: 8                 # pycma: 4 + 3 ln 18 = 12; 8 halves a generation
  sigma0: 0.3
  episodes_per_candidate: 4
  episode_s: 10.0
  inputs: {spine: [command]}
  fitness: {spine: tracking}
  fall_penalty_m: 1.0
