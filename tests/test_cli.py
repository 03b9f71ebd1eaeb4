"""The command line's output: formatting, tables, JSON, one-line errors and warnings."""

from __future__ import annotations

import errno
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import acqsim
from acqsim import theory
from acqsim.analysis.compare import run_summary
from acqsim.cli import main
from acqsim.cli import run as cli_run
from acqsim.cli.format import dump_json, fmt, print_warnings
from acqsim.errors import ParameterError, one_line
from acqsim.runner.run import run
from acqsim.runner.shards import shard_name
from reliability_helpers import FAST_ARGS, MEDIUM, fast_scenario

S = str(MEDIUM)


def test_json_helpers_and_formatting() -> None:
    assert json.loads(dump_json({"a": np.float64(1.5), "b": [math.inf, (1, math.nan)]})) == {
        "a": 1.5,
        "b": [None, [1, None]],
    }
    with pytest.raises(TypeError, match="not JSON serialisable: object"):
        dump_json({"x": object()})
    assert fmt(None) == "-"
    assert fmt(True) == "True"
    assert fmt(7) == "7"
    assert fmt(math.inf) == "inf"
    assert fmt(0.123456) == "0.1235"
    assert fmt("text") == "text"


def test_one_line_escapes_line_breaks_and_control_characters() -> None:
    assert one_line("plain é") == "plain é"
    assert one_line("a\nb\r\x00c\u2028") == "a\\nb\\r\\x00c\\u2028"


def test_print_warnings_one_line_each(capsys: pytest.CaptureFixture[str]) -> None:
    print_warnings(["a\nb", "c"])
    assert capsys.readouterr().err == "warning: a\\nb\nwarning: c\n"


def test_parameter_error_names_the_parameter_or_the_flag() -> None:
    e = ParameterError("trials", "must be >= 1 (got 0)")
    assert str(e) == "trials must be >= 1 (got 0)"
    assert e.with_name("--trials") == "--trials: must be >= 1 (got 0)"
    e = ParameterError("out", "exists and is not a directory", Path("runs/x"))
    assert str(e) == "out runs/x: exists and is not a directory"
    assert e.with_name("--out") == "--out runs/x: exists and is not a directory"


def test_optimize_table_and_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["optimize", S]) == 0
    out = capsys.readouterr().out
    assert "acqsim optimize" in out and "scan-stare d (urad)" in out
    assert main(["optimize", S, "--json"]) == 0
    assert "numeric" in json.loads(capsys.readouterr().out)


def test_predict_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["predict", S]) == 0
    cap = capsys.readouterr()
    assert "transmit power P_t (eq. 7)" in cap.out and cap.err == ""


def test_closed_form_failure_is_one_line(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def overflow(_: object) -> object:
        raise OverflowError("math range error")

    monkeypatch.setattr(theory, "predict", overflow)  # cmd_predict imports it on use
    assert main(["predict", S]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {S}: the scenario's values are outside") and err.count("\n") == 1


def test_keyboard_interrupt_exits_130(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def interrupted(_: object) -> int:
        raise KeyboardInterrupt

    monkeypatch.setattr(cli_run, "cmd_run", interrupted)
    assert main(["run", S]) == 130
    assert capsys.readouterr().err == "interrupted\n"


def test_package_run_entry_point() -> None:
    result = acqsim.run(fast_scenario(), trials=1, seed=1, out=None)
    assert len(result.trials) == 1


def test_run_table_output_and_resume_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    argv = ["run", S, *FAST_ARGS, "--trials", "3", "--shard-size", "2", "--workers", "1",
            "--seed", "2", "--quiet", "--out", str(tmp_path / "o")]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "acqsim run:" in out and "energy (J)" in out and "±" in out
    (tmp_path / "o" / shard_name(0, 2)).unlink()
    assert main(argv) == 0
    assert "resumed: 1 shard(s) reused, 1 run" in capsys.readouterr().out


def test_single_trial_table_has_no_interval(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    argv = ["run", S, *FAST_ARGS, "--trials", "1", "--workers", "1", "--quiet",
            "--out", str(tmp_path / "o")]  # fmt: skip
    assert main(argv) == 0
    summary = run_summary(run(fast_scenario(), trials=1, seed=0, out=None))
    assert math.isnan(summary["energy_J"]["sem"])
    assert "energy (J)" in capsys.readouterr().out


def test_default_out_directory(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["run", S, *FAST_ARGS, "--trials", "1", "--workers", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)["out"]
    h = fast_scenario().content_hash[:8]
    assert out == f"runs/geo_ground_medium-{h}-s20240601-n1-windowed"
    assert (tmp_path / out / "_manifest.json").is_file()


def test_os_error_lines(tmp_path: Path) -> None:
    out = tmp_path / "o"
    e = cli_run.os_error(out, OSError(errno.ENOSPC, "No space left on device"))
    assert str(e) == f"--out {out}: write failed (No space left on device)"
    e = cli_run.os_error(out, PermissionError(errno.EACCES, "Permission denied", str(out / "x")))
    assert str(e) == f"--out {out}: cannot write (Permission denied: x)"
    other = tmp_path / "elsewhere.csv"
    e = cli_run.os_error(out, FileNotFoundError(errno.ENOENT, "No such file", str(other)))
    assert str(e).startswith(f"{other}: cannot access (No such file) while running into --out")
    e = cli_run.os_error(out, OSError("Error writing bytes.\nDetail: [errno 28]"))
    assert str(e) == f"--out {out}: write failed (Error writing bytes.)"
    assert str(cli_run.os_error(out, OSError())) == f"--out {out}: write failed (OSError)"


def test_python_dash_m_runs_the_command() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "acqsim.cli", "--version"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0 and out.stdout.strip() == f"acqsim {acqsim.__version__}"
