# The `sweep` preset (`--scenario sweep`): the `fast` preset's 2 ms plant step (checked on the
# roll-yaw sweep's own cells: every fall outcome kept against 1 ms, docs/walking_and_studies.md)
# with the fast loop (physics.loop: fast): each cell's walk repeats the walking Diagram's to
# the last digit (tests/test_fast_loop.py) without the controller's systems in the diagram.
# For the full roll-yaw sweep: 17.9 min on the 2-core host, the plant's steps 88 % of it (README).
rates: {plant_time_step: 0.002}
physics: {loop: fast}
