"""acqsim sweep end to end on a tiny scenario, and its grid parsing."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pandas as pd
import pytest

from acqsim.analysis import compare, reading, sweeps
from acqsim.cli import main
from acqsim.errors import InputError
from acqsim.scenario.model import load_scenario
from acqsim.theory import model_point
from paths import ROOT
from reliability_helpers import fast_scenario

SCENARIO = str(ROOT / "scenarios" / "geo_ground_medium.toml")
TINY = ["--set", "scan.fou_mrad=0.3", "--set", "pointing.initial_error_std_mrad=0.25"]


def test_expand_values() -> None:
    assert sweeps.expand_values("20:40:10") == [20, 30, 40]
    assert sweeps.expand_values("0.1:0.3:0.1") == pytest.approx([0.1, 0.2, 0.3])
    assert sweeps.expand_values("1, 2.5,3") == [1, 2.5, 3]
    assert sweeps.expand_values("scan-stare,dual-scan") == ["scan-stare", "dual-scan"]
    assert sweeps.expand_values("sliding,'block'") == ["sliding", "block"]
    for bad in ("", "1:2", "a:b:c", "1:2:0", "5:1:1", "1,,2"):
        with pytest.raises(InputError, match=r"^text"):
            sweeps.expand_values(bad)


@pytest.fixture(scope="module")
def swept(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sweep") / "grid"
    code = main(
        ["sweep", SCENARIO, *TINY, "--param", "scan.spiral_pitch_urad", "--values", "20,40",
         "--param", "mission.mode", "--values", "scan-stare,dual-scan",
         "--trials", "3", "--seed", "5", "--out", str(out), "--workers", "1", "--quiet"]
    )  # fmt: skip
    assert code == 0
    return out


def test_sweep_writes_one_run_a_point_and_sweep_json(swept: Path) -> None:
    desc = json.loads((swept / "_sweep.json").read_text())
    assert [p["key"] for p in desc["params"]] == ["scan.spiral_pitch_urad", "mission.mode"]
    dirs = [p["dir"] for p in desc["points"]]
    assert dirs == ["point=0", "point=1", "point=2", "point=3"]
    assert len(dirs) == 4
    for d in dirs:
        assert (swept / d / "_manifest.json").is_file()
        assert list((swept / d).glob("shard-*.parquet"))


def test_analyze_sweep_table_equals_theory(swept: Path) -> None:
    sa = compare.analyze_sweep(swept)
    t = sa.table
    assert len(t) == 4 and list(t["point"]) == [0, 1, 2, 3]
    base = load_scenario(SCENARIO, overrides=TINY[1::2])
    for _, row in t.iterrows():
        scen = base.with_overrides(
            {"scan.spiral_pitch_urad": row["scan.spiral_pitch_urad"],
             "mission.mode": row["mission.mode"]}
        )  # fmt: skip
        mp = model_point(scen)
        stare = row["mission.mode"] == "scan-stare"
        assert row["mode"] == row["mission.mode"]
        assert row["energy_pred_J"] == pytest.approx(
            mp.stare_energy_J if stare else mp.dual_energy_J, rel=1e-12
        )
        assert row["time_pred_s"] == pytest.approx(mp.stare_time_s if stare else mp.dual_time_s)
        assert row["p_snr_pred"] == pytest.approx(1.0)
        assert row["trials"] == 3 and bool(row["complete"])
        assert row["energy_ci_low_J"] <= row["energy_mean_J"] <= row["energy_ci_high_J"]


def test_analyze_sweep_cli_writes_plots_and_csv(
    swept: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["analyze", str(swept), "--plots", str(tmp_path), "--html",
                 str(tmp_path / "r.html")]) == 0  # fmt: skip
    text = capsys.readouterr().out
    assert "4 points" in text
    png = tmp_path / "sweep-analysis.png"
    img = mpimg.imread(png)
    assert img.shape[0] > 300 and img.shape[1] > 800
    rgb = img[..., :3]
    assert (rgb.min(axis=2) < 0.9).mean() > 0.01  # ink on the page
    assert len(np.unique((rgb * 255).astype(int).reshape(-1, 3), axis=0)) > 20  # coloured curves
    csv = pd.read_csv(tmp_path / "analysis.csv")
    assert len(csv) == 4 and "energy_pred_J" in csv
    assert "data:image/png;base64," in (tmp_path / "r.html").read_text()


def test_sweep_resumes_and_refuses_another_grid(
    swept: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["sweep", SCENARIO, *TINY, "--param", "scan.spiral_pitch_urad", "--values", "20,40",
            "--param", "mission.mode", "--values", "scan-stare,dual-scan",
            "--trials", "3", "--seed", "5", "--out", str(swept), "--workers", "1"]  # fmt: skip
    assert main(args) == 0
    err = capsys.readouterr().err
    assert err.count("0 shard(s) run, 1 reused") == 4
    args[args.index("--trials") + 1] = "4"
    assert main(args) == 2
    assert "holds another sweep" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--param", "scan.pitch", "--values", "1,2"], "scan.pitch: unknown key"),
        (["--param", "scan.spiral_pitch_urad", "--values=-1,2"], "must be > 0"),
        (["--param", "scan.spiral_pitch_urad"], "1 --param but 0 --values"),
        (["--values", "1,2"], "at least one --param"),
        (["--param", "scan.spiral_pitch_urad", "--values", "1:2"], "start:stop:step"),
    ],
)
def test_sweep_input_errors_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    out = tmp_path / "s"
    assert main(["sweep", SCENARIO, *extra, "--trials", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not out.exists()  # nothing ran, nothing written


def test_expand_values_limit() -> None:
    with pytest.raises(InputError, match="at most 10000"):
        sweeps.expand_values("0:20000:1")


def test_sweep_description_errors(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not a readable sweep description"):
        reading.load_sweep(tmp_path)
    (tmp_path / reading.SWEEP_FILE).write_text('{"kind": "other"}')
    with pytest.raises(InputError, match="not an acqsim sweep description"):
        reading.load_sweep(tmp_path)


def test_sweep_with_a_point_not_run_yet(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    base = fast_scenario()
    grid = [("scan.fou_mrad", [0.3, 0.35])]
    out = tmp_path / "sw"
    desc = sweeps.sweep(base, grid, trials=2, out=out, seed=1)
    shutil.rmtree(out / desc["points"][1]["dir"])
    sa = compare.analyze_sweep(out)
    assert sa.points[1] is None and int(sa.table["trials"].iloc[1]) == 0
    assert main(["analyze", str(out), "--json"]) == 0
    points = json.loads(capsys.readouterr().out)["points"]
    assert [p["trials"] for p in points] == [2, 0]
    assert main(["analyze", str(out), "--plots", str(tmp_path / "plots")]) == 0
    text = capsys.readouterr().out
    assert "not run" in text and "wrote" in text
    with pytest.raises(InputError, match="holds another sweep"):
        sweeps.sweep(base, grid, trials=3, out=out, seed=1)
    with pytest.raises(InputError, match=r"^trials must be >= 1"):
        sweeps.sweep(base, grid, trials=0, out=out, seed=1)
