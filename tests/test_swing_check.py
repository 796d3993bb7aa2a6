"""`tqbot swing-check`: each swing foot's lift on flat ground, per leg."""

import json

import pytest


def test_swing_check_finds_the_trots_rear_feet_dragged_at_the_default_gains(tmp_path, capsys):
    """The trot without feedback at the default leg gains (150 / 4.5): the front swing feet
    lift ~3.5 cm (90th percentile of the swing samples), the rear ones stay on the ground
    although their commanded feet would lift, because the rear hip sinks onto the swinging
    leg (docs/learning.md); the cells resume."""
    from tqbot_drake.cli import main
    out = tmp_path / "sc"
    argv = ["swing-check", "--gains", "150:4.5", "--duration", "5", "--settle", "2",
            "--workers", "1", "--out", str(out)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "no_feedback kp 150 kd 4.5" in text and "swing_check.json" in text
    report = json.loads((out / "swing_check.json").read_text())
    (row,) = report["rows"]
    assert not row["fell"] and row["net_forward_m"] > 0.1
    for leg in ("LF", "RF"):
        assert row[f"{leg}_clearance_p90_cm"] > 2.0
    for leg in ("LF", "LR", "RF", "RR"):  # the stance legs give under load (the PD's error)
        assert row[f"{leg}_stance_commanded_p50_cm"] < -1.0
    for leg in ("LR", "RR"):
        assert abs(row[f"{leg}_clearance_p90_cm"]) < 0.3
        assert row[f"{leg}_commanded_p90_cm"] > row[f"{leg}_clearance_p90_cm"] + 0.3
        assert row[f"{leg}_hip_drop_cm"] > row["LF_hip_drop_cm"]
    assert main([*argv, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["reused"] == 1


def test_swing_check_refuses_bad_input():
    from tqbot_drake.commands.studies import _gains
    from tqbot_drake.errors import UserError
    from tqbot_drake.experiments.swing_check import swing_cells
    with pytest.raises(UserError, match="KP:KD"):
        _gains("350")
    with pytest.raises(UserError, match="kp > 0"):
        swing_cells({"none": None}, [(float("nan"), 1.0)])
    with pytest.raises(UserError, match="settle"):
        swing_cells({"none": None}, [(150.0, 4.5)], duration=2.0, settle=3.0)


def test_flat_topped_knees_lift_the_rear_feet_the_cosine_drags(tmp_path, capsys):
    """The same 5 s trot with its knees' swing flat-topped (`--flat-top knee=3`): every swing
    foot now leaves the ground, the rear ones included (measured 1.7 and 3.9 cm at the 90th
    percentile, against 0.0 with the cosine), and the cell is keyed apart from the cosine's."""
    from tqbot_drake.cli import main
    out = tmp_path / "sc"
    assert main(["swing-check", "--gains", "150:4.5", "--duration", "5", "--settle", "2",
                 "--workers", "1", "--out", str(out), "--flat-top", "knee=3"]) == 0
    assert "flat-topped waveforms {'knee': 3.0}" in capsys.readouterr().out
    report = json.loads((out / "swing_check.json").read_text())
    (row,) = report["rows"]
    assert report["flat_top"] == {"knee": 3.0} and "_ftknee3_" in row["key"]
    assert not row["fell"] and row["net_forward_m"] > 0.3
    for leg in ("LF", "LR", "RF", "RR"):
        assert row[f"{leg}_clearance_p90_cm"] > 1.0
