# Drake's fast control loop (the same controller as the Diagram's to 1e-9,
# tests/test_fast_loop.py) with nothing randomised: the evaluation's conditions, for training.
physics: {loop: fast}
