"""``mission order``: text and JSON output, options, bad scenarios -> exit code 2."""

from __future__ import annotations

import json

import pytest

from mission.cli.main import main


def _site(**extra) -> dict:
    d = {"name": "cli-site", "origin": {"lat_deg": 22.5, "lon_deg": 114.0, "alt_amsl_m": 0.0},
         "bounds": {"x_min_m": 0, "x_max_m": 100, "y_min_m": 0, "y_max_m": 100},
         "altitude_m": 5.0, "start": {"x_m": 2, "y_m": 2}, "end": {"x_m": 98, "y_m": 98},
         "coverage_radius_m": 2.0,
         "pois": [{"id": f"Q{i}", "x_m": 10 + 37 * i % 80, "y_m": 10 + 53 * i % 80}
                  for i in range(12)],
         "obstacles": [], "planner": {"ga_population": 10, "ga_generations": 20}}
    d.update(extra)
    return d


def test_json_output_has_the_contract_fields(write_scenario, capsys) -> None:
    path = write_scenario(_site())
    assert main(["order", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert sorted(out["order"]) == sorted(f"Q{i}" for i in range(12))
    assert out["tour_length_m"] > 0 and out["cost"] == pytest.approx(2 * out["tour_length_m"],
                                                                    rel=1e-6)
    assert out["time_s"] >= 0 and out["solver"] == "memetic" and out["metric"] == "euclidean"


def test_solver_and_seed_options(write_scenario, capsys) -> None:
    path = write_scenario(_site())
    runs = []
    for argv in (["--solver", "paper-ga", "--seed", "4"], ["--solver", "paper-ga", "--seed", "4"],
                 ["--solver", "memetic", "--metric", "euclidean"]):
        assert main(["order", str(path), "--json", *argv]) == 0
        runs.append(json.loads(capsys.readouterr().out))
    assert runs[0]["order"] == runs[1]["order"] and runs[0]["seed"] == 4
    assert runs[0]["solver"] == "paper-ga"
    assert runs[2]["tour_length_m"] <= runs[0]["tour_length_m"] + 1e-6


def test_text_output(missions_dir, capsys) -> None:
    assert main(["order", str(missions_dir / "small.json")]) == 0
    out = capsys.readouterr().out
    assert "order: " in out and "tour length: " in out and " m\n" in out
    assert "cost: " in out and "time: " in out and "geodesic" in out


@pytest.mark.parametrize("edit, message", [
    ({"pois": []}, "pois"),
    ({"planner": {"solver": "tabu"}}, "planner.solver"),
    ({"planner": {"seed": -1}}, "planner.seed"),
])
def test_bad_scenario_exits_2_with_one_clear_line(write_scenario, capsys, edit, message) -> None:
    path = write_scenario(_site(**edit))
    assert main(["order", str(path), "--json"]) == 2
    cap = capsys.readouterr()
    assert cap.out == ""
    assert message in cap.err and "Traceback" not in cap.err


def test_malformed_json_and_missing_file_exit_2(write_scenario, tmp_path, capsys) -> None:
    path = write_scenario('{"name": "x",,}')
    assert main(["order", str(path)]) == 2
    assert "line 1 column" in capsys.readouterr().err
    assert main(["order", str(tmp_path / "nope.json")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_bad_option_values_exit_2(write_scenario, capsys) -> None:
    path = write_scenario(_site())
    assert main(["order", str(path), "--seed", "-3"]) == 2
    assert main(["order", str(path), "--solver", "tabu"]) == 2
    assert "invalid choice" in capsys.readouterr().err


def test_live_line_only_on_a_terminal() -> None:
    import io

    from mission.cli.cmd_order import _OrderProgress
    from mission.cli.terminal import LiveLine

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    tty, pipe = Tty(), io.StringIO()
    for stream in (tty, pipe):
        line = LiveLine(stream)
        progress = _OrderProgress(line)
        progress(0.5, best_length_m=123.45)
        progress(1.0, best_length_m=120.0)
        line.clear()
    assert pipe.getvalue() == ""
    assert "\rordering  50 %  best 123.5 m" in tty.getvalue()
    assert tty.getvalue().endswith("\r")
