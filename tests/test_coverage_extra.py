"""Branches the other test files leave out: CLI formatting and output paths, error
mapping, the event recorder's helpers, the runner's progress bar and checks,
and a few analysis and timeline edges."""

from __future__ import annotations

import errno
import json
import math
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

import acqsim
from acqsim import analysis, cli, cli_run, runner, timeline
from acqsim.engine import EngineConfig
from acqsim.errors import InputError
from acqsim.eventlog import COLUMNS, EventRecorder, _jsonable, read_events
from acqsim.runner import run, run_shard, shard_ranges, trial_table
from reliability_helpers import FAST_ARGS, MEDIUM, fast_scenario

S = str(MEDIUM)


@pytest.fixture(scope="module")
def small_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("extra") / "run"
    run(fast_scenario(), trials=3, seed=2, out=out, shard_size=2)
    return out


# -------------------------------------------------------------------- cli ---


def test_json_helpers_and_formatting() -> None:
    assert json.loads(cli.dump_json({"a": np.float64(1.5), "b": [math.inf, (1, math.nan)]})) == {
        "a": 1.5,
        "b": [None, [1, None]],
    }
    with pytest.raises(TypeError, match="not JSON serialisable: object"):
        cli.dump_json({"x": object()})
    assert cli._fmt(None) == "-"
    assert cli._fmt(True) == "True"
    assert cli._fmt(7) == "7"
    assert cli._fmt(math.inf) == "inf"
    assert cli._fmt(0.123456) == "0.1235"
    assert cli._fmt("text") == "text"


def test_one_line_escapes_line_breaks_and_control_characters() -> None:
    assert cli._one_line("plain é") == "plain é"
    assert cli._one_line("a\nb\r\x00c\u2028") == "a\\nb\\r\\x00c\\u2028"


def test_optimize_table_and_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["optimize", S]) == 0
    out = capsys.readouterr().out
    assert "acqsim optimize" in out and "scan-stare d (urad)" in out
    assert cli.main(["optimize", S, "--json"]) == 0
    assert "numeric" in json.loads(capsys.readouterr().out)


def test_predict_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["predict", S]) == 0
    cap = capsys.readouterr()
    assert "transmit power P_t (eq. 7)" in cap.out and cap.err == ""


def test_closed_form_failure_is_one_line(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import acqsim.theory

    def overflow(_: object) -> object:
        raise OverflowError("math range error")

    monkeypatch.setattr(acqsim.theory, "predict", overflow)
    assert cli.main(["predict", S]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {S}: the scenario's values are outside") and err.count("\n") == 1


def test_keyboard_interrupt_exits_130(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def interrupted(_: object) -> int:
        raise KeyboardInterrupt

    monkeypatch.setattr(cli_run, "cmd_run", interrupted)
    assert cli.main(["run", S]) == 130
    assert capsys.readouterr().err == "interrupted\n"


def test_package_run_entry_point(tmp_path: Path) -> None:
    result = acqsim.run(fast_scenario(), trials=1, seed=1, out=None)
    assert len(result.trials) == 1  # type: ignore[attr-defined]


# ---------------------------------------------------------------- cli_run ---


def test_run_table_output_and_resume_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    argv = ["run", S, *FAST_ARGS, "--trials", "3", "--shard-size", "2", "--workers", "1",
            "--seed", "2", "--quiet", "--out", str(tmp_path / "o")]  # fmt: skip
    assert cli.main(argv) == 0
    out = capsys.readouterr().out
    assert "acqsim run:" in out and "energy (J)" in out and "±" in out
    (tmp_path / "o" / runner.shard_name(0, 2)).unlink()
    assert cli.main(argv) == 0
    assert "resumed: 1 shard(s) reused, 1 run" in capsys.readouterr().out


def test_single_trial_table_has_no_interval(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    argv = ["run", S, *FAST_ARGS, "--trials", "1", "--workers", "1", "--quiet",
            "--out", str(tmp_path / "o")]  # fmt: skip
    assert cli.main(argv) == 0
    summary = cli_run.run_summary(run(fast_scenario(), trials=1, seed=0, out=None))
    assert math.isnan(summary["energy_J"]["sem"])
    assert "energy (J)" in capsys.readouterr().out


def test_default_out_directory(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", S, *FAST_ARGS, "--trials", "1", "--workers", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)["out"]
    h = fast_scenario().content_hash[:8]
    assert out == f"runs/geo_ground_medium-{h}-s20240601-n1-windowed"
    assert (tmp_path / out / "manifest.json").is_file()


def test_os_error_lines(tmp_path: Path) -> None:
    out = tmp_path / "o"
    e = cli_run._os_error(out, OSError(errno.ENOSPC, "No space left on device"))
    assert str(e) == f"--out {out}: write failed (No space left on device)"
    e = cli_run._os_error(out, PermissionError(errno.EACCES, "Permission denied", str(out / "x")))
    assert str(e) == f"--out {out}: cannot write (Permission denied: x)"
    other = tmp_path / "elsewhere.csv"
    e = cli_run._os_error(out, FileNotFoundError(errno.ENOENT, "No such file", str(other)))
    assert str(e).startswith(f"{other}: cannot access (No such file) while running into --out")
    e = cli_run._os_error(out, OSError("Error writing bytes.\nDetail: [errno 28]"))
    assert str(e) == f"--out {out}: write failed (Error writing bytes.)"
    assert str(cli_run._os_error(out, OSError())) == f"--out {out}: write failed (OSError)"


def test_psd_file_unreadable_for_another_reason(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import acqsim.vibration

    psd = tmp_path / "j.csv"

    def refuse(path: object) -> object:
        raise PermissionError(errno.EACCES, "Permission denied", str(path))

    monkeypatch.setattr(acqsim.vibration, "from_psd_file", refuse)
    sc = fast_scenario(f"vibration.psd_file={psd}")
    with pytest.raises(InputError, match=r"j\.csv: cannot read \(Permission denied\)"):
        cli_run.check_engine_inputs(sc)


def test_print_warnings_one_line_each(capsys: pytest.CaptureFixture[str]) -> None:
    cli_run.print_warnings(["a\nb", "c"])
    assert capsys.readouterr().err == "warning: a\\nb\nwarning: c\n"


# --------------------------------------------------------------- eventlog ---


def test_recorder_extend_and_clear() -> None:
    a, b = EventRecorder(), EventRecorder()
    a.emit(trial=0, mode="scan-stare", terminal=1, field=0, event="field_start", t_s=0.0,
           power_W=1.0, energy_J=0.0, terminal_energy_J=0.0)  # fmt: skip
    b.extend(a)
    b.extend(a)
    assert b.rows == 2 and b.table().num_rows == 2
    b.clear()
    assert b.rows == 0 and b.table().num_rows == 0


def test_eventlog_metadata_values_and_empty_reads() -> None:
    assert _jsonable(np.int32(3)) == 3
    with pytest.raises(TypeError):
        _jsonable(object())
    empty = read_events([])
    assert list(empty.columns) == list(COLUMNS) and empty.empty


# ----------------------------------------------------------------- runner ---


def test_runner_small_pieces(small_run: Path) -> None:
    with pytest.raises(ValueError, match=">= 1"):
        shard_ranges(0, 5)
    assert shard_ranges(5, 2) == [(0, 2), (2, 4), (4, 5)]
    assert list(trial_table(read_events([])).columns) == list(runner.TRIAL_COLUMNS)
    result = run(fast_scenario(), trials=3, seed=2, out=small_run, shard_size=2)
    arrays = runner.per_trial_arrays(result)
    assert set(arrays) == set(runner.TRIAL_COLUMNS) and len(arrays["trial"]) == 3
    assert result.p_snr == pytest.approx(
        result.trials["fov_snr_ok"].sum() / result.trials["fov_fields"].sum()
    )


def test_run_shard_configuration(tmp_path: Path) -> None:
    sc = fast_scenario()
    rows = run_shard(sc.values, "windowed", 3, 0, 1, None)
    assert [r["trial"] for r in rows] == [0]
    cfg = EngineConfig.from_scenario(sc, sampling="windowed", seed=4)
    with pytest.raises(ValueError, match="does not match"):
        run_shard(sc.values, "windowed", 3, 0, 1, None, config=cfg)
    ticks: list[int] = []
    again = run_shard(sc.values, "windowed", 4, 0, 2, str(tmp_path), ticks.append, cfg)
    assert ticks == [1, 1] and len(again) == 2
    assert (tmp_path / runner.shard_name(0, 2)).is_file()


def test_progress_bar_on_a_terminal(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    seen: list[tuple[int, int]] = []
    result = run(
        fast_scenario(), trials=3, seed=1, out=tmp_path / "o", shard_size=2, quiet=False,
        on_shard=lambda a, b: seen.append((a, b)),
    )  # fmt: skip
    assert seen == [(0, 2), (2, 3)] and len(result.trials) == 3
    capsys.readouterr()


def test_overwrite_of_shards_without_manifest(small_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "o"
    shutil.copytree(small_run, out)
    (out / runner.MANIFEST).unlink()
    (out / (runner.shard_name(0, 2) + ".tmp")).write_bytes(b"x")
    result = run(fast_scenario(), trials=3, seed=2, out=out, shard_size=2, overwrite=True)
    assert result.shards_run == 2
    assert not list(out.glob("*.tmp"))


def test_allocator_tuning_can_be_turned_off(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(runner, "_ALLOCATOR_TUNED", False)
    monkeypatch.setenv("ACQSIM_MALLOC_TUNING", "0")
    assert runner.tune_allocator() is False


def test_dask_missing_is_one_line(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # import fails
    with pytest.raises(InputError, match="--dask: the dask extra is not installed"):
        run(fast_scenario(), trials=1, seed=1, out=None, dask="tcp://127.0.0.1:1")


# --------------------------------------------------------------- analysis ---


def test_expand_values_limit() -> None:
    with pytest.raises(InputError, match="at most 10000"):
        analysis.expand_values("0:20000:1")


def test_sweep_description_errors(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not a readable sweep description"):
        analysis.load_sweep(tmp_path)
    (tmp_path / analysis.SWEEP_FILE).write_text('{"kind": "other"}')
    with pytest.raises(InputError, match="not an acqsim sweep description"):
        analysis.load_sweep(tmp_path)


def test_sweep_with_a_point_not_run_yet(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    base = fast_scenario()
    grid = [("scan.fou_mrad", [0.3, 0.35])]
    out = tmp_path / "sw"
    desc = analysis.sweep(base, grid, trials=2, out=out, seed=1)
    shutil.rmtree(out / desc["points"][1]["dir"])
    sa = analysis.analyze_sweep(out)
    assert sa.points[1] is None and int(sa.table["trials"].iloc[1]) == 0
    assert cli.main(["analyze", str(out), "--json"]) == 0
    points = json.loads(capsys.readouterr().out)["points"]
    assert [p["trials"] for p in points] == [2, 0]
    assert cli.main(["analyze", str(out), "--plots", str(tmp_path / "plots")]) == 0
    text = capsys.readouterr().out
    assert "not run" in text and "wrote" in text
    with pytest.raises(InputError, match="holds another sweep"):
        analysis.sweep(base, grid, trials=3, out=out, seed=1)
    with pytest.raises(InputError, match="--trials"):
        analysis.sweep(base, grid, trials=0, out=out, seed=1)


def test_html_report_mentions_skipped_shards(small_run: Path, tmp_path: Path) -> None:
    d = tmp_path / "run"
    shutil.copytree(small_run, d)
    (d / runner.shard_name(2, 3)).write_bytes(b"broken")
    a = analysis.analyze_log(analysis.load_run(d, skip_bad=True))
    html = analysis.write_html(a, tmp_path / "r.html", cli._fmt).read_text()
    assert "1 bad shard(s) skipped" in html


def test_run_without_manifest_is_analysed(small_run: Path, tmp_path: Path) -> None:
    d = tmp_path / "run"
    shutil.copytree(small_run, d)
    (d / runner.MANIFEST).unlink()
    log = analysis.load_run(d)
    assert log.trials_expected == 3 and len(log.shards) == 2


def test_analyze_writes_plots(
    capsys: pytest.CaptureFixture[str], small_run: Path, tmp_path: Path
) -> None:
    assert cli.main(["analyze", str(small_run), "--plots", str(tmp_path / "p")]) == 0
    assert (tmp_path / "p" / "analysis.png").is_file()
    assert "wrote" in capsys.readouterr().out


def test_invalid_scenario_in_shard_metadata(small_run: Path, tmp_path: Path) -> None:
    import pyarrow.parquet as pq

    from acqsim.eventlog import META_KEY

    d = tmp_path / "run"
    shutil.copytree(small_run, d)
    p = d / runner.shard_name(0, 2)
    table = pq.read_table(p)
    meta = json.loads(table.schema.metadata[META_KEY])
    meta["scenario_toml"] = "[scan\n"
    pq.write_table(table.replace_schema_metadata({META_KEY: json.dumps(meta)}), p)
    with pytest.raises(InputError, match="the scenario in its metadata is invalid"):
        analysis.load_run(d)


# --------------------------------------------------------------- timeline ---


def test_timeline_edges(small_run: Path, tmp_path: Path) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(InputError, match="no shards"):
        timeline.load_trial(empty, 0)
    assert timeline._time_unit(10_000.0) == (3600.0, "h")
    assert timeline._time_unit(600.0) == (60.0, "min")
    assert timeline._time_unit(5.0) == (1.0, "s")
    events, params = timeline.load_trial(small_run, 0)
    with pytest.raises(InputError, match="no events"):
        timeline.timeline_figure(events.iloc[0:0], params)
