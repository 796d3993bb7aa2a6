# Domain randomisation on (as configs/randomized.yaml) on Drake's fast control loop: the same
# controller as the Diagram's to 1e-9 (tests/test_fast_loop.py) without the Diagram's
# per-tick overhead, for training in Drake.
randomization: {enabled: true}
physics: {loop: fast}
