"""Time-step convergence and the spine comparison: rules against hand cases, small runs."""

import json

import pytest

from tqbot_drake.cli import main
from tqbot_drake.experiments.convergence import compare, converged_step


def _row(gait, step, distance, stability, fell=False, refused=None):
    return dict(key=f"{gait}_{step}", gait=gait, step_ms=step, refused=refused,
                travel_distance_m=distance, net_forward_m=distance, stability_value=stability,
                fell=fell, realtime_factor=1.0 / step)


def test_the_largest_step_within_tolerance_for_every_gait():
    rows = [_row("trot", 0.5, 2.0, 0.20), _row("trot", 1.0, 2.1, 0.21),
            _row("trot", 2.0, 2.5, 0.20), _row("walk", 0.5, 1.0, 0.30),
            _row("walk", 1.0, 1.04, 0.30), _row("walk", 2.0, 1.0, 0.30)]
    comparison = compare(rows, 0.1)
    assert [e["within"] for e in comparison["trot"]] == [True, True, False]  # +25 % at 2 ms
    assert converged_step(comparison) == 1.0
    # A different fall outcome or a refused step is never within tolerance.
    rows[1] = _row("trot", 1.0, 2.0, 0.20, fell=True)
    assert converged_step(compare(rows, 0.1)) == 0.5
    rows[1] = _row("trot", 1.0, None, None, refused="too stiff")
    assert compare(rows, 0.1)["trot"][1]["within"] is False


def test_convergence_command_small_grid(tmp_path, capsys):
    assert main(["convergence", "--gaits", "trot", "--steps-ms", "1", "2", "--duration", "1",
                 "--workers", "1", "--out", str(tmp_path), "--json"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    entries = result["gaits"]["trot"]
    assert [e["step_ms"] for e in entries] == [1.0, 2.0]
    assert entries[0]["distance_diff_m"] == 0.0 and entries[0]["within"]
    assert result["computed"] == 2 and (tmp_path / "convergence.csv").exists()
    assert (tmp_path / "convergence.png").exists()
    # Resumes: nothing recomputed.
    assert main(["convergence", "--gaits", "trot", "--steps-ms", "1", "2", "--duration", "1",
                 "--workers", "1", "--out", str(tmp_path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["reused"] == 2


def test_compare_spines_small_grid(tmp_path, capsys):
    """Both spine models on two gaits and a 2 × 2 roll–yaw grid (plus baselines)."""
    argv = ["compare-spines", "--gaits", "trot", "walk", "--phases", "2", "--duration", "0.6",
            "--workers", "2", "--out", str(tmp_path), "--json"]
    assert main(argv) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["computed"] == 2 * 2 + 2 * (4 + 1)
    assert set(result["gaits"]) == {"trot", "walk"}
    trot = result["gaits"]["trot"]
    assert trot["distance_diff_m"] == pytest.approx(
        trot["cables"]["travel_distance_m"] - trot["joints"]["travel_distance_m"])
    for spine in ("cables", "joints"):
        grid = result["grid"][spine]
        assert grid["best_distance_m"] >= grid["mean_distance_m"] > 0
        assert grid["best_roll_phase"] in (0.0, pytest.approx(3.141592653589793))
    assert result["grid_correlation"] is None or -1 <= result["grid_correlation"] <= 1
    assert (tmp_path / "compare_spines_grid.png").exists()
