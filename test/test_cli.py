"""The command line contract: JSON layouts, errors on stderr with exit status 2."""

import json
import subprocess
import sys

import pytest

from vehicle_passenger.cli import main

CLASSES = {"stable_node", "stable_focus", "unstable_focus", "saddle_first_kind",
           "saddle_second_kind"}


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_period1_json(capsys):
    code, out, err = _run(capsys, "period1", "--json")
    assert code == 0 and err == ""
    doc = json.loads(out)
    assert doc["periods"] == 1 and doc["parameters"]["amplitude"] == 0.4
    assert doc["solutions"]
    for s in doc["solutions"]:
        assert set(s) == {"t_i", "phase_i", "velocity_i", "t_j", "velocity_j", "eigenvalues",
                          "classification", "impact_energy"}
        assert 0 <= s["t_i"] < 1.0 and s["classification"] in CLASSES
        assert len(s["eigenvalues"]) == 2 and len(s["impact_energy"]) == 2


def test_period1_set_and_params_file(capsys, tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    amplitude: 0.1\n")
    code, out, _ = _run(capsys, "period1", "--json", "--params", str(f), "--set",
                        "seat_damping=10")
    doc = json.loads(out)
    assert doc["parameters"]["amplitude"] == 0.1 and doc["parameters"]["seat_damping"] == 10.0


def test_simulate_json_and_csv(capsys, tmp_path):
    csv = tmp_path / "theta.csv"
    code, out, _ = _run(capsys, "simulate", "--duration", "3", "--json", "--csv", str(csv))
    doc = json.loads(out)
    assert code == 0 and len(doc["impacts"]) == 6
    assert set(doc["impacts"][0]) == {"time", "wall", "velocity_before", "velocity_after",
                                      "energy"}
    lines = csv.read_text().splitlines()
    assert lines[0] == "time_s,theta_rad,theta_dot_rad_s" and len(lines) == 3002


@pytest.mark.parametrize("argv,name", [
    (["period1", "--set", "amplitude=-1"], "amplitude"),
    (["period1", "--set", "front_wall=0.9"], "front_wall"),
    (["period1", "--set", "colour=1"], "colour"),
    (["period1", "--set", "amplitude"], "amplitude"),
    (["period1", "--periods", "0"], "--periods"),
    (["simulate", "--theta0", "3"], "theta0"),
    (["simulate", "--duration", "-2"], "--duration"),
    (["simulate", "--duration", "soon"], "--duration"),
    (["period1", "--params", "/no/such/file.yaml"], "--params"),
])
def test_bad_input_is_one_line_on_stderr_with_exit_2(capsys, argv, name):
    with pytest.raises(SystemExit) as info:
        raise SystemExit(main(argv))
    out, err = capsys.readouterr()
    assert info.value.code == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and name in err


def test_python_m_entry_point():
    proc = subprocess.run([sys.executable, "-m", "vehicle_passenger", "period1"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "stable focus" in proc.stdout
