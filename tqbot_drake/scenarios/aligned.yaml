# The `aligned` preset (`--scenario aligned`): a plant step of 1/600 s, which divides the
# 1/300 s control period, so the simulator stops only at the plant's steps. For training on
# rough ground; every shipped result is evaluated at the default 1 ms (a step-transfer check).
# Chosen from `tqbot step-check` (docs/step_check.json: the same 20 held-out rough episodes of
# 20 s at each step, without feedback and with the old constant offsets, against 1 ms; this
# 2-core machine, busy): rough-ground episodes are chaotic — started 1 mm away, 1 ms flips the
# fall outcome of 2 and 1 of 20 episodes and moves distances by 25 % (p90) — and no coarser
# step keeps them episode by episode (1/600 s flips 4 and 4, 2 ms 3 and 6, 1/300 s 6 and 4);
# in aggregate 1/600 s keeps the falls (15 and 6 against 15 and 4) and the mean forward
# displacement within the episodes' spread, at 1.3-1.55x the speed of 1 ms. 1/300 s is faster
# still but changes the falls more (13 and 2 against 15 and 4).
rates: {plant_time_step: 0.0016666666666666668}
