"""The command line: simulate and info, as a user runs them."""

import json

from typer.testing import CliRunner

from magswim.cli import app

runner = CliRunner()


def test_simulate_json_writes_files(tmp_path, example_path):
    res = runner.invoke(app, ["simulate", str(example_path), "--frequency", "5.2Hz", "--out", str(tmp_path),
                              "--json", "--no-plot"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["frequency_Hz"] == 5.2
    for key in ("thrust_per_flap_N", "energy_per_revolution_per_flap_J", "peak_torque_frozen_Nm", "beats_per_minute"):
        assert isinstance(d[key], float)
    assert (tmp_path / "paper-prototype_5.2Hz.nc").exists()
    assert not (tmp_path / "paper-prototype_5.2Hz.png").exists()


def test_simulate_table_and_png(tmp_path, example_path):
    res = runner.invoke(app, ["simulate", str(example_path), "--out", str(tmp_path), "--csv"])
    assert res.exit_code == 0, res.output
    assert "mean thrust, one flap" in res.stdout and "beats per minute" in res.stdout
    assert (tmp_path / "paper-prototype_4Hz.png").stat().st_size > 10_000
    assert (tmp_path / "paper-prototype_4Hz.csv").exists()


def test_info_lists_derived_quantities(example_path):
    res = runner.invoke(app, ["info", str(example_path)])
    assert res.exit_code == 0, res.output
    for words in ("equivalent mass", "stiffness k_b", "tau_p", "tau_m", "Reynolds", "rest position", "8.245 mm"):
        assert words in res.stdout, words


def test_bad_frequency_and_bad_file(tmp_path, example_path):
    res = runner.invoke(app, ["simulate", str(example_path), "--frequency", "0Hz", "--out", str(tmp_path)])
    assert res.exit_code == 2
    assert "drive.frequency" in res.output and "> 0" in res.output
    res = runner.invoke(app, ["simulate", str(example_path), "--frequency", "4 mm", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "--frequency" in res.output
    bad = tmp_path / "bad.toml"
    bad.write_text('[flap]\nlength = "20 kg"\n')
    res = runner.invoke(app, ["info", str(bad)])
    assert res.exit_code == 2
    assert "flap.length" in res.output and "a length" in res.output
