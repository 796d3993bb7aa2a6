# The `fast` preset (`--scenario fast`): a 2 ms plant step instead of 1 ms.
# Chosen from `tqbot convergence` (every gait for 20 s at 0.5, 1, 2, 4 ms, tolerance 10 % on
# travel distance and stability value against 0.5 ms, same fall outcome; README, "Studies at
# scale"): at 2 ms the trot (the roll-yaw sweep, the feedback tasks), backward trot, pace,
# sideways left, trot in place and walk stay within tolerance, at about 1.8x the speed of 1 ms.
# Not for the bound (it falls at 2 ms; even 1 ms is 13 % off 0.5 ms in distance), the turning
# gaits or sideways right (outside tolerance at 2 ms): run those at the default 1 ms.
# Checked on the roll-yaw sweep's own cells too (`tqbot compare-sweeps`, README): against
# 1 ms, 2 ms keeps all 106 fall outcomes (distance error median 2.6 %), while 1/300 s and
# 4 ms change 6 and 3 of them (started 1 mm away, 1 ms changes none: the cells are not
# chaotic), so no coarser step is offered. On rough ground 2 ms keeps the falls and mean
# distances of 10 evaluation episodes but not each episode: compare results at one step.
rates: {plant_time_step: 0.002}
