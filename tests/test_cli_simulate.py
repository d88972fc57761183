"""`datagen simulate`: one record out, frequencies printed, bad input in one line."""
import subprocess
import sys

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from datagen.cli.main import main

CHANNELS = ["acc_bR1_x", "acc_bR1_y", "acc_bL1_x", "acc_bL1_y", "acc_c_x", "acc_c_y"]


def test_simulate_writes_one_record_and_a_plot(tmp_path, capsys):
    out, png = tmp_path / "run.parquet", tmp_path / "run.png"
    code = main(["simulate", "--out", str(out), "--plot", str(png),
                 "--set", "simulation.duration_s=0.25", "--set", "fault.width_mm=0.4"])
    assert code == 0
    printed = capsys.readouterr().out
    assert "BPFI" in printed and "147.462" in printed and "4.9154" in printed and str(out) in printed
    df = pd.read_parquet(out)
    assert len(df) == 1
    row = df.iloc[0]
    assert row["fault_type"] == "inner" and row["fault_width_mm"] == 0.4
    assert row["fs"] == 25600.0 and row["n_samples"] == 6400
    assert row["bpfi_hz"] == pytest.approx(147.4615, abs=1e-3)
    assert row["bpfi_order"] == pytest.approx(4.9154, abs=1e-4)
    assert row["hp_speed_hz"] == 30.0 and row["lp_speed_hz"] == 20.0
    assert [b["position"] for b in row["machine_bearings"]] == [
        "support_right", "support_left", "intermediate_right", "intermediate_left"]
    schema = pq.read_schema(out)
    for name in CHANNELS:
        assert schema.field(name).metadata[b"unit"] == b"m/s^2"
        assert len(row[name]) == 6400 and np.isfinite(row[name]).all()
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize("args, needle", [
    (["--set", "fault.type=crack"], "fault.type = 'crack'"),
    (["--set", "operating.hp_speed_hz=9999"], "operating.hp_speed_hz = 9999"),
    (["--set", "nosuch.key=1"], "unknown section [nosuch]"),
    (["--config", "/nonexistent/x.toml"], "config file not found"),
    (["--set", "fault.width_mm=15"], "fault.width_mm = 15.0"),
    # A fault that releases nothing would be a healthy signal under a fault's label.
    (["--set", "fault.width_mm=0"], "an inner-race fault needs a width > 0"),
    (["--set", "fault.type=outer", "--set", "fault.width_mm=1.6", "--set", "fault.depth_mm=0.005"],
     "an outer-race defect that releases no contact"),
    (["--set", "fault.type=ball", "--set", "fault.depth_mm=0"], "fault needs a depth > 0"),
    (["--set", "fault.depth_mm=0"], "an inner-race fault needs a depth > 0"),
    # Its lines up to 3 x BPFI (2212 Hz at 150 Hz) must lie below fs/2.
    (["--set", "simulation.fs_hz=4000", "--set", "operating.hp_speed_hz=150"],
     "simulation.fs_hz = 4000: 3 x BPFI = 2211.92 Hz"),
    # Outputs are checked before the simulation is run.
    (["--plot", "PLOT.xyz"], "expected a file ending in .png"),
    (["--plot", "PLOT.png", "--channel", "acc_nope"], "--channel 'acc_nope'"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, args, needle):
    out = tmp_path / "never.parquet"
    args = [a.replace("PLOT", str(tmp_path / "plot")) for a in args]
    assert main(["simulate", "--out", str(out), *args]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0]
    assert list(tmp_path.iterdir()) == []


def test_an_output_that_is_a_folder_is_refused_before_simulating(tmp_path, capsys):
    assert main(["simulate", "--out", str(tmp_path)]) == 2
    assert "a folder" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_bad_input_from_the_shell_has_no_traceback(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "datagen.cli", "simulate", "--out",
                           str(tmp_path / "x.parquet"), "--set", "fault.location=middle"],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.startswith("datagen: error: fault.location = 'middle'")
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_no_static_equilibrium_exits_1_in_one_line(tmp_path, capsys, monkeypatch):
    import datagen.physics.simulation
    from datagen.physics.equilibrium import EquilibriumError

    def lost(*args):
        raise EquilibriumError("no static equilibrium: followed from the plain machine, it "
                               "is lost 0.5 of the way to the run's ball offsets")

    monkeypatch.setattr(datagen.physics.simulation, "static_equilibrium", lost)
    out = tmp_path / "never.parquet"
    assert main(["simulate", "--out", str(out)]) == 1
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "no static equilibrium" in lines[0]
    assert not out.exists()


def test_diverging_run_exits_1_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "never.parquet"
    assert main(["simulate", "--out", str(out), "--set", "simulation.fs_hz=1000",
                 "--set", "simulation.settle_s=0"]) == 1
    err = capsys.readouterr().err
    assert "diverged" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_a_scenario_that_would_not_fit_in_memory_is_refused_before_it_runs(tmp_path, capsys,
                                                                            monkeypatch):
    import datagen.physics.simulation
    # 1 s at 25.6 kHz: 25600 samples x 7 signals x 32 bytes = 5.7 MB needed.
    monkeypatch.setattr(datagen.physics.simulation, "available_memory_bytes", lambda: 5_000_000)
    out = tmp_path / "never.parquet"
    assert main(["simulate", "--out", str(out), "--set", "simulation.duration_s=1"]) == 2
    err = capsys.readouterr().err.strip()
    assert "25600 samples: about 0.00573 GB to simulate, 0.005 GB available" in err
    assert "\n" not in err and not out.exists()
