"""Every user error of the command line: one ``tqbot: error: …`` (or ``tqbot: scenario error``)
line on stderr naming the offending value, exit status 2, no traceback."""

import pytest

from tqbot_drake.cli import main


def _run(capsys, argv):
    try:
        status = main(argv)
    except SystemExit as e:  # argparse's errors exit from inside parse_args
        status = e.code
    err = capsys.readouterr().err.strip().splitlines()
    return status, err


@pytest.mark.parametrize("argv, names", [
    (["walk", "--duration", "-3"], ["--duration", "-3"]),
    (["walk", "--duration", "0"], ["--duration", "0"]),
    (["stand", "--duration", "nan"], ["--duration", "nan"]),
    (["evaluate", "--policy", "p", "--episodes", "0"], ["--episodes", "0"]),
    (["train", "--task", "feedback-offset", "--workers", "-1"], ["--workers", "-1"]),
    (["sweep-roll-yaw", "--phases", "two"], ["--phases", "two"]),
    (["walk", "--gait", "no_such_gait", "--json"], ["no_such_gait"]),
    (["walk", "--scenario", "/no/such/scenario.yaml", "--json"], ["/no/such/scenario.yaml"]),
    (["train", "--task", "feedback-everything"], ["feedback-everything"]),
    (["compare-sweeps", "/no/such/sweep", "/no/such/other"], ["/no/such/sweep"]),
    (["sweep-roll-yaw", "--start-xy", "nan", "0"], ["--start-xy", "nan"]),
])
def test_user_error_is_one_line_and_exit_2(capsys, argv, names):
    status, err = _run(capsys, argv)
    assert status == 2
    assert len(err) == 1 and err[0].startswith("tqbot: ")
    assert "error" in err[0] and all(name in err[0] for name in names)


def test_malformed_gait_file(capsys, tmp_path):
    gait = tmp_path / "broken.yaml"
    gait.write_text("name: broken\nfrequency: 3\n")
    status, err = _run(capsys, ["walk", "--gait", str(gait), "--json"])
    assert status == 2 and err == ["tqbot: error: gait broken: missing field amplitude"]


def test_plant_step_too_large_for_the_cables(capsys, tmp_path):
    scenario = tmp_path / "coarse.yaml"
    scenario.write_text("rates: {plant_time_step: 0.01}\n")
    status, err = _run(capsys, ["walk", "--scenario", str(scenario), "--duration", "1",
                                "--json"])
    assert status == 2 and len(err) == 1
    assert "dt = 0.01 s" in err[0] and "exceeds the bound" in err[0]
