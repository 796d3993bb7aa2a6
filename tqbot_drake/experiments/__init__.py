"""The thesis's studies, one command each (SPEC §6.2): `roll_yaw_sweep` (experiment 1),
`cpg_topologies` (4), `turning` (5), `spine_bench` (6). The learning studies (2, 3) run through
`tqbot_drake.rl`."""
