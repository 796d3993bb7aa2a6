"""The `tqbot` commands, one module per family, each declaring its options beside its code:

* `jobs` — walk (the main job), stand, diagram, model, bench;
* `learning` — train (PPO or ES), evaluate, export-policy;
* `learning_studies` — experiment, prior-search, step-check, stall-analysis;
* `studies` — sweep-roll-yaw, compare-sweeps, convergence, compare-spines, turning;
* `benches` — cpg-topologies, spine-bench;
* `robot` — bridge, control, replay-log, lcm-demo.

Each module has ``register(add)``; `tqbot_drake.cli` gathers them, prints results and turns
user errors into one line.
"""
