"""acqsim analyze: numbers from hand-built event logs whose answer is known by construction,
the closed-form CDF against the closed-form mean, and bad shards."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from matplotlib.figure import Figure
from scipy import integrate, stats

from acqsim.analysis import compare, figures, reading, report, statistics
from acqsim.cli import main
from acqsim.cli.format import fmt
from acqsim.errors import InputError
from acqsim.io.eventlog import META_KEY, write_shard
from acqsim.io.events import EventRecorder
from acqsim.runner.manifest import LEGACY_MANIFEST, MANIFEST
from acqsim.runner.run import run
from acqsim.runner.shards import shard_name
from acqsim.scenario.model import Scenario, load_scenario
from acqsim.theory import model_point
from paths import ROOT
from reliability_helpers import fast_scenario

P_T = 0.005  # logged transmit power, deliberately not eq. (7)'s 4.47 mW


def scenario(mode: str = "scan-stare") -> Scenario:
    return load_scenario(ROOT / "scenarios" / "geo_ground_medium.toml").with_overrides(
        {"mission.mode": mode}
    )


# trial -> fields: (rho_rad, snr_ok); the last field of a trial acquires
TRIALS = {
    0: [(0.5e-3, True)],
    1: [(0.8e-3, False), (0.9e-3, True)],
    2: [(2.0e-3, False), (0.4e-3, True)],  # field 0: receiver outside U = 1.3 mrad
    3: [(1.0e-3, True)],
}
ENERGY = {0: 10.0, 1: 30.0, 2: 50.0, 3: 70.0}
TIME = {0: 1000.0, 1: 3000.0, 2: 5000.0, 3: 7000.0}


def synthetic_rows(rec: EventRecorder, trials: dict[int, list[tuple[float, bool]]]) -> None:
    """Rows as the engine writes them (scan-stare: T1 scans, T2 detects)."""
    for trial, fields in trials.items():
        t, e = 0.0, 0.0
        n = len(fields)
        for k, (rho, ok) in enumerate(fields):
            last = k == n - 1
            t_end = TIME[trial] * (k + 1) / n
            e_end = ENERGY[trial] * (k + 1) / n - (0.0 if last else 1.0)
            common = {"trial": trial, "mode": "scan-stare", "field": k, "power_W": 0.0}
            rec.emit(
                **common,
                terminal=1,
                link=1,
                event="field_start",
                t_s=t,
                energy_J=e,
                terminal_energy_J=e,
                rho_rad=rho,
                theta_rad=0.3,
                in_fov=True,
            )
            rec.emit(
                **common,
                terminal=2,
                link=1,
                event="pass",
                t_s=t + 10.0,
                energy_J=e,
                terminal_energy_J=0.0,
                cross_track_rad=12e-6,
            )
            rec.emit(
                **common,
                terminal=2,
                link=1,
                event="window",
                t_s=t + 20.0,
                energy_J=e,
                terminal_energy_J=0.0,
                window_snr=11.0 if ok else 3.0,
                snr_ok=ok,
                samples=100,
            )
            rec.emit(
                **common,
                terminal=1,
                link=1,
                event="field_end",
                t_s=t_end,
                energy_J=e_end,
                terminal_energy_J=e_end,
                rho_rad=rho,
                in_fov=True,
                snr_ok=ok,
                samples=100,
            )
            if last:
                rec.emit(
                    **common,
                    terminal=2,
                    link=1,
                    event="acquired",
                    t_s=t_end,
                    energy_J=e_end,
                    terminal_energy_J=0.0,
                )
            else:
                rec.emit(
                    **common,
                    terminal=1,
                    event="reset_start",
                    t_s=t_end,
                    energy_J=e_end,
                    terminal_energy_J=e_end,
                )
                rec.emit(
                    **common,
                    terminal=1,
                    event="reset_end",
                    t_s=t_end,
                    energy_J=e_end + 1,
                    terminal_energy_J=e_end + 1,
                )
            t, e = t_end, e_end + 1.0


def write_synthetic(
    out: Path, trials: dict[int, list[tuple[float, bool]]] = TRIALS, manifest_trials: int = 4
) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    scen = scenario()
    rec = EventRecorder()
    synthetic_rows(rec, trials)
    write_shard(
        out / "shard-000000000-000000004.parquet",
        rec.table(),
        seed=7,
        trial_start=0,
        trial_stop=4,
        scenario_toml=scen.to_toml(),
        parameters={
            "mode": "scan-stare",
            "transmit_power_W": P_T,
            "fou_rad": scen.fou,
            "snr_threshold": 10.0,
        },
    )
    manifest = {"scenario_hash": scen.content_hash, "seed": 7, "trials": manifest_trials}
    (out / "manifest.json").write_text(json.dumps(manifest))
    return out


def test_synthetic_log_gives_the_constructed_numbers(tmp_path: Path) -> None:
    a = compare.analyze_log(reading.load_run(write_synthetic(tmp_path / "run")))
    s = a.summary
    e = np.array([10.0, 30.0, 50.0, 70.0])
    assert s["trials"] == 4 and s["complete"]
    assert s["energy_J"]["mean"] == pytest.approx(40.0)
    sem = e.std(ddof=1) / 2.0
    assert s["energy_J"]["sem"] == pytest.approx(sem)
    assert s["energy_J"]["ci95"] == pytest.approx([40.0 - 1.959964 * sem, 40.0 + 1.959964 * sem])
    assert s["time_s"]["mean"] == pytest.approx(4000.0)
    assert list(a.trials["fields"]) == [1, 2, 2, 1]
    assert s["fields_mean"] == pytest.approx(1.5)
    assert s["resets_mean"] == pytest.approx(0.5)
    # fields inside U: 5 (trial 2 field 0 is outside), of which 4 passed the SNR test
    assert s["P_SNR"]["fields_in_fou"] == 5
    assert s["P_SNR"]["simulated"] == pytest.approx(0.8)
    lo, hi = statistics.wilson_interval(4, 5)
    assert s["P_SNR"]["ci95"] == pytest.approx([lo, hi])
    assert 0.3 < lo < 0.8 < hi <= 1.0

    scen = scenario()
    pt = model_point(scen, transmit_power=P_T)
    assert s["transmit_power_W"] == P_T
    assert s["energy_J"]["predicted"] == pytest.approx(pt.stare_energy_J)
    assert s["energy_J"]["rel_error"] == pytest.approx(40.0 / pt.stare_energy_J - 1.0)
    corr = model_point(scen, p_snr_value=0.8, transmit_power=P_T)
    assert s["energy_J"]["predicted_with_simulated_P_SNR"] == pytest.approx(corr.stare_energy_J)
    assert s["time_s"]["predicted_with_simulated_P_SNR"] == pytest.approx(corr.stare_time_s)
    assert s["consistency"]["P_SNR"] == pytest.approx(0.8 / pt.p_snr)
    assert s["consistency"]["energy"] == pytest.approx(
        1 - abs(40.0 - pt.stare_energy_J) / pt.stare_energy_J
    )
    ks = stats.kstest(e, lambda x: compare.energy_cdf(x, pt, "scan-stare"))
    assert s["KS"]["statistic"] == pytest.approx(ks.statistic)


@pytest.mark.parametrize("mode", ["scan-stare", "dual-scan"])
@pytest.mark.parametrize(
    "overrides",
    [{}, {"scan.coverage_factor": 0.3}, {"scan.fou_mrad": 0.5, "reset.energy_J": 20.0}],
)
def test_energy_cdf_is_a_distribution_with_the_closed_form_mean(
    mode: str, overrides: dict[str, float]
) -> None:
    """The mean of eq. (17) / (29), int (1 - F), is E_M of eq. (19) / E~_M of eq. (34)."""
    pt = model_point(scenario(mode).with_overrides(overrides))
    k = 1.0 if mode == "scan-stare" else 2.0
    cycle = k * (pt.e_fou_J + pt.reset_energy_J)
    grid = np.linspace(0, 150 * cycle, 30001)
    f = compare.energy_cdf(grid, pt, mode)
    assert f[0] == 0.0 and np.all(np.diff(f) >= -1e-15) and f[-1] > 0.999
    # renewal: after n whole cycles the trial has survived n failed fields
    p_fail = 1 - (pt.p_s if mode == "scan-stare" else pt.dual_p_s)
    assert compare.energy_cdf([2 * cycle], pt, mode)[0] == pytest.approx(1 - p_fail**2)
    cycles = math.ceil(math.log(1e-10) / math.log(p_fail))
    mean = sum(
        integrate.quad(
            lambda e: 1 - compare.energy_cdf([e], pt, mode)[0],
            j * cycle,
            (j + 1) * cycle,
            limit=200,
        )[0]
        for j in range(cycles)
    )
    expected = pt.stare_energy_J if mode == "scan-stare" else pt.dual_energy_J
    assert mean == pytest.approx(expected, rel=1e-6)


def test_mean_interval_and_wilson() -> None:
    m, sem, lo, hi = statistics.mean_interval([1.0, 2.0, 3.0])
    assert (m, sem) == pytest.approx((2.0, 1.0 / math.sqrt(3)))
    assert hi - lo == pytest.approx(2 * 1.959964 * sem)
    assert math.isnan(statistics.mean_interval([5.0])[2])
    lo, hi = statistics.wilson_interval(10, 10)
    assert hi == 1.0 and 0.65 < lo < 0.75  # exactly 1: error bars never negative
    assert statistics.wilson_interval(0, 7)[0] == 0.0
    assert all(math.isnan(x) for x in statistics.wilson_interval(0, 0))


def test_cli_analyze_json_html_plots(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = write_synthetic(tmp_path / "run")
    (run / "shard-000000004-000000008.parquet.tmp").write_bytes(b"half-written")
    assert (
        main(
            [
                "analyze",
                str(run),
                "--json",
                "--html",
                str(tmp_path / "r.html"),
                "--plots",
                str(tmp_path / "plots"),
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert out["energy_J"]["mean"] == pytest.approx(40.0)
    assert out["P_SNR"]["simulated"] == pytest.approx(0.8)
    assert out["shards_skipped"] == 0
    html = (tmp_path / "r.html").read_text()
    assert "data:image/png;base64," in html and "central limit theorem" in html
    assert (tmp_path / "plots" / "analysis.png").stat().st_size > 10_000


def test_incomplete_run_is_reported(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = write_synthetic(tmp_path / "run", manifest_trials=10)
    assert main(["analyze", str(run)]) == 0
    text = capsys.readouterr().out
    assert "INCOMPLETE" in text and "4 of the 10" in text
    assert not compare.analyze_log(reading.load_run(run)).summary["complete"]


def _truncated(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _foreign(path: Path) -> None:
    pq.write_table(pa.table({"x": [1, 2, 3]}), path)


def _other_version(path: Path) -> None:
    table = pq.read_table(path)
    meta = json.loads(table.schema.metadata[b"acqsim"])
    meta["schema_version"] = 99
    pq.write_table(table.replace_schema_metadata({b"acqsim": json.dumps(meta)}), path)


def _other_run(path: Path) -> None:
    """A shard of another scenario in this run's directory."""
    table = pq.read_table(path)
    meta = json.loads(table.schema.metadata[b"acqsim"])
    meta["scenario_toml"] = scenario().with_overrides({"reset.energy_J": 5.0}).to_toml()
    pq.write_table(table.replace_schema_metadata({b"acqsim": json.dumps(meta)}), path)


@pytest.mark.parametrize(
    ("spoil", "message"),
    [
        (_truncated, "not a readable Parquet file"),
        (_foreign, "without acqsim metadata"),
        (_other_version, "schema version 99"),
        (_other_run, "another run"),
    ],
)
def test_bad_shard_exits_2_naming_it_unless_skipped(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], spoil: object, message: str
) -> None:
    run = write_synthetic(tmp_path / "run")
    good = run / "shard-000000000-000000004.parquet"
    bad = run / "shard-000000004-000000008.parquet"
    bad.write_bytes(good.read_bytes())
    spoil(bad)  # type: ignore[operator]
    assert main(["analyze", str(run)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and message in err
    assert len(err.strip().splitlines()) == 1
    assert main(["analyze", str(run), "--skip-bad", "--json"]) == 0
    cap = capsys.readouterr()
    assert "skipped 1 bad shard" in cap.err
    out = json.loads(cap.out)
    assert out["shards_skipped"] == 1 and out["energy_J"]["mean"] == pytest.approx(40.0)


def test_input_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["analyze", str(tmp_path / "nope")]) == 2
    assert "no such run directory" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["analyze", str(tmp_path / "empty")]) == 2
    assert "no shards" in capsys.readouterr().err
    with pytest.raises(InputError, match="no readable shards"):
        d = tmp_path / "allbad"
        d.mkdir()
        _foreign(d / "a.parquet")
        reading.load_run(d, skip_bad=True)


# -------------------------------------------------------- real small runs ---


@pytest.fixture(scope="module")
def small_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("analysis") / "run"
    run(fast_scenario(), trials=3, seed=2, out=out, shard_size=2)
    return out


def test_html_report_mentions_skipped_shards(small_run: Path, tmp_path: Path) -> None:
    d = tmp_path / "run"
    shutil.copytree(small_run, d)
    (d / shard_name(2, 3)).write_bytes(b"broken")
    a = compare.analyze_log(reading.load_run(d, skip_bad=True))
    html = report.write_html(a, tmp_path / "r.html", fmt).read_text()
    assert "1 bad shard(s) skipped" in html


def test_run_without_manifest_is_analysed(small_run: Path, tmp_path: Path) -> None:
    d = tmp_path / "run"
    shutil.copytree(small_run, d)
    (d / MANIFEST).unlink()
    log = reading.load_run(d)
    assert log.trials_expected == 3 and len(log.shards) == 2


def test_run_of_an_earlier_version_is_read_and_resumed(small_run: Path, tmp_path: Path) -> None:
    """A run directory of the layout before ``_manifest.json`` (``manifest.json``)."""
    d = tmp_path / "run"
    shutil.copytree(small_run, d)
    old = json.loads((d / MANIFEST).read_text())
    del old["shards"]
    (d / MANIFEST).rename(d / LEGACY_MANIFEST)
    (d / LEGACY_MANIFEST).write_text(json.dumps(old))
    assert reading.load_run(d).trials_expected == 3
    result = run(fast_scenario(), trials=3, seed=2, out=d, shard_size=2)
    assert (result.shards_run, result.shards_reused) == (0, 2)
    assert not (d / LEGACY_MANIFEST).exists()
    assert set(json.loads((d / MANIFEST).read_text())["shards"]) == {
        shard_name(0, 2),
        shard_name(2, 3),
    }


def test_analyze_writes_plots(
    capsys: pytest.CaptureFixture[str], small_run: Path, tmp_path: Path
) -> None:
    assert main(["analyze", str(small_run), "--plots", str(tmp_path / "p")]) == 0
    assert (tmp_path / "p" / "analysis.png").is_file()
    assert "wrote" in capsys.readouterr().out


def test_invalid_scenario_in_shard_metadata(small_run: Path, tmp_path: Path) -> None:
    d = tmp_path / "run"
    shutil.copytree(small_run, d)
    (d / MANIFEST).unlink()  # no digests: the shard is rewritten on purpose
    p = d / shard_name(0, 2)
    table = pq.read_table(p)
    meta = json.loads(table.schema.metadata[META_KEY])
    meta["scenario_toml"] = "[scan\n"
    pq.write_table(table.replace_schema_metadata({META_KEY: json.dumps(meta)}), p)
    with pytest.raises(InputError, match="the scenario in its metadata is invalid"):
        reading.load_run(d)


def test_figures_leave_the_pyplot_backend_alone(small_run: Path) -> None:
    import matplotlib

    before = matplotlib.get_backend()
    a = compare.analyze_log(reading.load_run(small_run))
    fig = figures.report_figure(a)
    assert isinstance(fig, Figure) and len(fig.axes) == 3
    assert matplotlib.get_backend() == before
