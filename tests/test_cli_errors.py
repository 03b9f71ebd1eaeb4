"""Bad input everywhere: every command ends a bad flag, file or value with exactly one
stderr line ``error: ...`` naming it, exit status 2, no traceback, and nothing
left in ``--out`` that looks like a result.

Most cases call :func:`acqsim.cli.main` in process (an exception escaping it
would fail the test, so "no traceback" is checked too); a few run the CLI in a
fresh interpreter. A read-only directory and a full disk are real where a
private mount namespace is available (``unshare -rm``: tests run as root, and
root ignores permission bits), and simulated by monkeypatching otherwise.
"""

from __future__ import annotations

import errno
import os
import shutil
from pathlib import Path

import pandas as pd
import pytest

from acqsim import atomic
from acqsim.cli import main
from acqsim.io import eventlog
from acqsim.runner import checks
from acqsim.runner.manifest import MANIFEST
from acqsim.runner.run import run
from acqsim.runner.shards import shard_name
from reliability_helpers import (
    FAST_ARGS,
    MEDIUM,
    acqsim,
    assert_one_error_line,
    complete_looking_files,
    event_table,
    fast_scenario,
    in_namespace,
    namespaces_available,
    shell_command,
)

S = str(MEDIUM)
RUN1 = ["--trials", "1", "--workers", "1", "--quiet"]


def one_error(capsys: pytest.CaptureFixture[str], argv: list[str], *needles: str) -> str:
    """Run ``acqsim ARGV`` in process; assert exit 2 and one ``error:`` line with ``needles``."""
    code = main(argv)
    cap = capsys.readouterr()
    lines = [ln for ln in cap.err.splitlines() if ln.strip()]
    assert code == 2, (code, cap.err)
    errors = [ln for ln in lines if ln.startswith("error:")]
    assert len(errors) == 1 and not [ln for ln in lines if not ln.startswith("warning:")][1:], lines
    assert cap.out == "", cap.out
    for needle in needles:
        assert needle in errors[0], (needle, errors[0])
    return errors[0]


# ---------------------------------------------------- flags and scenario ---


@pytest.mark.parametrize("flag", ["--trials", "--workers", "--shard-size"])
@pytest.mark.parametrize("value", ["0", "-3", "1.5", "many", ""])
def test_run_count_flags(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, flag: str, value: str
) -> None:
    one_error(capsys, ["run", S, flag, value, "--out", str(tmp_path / "o")], flag)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("value", ["-1", "1.5", "x", "1e3"])
def test_run_seed_flag(capsys: pytest.CaptureFixture[str], tmp_path: Path, value: str) -> None:
    one_error(capsys, ["run", S, "--seed", value, "--out", str(tmp_path / "o")], "--seed")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("argv", "needles"),
    [
        (["run", "missing.toml"], ["missing.toml", "no such file"]),
        (["run", "."], [".", "directory"]),
        (["run", S, "--set", "noequals"], ["--set", "section.key=value"]),
        (["run", S, "--set", "scan.nokey=1"], ["scan.nokey", "unknown key"]),
        (["run", S, "--set", "nosection.key=1"], ["nosection.key", "unknown section"]),
        (["run", S, "--set", "scan.fou_mrad=abc"], ["scan.fou_mrad", "number"]),
        (["run", S, "--set", "scan.fou_mrad=-1"], ["scan.fou_mrad", "> 0"]),
        (["run", S, "--set", "scan.fou_mrad="], ["scan.fou_mrad", "empty"]),
        (["run", S, "--set", "mission.mode=triple"], ["mission.mode"]),
        (["run", S, "--sampling", "some"], ["--sampling"]),
        (["run", S, "--bogus"], ["--bogus"]),
        (["run"], ["scenario"]),
        (["predict", "missing.toml"], ["missing.toml"]),
        (["predict", S, "--set", "scan.coverage_factor=1.5"], ["scan.coverage_factor"]),
        (["optimize", S, "--set", "a=b"], ["--set"]),
        (["nonsense"], ["nonsense"]),
    ],
)
def test_bad_scenario_and_flags(
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    argv: list[str],
    needles: list[str],
) -> None:
    monkeypatch.chdir(tmp_path)
    one_error(capsys, argv, *needles)
    assert list(tmp_path.iterdir()) == []  # no default runs/ directory either


def test_out_is_a_regular_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    f = tmp_path / "file"
    f.write_text("mine")
    one_error(capsys, ["run", S, *FAST_ARGS, *RUN1, "--out", str(f)], f"--out {f}", "not a dir")
    assert f.read_text() == "mine"
    under = f / "sub"
    one_error(capsys, ["run", S, *FAST_ARGS, *RUN1, "--out", str(under)], f"--out {under}")


def test_errors_end_to_end_have_no_traceback(tmp_path: Path) -> None:
    proc = acqsim("run", S, "--trials", "0", "--out", str(tmp_path / "o"))
    assert_one_error_line(proc, "--trials", ">= 1")
    proc = acqsim("run", S, *FAST_ARGS, *RUN1, "--out", str(tmp_path / "f" / "x"), cwd=tmp_path)
    assert proc.returncode == 0  # a missing parent is created
    (tmp_path / "file").write_text("")
    proc = acqsim("run", S, *FAST_ARGS, *RUN1, "--out", str(tmp_path / "file"))
    assert_one_error_line(proc, "--out", "not a directory")


# ---------------------------------------------------------------- PSD ---

HEADER = "frequency_Hz,psd_rad2_per_Hz\n"


@pytest.mark.parametrize(
    ("text", "needles"),
    [
        ("frequency,psd\n1,1e-12\n2,1e-12\n", ["row 1", "header"]),
        (HEADER + "1,1e-12\n2,abc\n", ["row 3", "not a number", "2,abc"]),
        (HEADER + "1,1e-12\n2,-1e-12\n", ["row 3", "negative"]),
        (HEADER + "1,1e-12\n1,1e-12\n", ["row 3", "frequency not above"]),
        (HEADER + "1,1e-12\n2,1e-12,3\n", ["row 3", "2 columns"]),
        (HEADER + "1,1e-12\n2,nan\n", ["row 3", "non-finite"]),
        (HEADER + "1,1e-12\n\n\n5,inf\n", ["row 5", "non-finite"]),
        (HEADER + "1,1e-12\n", ["at least 2 data rows"]),
        ("", ["row 1", "empty file"]),
        (HEADER + '1,1e-12\n"2\nx",3\n', ["row 3", "\\n"]),
        (HEADER + "1,1e-12\n2,1e-12\x00\n", ["row 3"]),
        (HEADER + "0,0\n200,0\n", ["PSD is zero"]),
    ],
)
def test_psd_file_with_bad_rows(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, text: str, needles: list[str]
) -> None:
    psd = tmp_path / "jitter.csv"
    psd.write_text(text, newline="")
    out = tmp_path / "out"
    line = one_error(
        capsys,
        ["run", S, *FAST_ARGS, "--set", f"vibration.psd_file={psd}", *RUN1, "--out", str(out)],
        *needles,
    )
    assert str(psd) in line or "vibration" in line
    assert "\x00" not in line
    assert not out.exists()


@pytest.mark.parametrize("kind", ["missing", "directory", "binary"])
def test_psd_file_unreadable(capsys: pytest.CaptureFixture[str], tmp_path: Path, kind: str) -> None:
    psd = tmp_path / "jitter.csv"
    if kind == "directory":
        psd.mkdir()
    elif kind == "binary":
        psd.write_bytes(b"\xff\xfe\x00\x81garbage")
    want = {"missing": "no such file", "directory": "directory", "binary": "UTF-8"}[kind]
    out = tmp_path / "out"
    one_error(
        capsys,
        ["run", S, *FAST_ARGS, "--set", f"vibration.psd_file={psd}", *RUN1, "--out", str(out)],
        str(psd),
        "vibration.psd_file",
        want,
    )
    assert not out.exists()


def test_psd_error_end_to_end(tmp_path: Path) -> None:
    psd = tmp_path / "jitter.csv"
    psd.write_text(HEADER + "1,1e-12\n2,oops\n")
    proc = acqsim(
        "run", S, "--set", f"vibration.psd_file={psd}", *RUN1, "--out", str(tmp_path / "o")
    )
    assert_one_error_line(proc, str(psd), "row 3", "not a number")


def test_good_psd_file_runs(tmp_path: Path) -> None:
    psd = tmp_path / "jitter.csv"
    psd.write_text(HEADER + "0,1e-12\n50,2e-12\n100,1e-12\n")
    code = main(
        ["run", S, *FAST_ARGS, "--set", f"vibration.psd_file={psd}", *RUN1,
         "--out", str(tmp_path / "o"), "--json"]
    )  # fmt: skip
    assert code == 0
    assert len(complete_looking_files(tmp_path / "o")) == 1


def test_psd_file_relative_to_the_scenario(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A relative ``vibration.psd_file`` is found next to the scenario, from any directory."""
    scen_dir = tmp_path / "mission"
    scen_dir.mkdir()
    text = MEDIUM.read_text().replace(
        "bandwidth_Hz = 100.0", 'bandwidth_Hz = 100.0\npsd_file = "jitter.csv"'
    )
    (scen_dir / "s.toml").write_text(text)
    (scen_dir / "jitter.csv").write_text(HEADER + "0,1e-12\n100,1e-12\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    code = main(["run", str(scen_dir / "s.toml"), *FAST_ARGS, *RUN1, "--out", "o", "--json"])
    assert code == 0
    assert len(complete_looking_files(elsewhere / "o")) == 1


def test_jitter_band_the_filter_cannot_hold(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    # legal for the scenario (below Nyquist, 5 kHz) but above f_s / 4 for the polyphase filter
    one_error(
        capsys,
        ["run", S, "--set", "vibration.bandwidth_Hz=3000", *RUN1, "--out", str(tmp_path / "o")],
        "vibration",
        "bandwidth_Hz",
    )
    assert not (tmp_path / "o").exists()


# ------------------------------------------------- write failures ---


def _no_result_files(out: Path) -> None:
    assert complete_looking_files(out) == []
    assert not list(out.glob("shard-*.tmp"))


def test_full_disk_simulated(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def full(*args: object, **kwargs: object) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(eventlog.pq, "write_table", full)
    out = tmp_path / "o"
    one_error(capsys, ["run", S, *FAST_ARGS, *RUN1, "--out", str(out)], f"--out {out}", "No space")
    _no_result_files(out)


def test_full_disk_after_some_shards_keeps_them_and_resumes(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    real = eventlog.pq.write_table
    calls = {"n": 0}

    def fills_up(table: object, where: object, **kwargs: object) -> None:
        calls["n"] += 1
        if calls["n"] == 3:
            Path(str(where)).write_bytes(b"PAR1 partial")  # the disk fills mid-file
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real(table, where, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(eventlog.pq, "write_table", fills_up)
    out = tmp_path / "o"
    argv = ["run", S, *FAST_ARGS, "--trials", "8", "--shard-size", "2", "--seed", "3",
            "--workers", "1", "--quiet", "--out", str(out)]  # fmt: skip
    one_error(capsys, argv, "No space")
    assert [p.name for p in complete_looking_files(out)] == [shard_name(0, 2), shard_name(2, 4)]
    assert not list(out.glob("*.tmp"))  # the partial file is removed
    monkeypatch.setattr(eventlog.pq, "write_table", real)
    assert main([*argv, "--json"]) == 0
    ref = run(fast_scenario(), trials=8, seed=3, out=tmp_path / "ref", shard_size=2)
    pd.testing.assert_frame_equal(event_table(out), event_table(tmp_path / "ref"))
    assert len(ref.trials) == 8


def test_rename_refused_simulated(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A read-only --out as root can only be simulated: the shard's rename is refused."""

    def refuse(src: object, dst: object) -> None:
        if not str(dst).endswith(".parquet"):  # shards only; the manifest is written
            os.replace(src, dst)  # type: ignore[arg-type]
            return
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(src), None, str(dst))

    class OsRefusingRename:  # the atomic writer's view of os
        replace = staticmethod(refuse)

        def __getattr__(self, name: str) -> object:
            return getattr(os, name)

    monkeypatch.setattr(atomic, "os", OsRefusingRename())
    out = tmp_path / "o"
    one_error(
        capsys, ["run", S, *FAST_ARGS, *RUN1, "--out", str(out)], f"--out {out}", "cannot write"
    )
    _no_result_files(out)
    assert (out / MANIFEST).exists()


def test_manifest_write_refused_simulated(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:

    def refuse(src: object, dst: object) -> None:
        raise PermissionError(errno.EROFS, os.strerror(errno.EROFS), str(src))

    monkeypatch.setattr(atomic.os, "replace", refuse)
    out = tmp_path / "o"
    one_error(capsys, ["run", S, *FAST_ARGS, *RUN1, "--out", str(out)], f"--out {out}", "Read-only")
    assert not (out / MANIFEST).exists()
    _no_result_files(out)


needs_ns = pytest.mark.skipif(
    not namespaces_available(), reason="no private mount namespace (unshare -rm)"
)


@needs_ns
def test_read_only_out_directory(tmp_path: Path) -> None:
    ro = tmp_path / "ro"
    (ro / "run").mkdir(parents=True)
    run_cmd = shell_command(["run", S, *FAST_ARGS, *RUN1, "--out", str(ro / "run")])
    new_cmd = shell_command(["run", S, *FAST_ARGS, *RUN1, "--out", str(ro / "new")])
    proc = in_namespace(
        f"mount --bind {ro} {ro} && mount -o remount,bind,ro {ro} && "
        f"{run_cmd}; echo rc=$? >&2; {new_cmd}"
    )
    first, rest = proc.stderr.split("rc=", 1)
    assert first.startswith("error: --out") and "Read-only file system" in first, proc.stderr
    assert rest.startswith("2\n"), proc.stderr
    assert_one_error_line(
        type(proc)(proc.args, proc.returncode, proc.stdout, rest.split("\n", 1)[1]),
        "--out",
        "Read-only file system",
    )
    assert list((ro / "run").iterdir()) == []
    assert not (ro / "new").exists()


@needs_ns
def test_real_full_disk_then_resume_after_space_is_freed(tmp_path: Path) -> None:
    """A 48 KiB tmpfs holds the manifest and a few shards; the run fails with one line,
    leaves only complete shards, and resumes once the file system is larger."""
    disk = tmp_path / "disk"
    disk.mkdir()
    out = disk / "run"
    args = ["run", S, *FAST_ARGS, "--trials", "16", "--shard-size", "2", "--seed", "9",
            "--workers", "1", "--quiet", "--out", str(out)]  # fmt: skip
    cmd = shell_command(args)
    keep = tmp_path / "kept"
    proc = in_namespace(
        f"mount -t tmpfs -o size=48k tmpfs {disk} && {{ {cmd}; echo rc=$? >&2; }} && "
        f"cp -r {out} {keep} && mount -o remount,size=4m {disk} && {cmd} --json >/dev/null && "
        f"cp -r {out} {tmp_path / 'final'}"
    )
    first = proc.stderr.split("rc=", 1)[0]
    lines = [ln for ln in first.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: --out"), proc.stderr
    assert "No space left on device" in lines[0]
    assert "rc=2" in proc.stderr
    kept = complete_looking_files(keep)
    assert 0 < len(kept) < 8
    for f in kept:
        eventlog.read_events(f)  # complete, readable
    assert not list(keep.glob("*.tmp"))
    ref = tmp_path / "ref"
    run(fast_scenario(), trials=16, seed=9, out=ref, shard_size=2)
    pd.testing.assert_frame_equal(event_table(tmp_path / "final"), event_table(ref))


# ---------------------------------------------------- warnings ---


def _warnings(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if ln.startswith("warning:")]


def test_predict_warns_of_epsilon_above_one(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["predict", S, "--set", "scan.speed_urad_per_s=30", "--json"]) == 0
    cap = capsys.readouterr()
    (w,) = _warnings(cap.err)
    assert "epsilon" in w and "= 2 > 1" in w and "85.3 %" in w and "Table 2" in w
    assert cap.out.startswith("{")
    assert main(["predict", S, "--json"]) == 0
    assert _warnings(capsys.readouterr().err) == []


def test_run_warns_and_proceeds(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "o"
    argv = ["run", S, *FAST_ARGS, "--set", "scan.transmit_power_W=50", *RUN1, "--out", str(out)]
    assert main([*argv, "--json"]) == 0
    cap = capsys.readouterr()
    (w,) = _warnings(cap.err)
    assert "scan.transmit_power_W" in w and "50 W" in w and "10 W" in w
    assert len(complete_looking_files(out)) == 1


def test_run_refuses_what_cannot_fit_in_memory(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(checks, "physical_memory_bytes", lambda: 1 << 30)
    out = tmp_path / "o"
    one_error(
        capsys,
        ["run", S, *FAST_ARGS, "--trials", "1", "--workers", "4", "--out", str(out)],
        "memory",
        "refusing",
        "--workers",
    )
    assert not out.exists()


def test_run_warns_of_memory(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(checks, "WARN_BYTES", 1 << 20)
    assert main(["run", S, *FAST_ARGS, *RUN1, "--out", str(tmp_path / "o")]) == 0
    (w,) = _warnings(capsys.readouterr().err)
    assert "estimated peak memory" in w and "a worker" in w


# ---------------------------------------------------- analyze, sweep, timeline ---


@pytest.fixture(scope="module")
def small_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("errors") / "run"
    run(fast_scenario(), trials=3, seed=2, out=out, shard_size=2)
    return out


def test_analyze_bad_paths(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, small_run: Path
) -> None:
    one_error(capsys, ["analyze", str(tmp_path / "none")], "no such run directory")
    f = tmp_path / "file"
    f.write_text("x")
    one_error(capsys, ["analyze", str(f)], str(f), "not a directory")
    empty = tmp_path / "empty"
    empty.mkdir()
    one_error(capsys, ["analyze", str(empty)], str(empty), "no shards")
    one_error(capsys, ["analyze", str(small_run), "--plots", str(f)], "--plots")
    one_error(capsys, ["analyze", str(small_run), "--html", str(tmp_path)], "--html")
    one_error(
        capsys, ["analyze", str(small_run), "--html", str(tmp_path / "no" / "r.html")], "--html"
    )


def test_timeline_bad_input(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, small_run: Path
) -> None:
    one_error(capsys, ["timeline", str(small_run), "--trial", "x"], "--trial")
    one_error(capsys, ["timeline", str(small_run), "--trial", "99"], "--trial 99", "0-2")
    one_error(capsys, ["timeline", str(small_run), "--trial", "-1"], "--trial -1")
    one_error(capsys, ["timeline", str(tmp_path / "none"), "--trial", "0"], "no such run")
    one_error(
        capsys,
        ["timeline", str(small_run), "--trial", "0", "--out", str(tmp_path / "no" / "t.png")],
        "cannot write",
    )


@pytest.mark.parametrize(
    ("extra", "needles"),
    [
        ([], ["--param"]),
        (["--param", "scan.fou_mrad"], ["--param/--values"]),
        (["--param", "scan.fou_mrad", "--values", ""], ["--values"]),
        (["--param", "scan.fou_mrad", "--values", "1:0:1"], ["--values 1:0:1"]),
        (["--param", "scan.fou_mrad", "--values", "a:b:c"], ["--values"]),
        (["--param", "scan.fou_mrad", "--values", "0.3,-1"], ["scan.fou_mrad", "> 0"]),
        (["--param", "scan.nokey", "--values", "1"], ["scan.nokey", "unknown key"]),
        (["--param", "scan.fou_mrad", "--values", "0.3", "--workers", "0"], ["--workers"]),
        (["--param", "scan.fou_mrad", "--values", "0.3", "--seed", "-2"], ["--seed"]),
        (["--param", "scan.fou_mrad", "--values", "0.3", "--trials", "0"], ["--trials"]),
    ],
)
def test_sweep_bad_grid(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, extra: list[str], needles: list[str]
) -> None:
    base = ["sweep", S, *FAST_ARGS, "--trials", "1", "--out", str(tmp_path / "sw")]
    if "--trials" in extra:
        base = ["sweep", S, *FAST_ARGS, "--out", str(tmp_path / "sw")]
    one_error(capsys, [*base, *extra], *needles)
    assert not (tmp_path / "sw").exists()


def test_sweep_out_is_a_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    f = tmp_path / "f"
    f.write_text("")
    argv = ["sweep", S, *FAST_ARGS, "--param", "scan.fou_mrad", "--values", "0.3", "--trials", "1"]
    one_error(capsys, [*argv, "--out", str(f)], f"--out {f}")
    one_error(capsys, [*argv, "--out", str(f / "x")], f"--out {f / 'x'}")


def test_sweep_into_a_run_directory_is_refused(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, small_run: Path
) -> None:
    out = tmp_path / "run"
    shutil.copytree(small_run, out)
    argv = ["sweep", S, *FAST_ARGS, "--param", "scan.fou_mrad", "--values", "0.3",
            "--trials", "1", "--workers", "1", "--quiet", "--out", str(out)]  # fmt: skip
    code = main(argv)
    capsys.readouterr()
    assert code == 2
    assert not (out / "_sweep.json").exists()


def test_sweep_with_a_bad_psd_file(tmp_path: Path) -> None:
    psd = tmp_path / "jitter.csv"
    psd.write_text(HEADER + "1,1e-12\n2,oops\n")
    proc = acqsim(
        "sweep", S, *FAST_ARGS, "--set", f"vibration.psd_file={psd}", "--param", "scan.fou_mrad",
        "--values", "0.3", "--trials", "1", "--workers", "1", "--out", str(tmp_path / "sw"),
    )  # fmt: skip
    assert_one_error_line(proc, str(psd), "row 3")
