"""`tqbot compare-engines` on a small grid: every part runs on both engines, pairs the rough
episodes (the same tiles, starts and headings) and prints its text."""

import json

import pytest

pytest.importorskip("mujoco")

from conftest import SMALL_TILE  # noqa: E402


def test_compare_engines_small_grid(tmp_path, capsys):
    from tqbot_drake.cli import main
    scenario = tmp_path / "small.yaml"
    scenario.write_text(SMALL_TILE + "\n")
    out = tmp_path / "ce"
    rc = main(["compare-engines", "--gaits", "trot", "--episodes", "2", "--duration", "0.5",
               "--phases", "2", "--workers", "1", "--scenario", str(scenario), "--out",
               str(out), "--json"])
    assert rc == 0
    report = json.loads((out / "compare_engines.json").read_text())
    trot = report["gaits"]["trot"]
    assert set(trot) >= {"drake", "mujoco", "differences", "net_forward_ratio"}
    assert 0.0 < trot["drake"]["duty_factor"] <= 1.0 and trot["mujoco"]["slip_mps"] >= 0.0
    for arm in ("no_feedback", "constant_offsets", "trot_rough_all"):
        r = report["rough"][arm]
        assert r["drake"]["episodes"] == r["mujoco"]["episodes"] == 2
        assert len(r["mujoco_minus_drake"]["forward_m"]["ci95"]) == 2
    assert report["grid_correlation"] is not None
    assert (out / "compare_engines.png").is_file()
    # The rough arms ran the same episodes on both engines.
    drake = json.loads((out / "cells" / "rough_trot_rough_all_drake.json").read_text())
    mujoco = json.loads((out / "cells" / "rough_trot_rough_all_mujoco.json").read_text())
    for a, b in zip(drake["episodes"], mujoco["episodes"]):
        assert (a["tile"], a["heading"]) == (b["tile"], b["heading"])


def test_terrain_sweep_small_grid(tmp_path):
    """`tqbot terrain-sweep` on two heights, one episode each, both engines, a constant arm
    and a shipped policy: every cell ran its episode at its own height."""
    from tqbot_drake.cli import main
    out = tmp_path / "ts"
    scenario = tmp_path / "tile.yaml"  # 32 x 32 blocks of 0.25 m: every ±3 m start is on it
    scenario.write_text("terrain: {blocks_per_side: 32, tile_size: 8.0}\n")
    rc = main(["terrain-sweep", "--heights", "1", "5", "--episodes", "1", "--duration", "0.4",
               "--workers", "1", "--policies", "feedback_offset", "--scenario", str(scenario),
               "--out", str(out), "--json"])
    assert rc == 0
    report = json.loads((out / "terrain_sweep.json").read_text())
    for engine in ("drake", "mujoco"):
        arms = report["arms"][engine]
        assert set(arms) == {"no_feedback", "constant_offsets", "trot_rough_all",
                             "feedback_offset"}
        for r in arms.values():
            assert r["heights_cm"] == [1.0, 5.0] and len(r["mean_forward_m"]) == 2
            assert r["stops_at_cm"] in (None, 1.0, 5.0)
    low = json.loads((out / "cells" / "no_feedback_mujoco_1.0cm.json").read_text())
    high = json.loads((out / "cells" / "no_feedback_mujoco_5.0cm.json").read_text())
    assert low["height_cm"] == 1.0 and high["height_cm"] == 5.0
    assert (out / "terrain_sweep.png").is_file()


def test_terrain_sweep_with_flat_top_knees_runs_the_shaped_gait(tmp_path):
    """`flat_top` reaches the sweep's envs: the same episode on another gait (the knees held
    up longer, so the swing foot clears more), recorded in the report and each cell."""
    from tqbot_drake.experiments.terrain_sweep import default_arms, run_terrain_sweep
    arms = {"no_feedback": default_arms(policies=[])["no_feedback"]}
    text = "terrain: {blocks_per_side: 32, tile_size: 8.0}\n"
    reports = {k: run_terrain_sweep(tmp_path / f"k{k}", arms, engines=("mujoco",), heights=(1.0,),
                                    episodes=1, duration=1.5, workers=1, scenario_yaml=text,
                                    progress=False, flat_top={"knee": k} if k else None)
               for k in (0, 4)}
    assert reports[0]["flat_top"] == {} and reports[4]["flat_top"] == {"knee": 4}
    cell = json.loads((tmp_path / "k4" / "cells" / "no_feedback_mujoco_1.0cm.json").read_text())
    assert cell["flat_top"] == {"knee": 4}
    p90 = [json.loads((tmp_path / f"k{k}" / "cells" / "no_feedback_mujoco_1.0cm.json")
                      .read_text())["clearance_p90_m"] for k in (0, 4)]
    assert p90[1] > p90[0]
