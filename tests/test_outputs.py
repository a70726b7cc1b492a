"""Output folders: never over a user's files, whole or not at all, one-line errors."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from omnictrl.cli import main
from omnictrl.output import files
from omnictrl.output.files import MARKER, OutputError, check_destination, write_output

SHORT = ["--set", "sim.duration=0.2"]


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def tree(folder: Path) -> dict[str, bytes]:
    return {
        p.relative_to(folder).as_posix(): p.read_bytes() for p in folder.rglob("*") if p.is_file()
    }


# --------------------------------------------------------------------------
# --force
# --------------------------------------------------------------------------


def test_force_replaces_a_folder_omnictrl_wrote(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert run_cli(capsys, "run", "paper", *SHORT, "--out", str(out))[0] == 0
    marker = json.loads((out / MARKER).read_text())
    assert "report.html" in marker["files"] and marker["written_by"] == "omnictrl run"
    code, _, err = run_cli(capsys, "run", "paper", *SHORT, "--out", str(out))
    assert code == 1 and "not empty" in err  # no --force: refused
    code, _, _ = run_cli(
        capsys, "run", "paper", *SHORT, "--set", "plant.m=9.5", "--out", str(out), "--force"
    )
    assert code == 0
    assert "m = 9.5" in (out / "scenario.toml").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no temporary folder left


def test_force_never_replaces_a_folder_with_foreign_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert run_cli(capsys, "run", "paper", *SHORT, "--out", str(out))[0] == 0
    (out / "notes.txt").write_text("mine")
    before = tree(out)
    code, _, err = run_cli(capsys, "run", "paper", *SHORT, "--out", str(out), "--force")
    assert code == 1
    assert err.count("\n") == 1 and "notes.txt" in err and "--out" in err
    assert tree(out) == before


def test_force_never_replaces_a_folder_without_marker(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("years of work")
    code, _, err = run_cli(capsys, "run", "paper", *SHORT, "--out", str(out), "--force")
    assert code == 1 and "not written by omnictrl" in err
    assert (out / "thesis.tex").read_text() == "years of work"


def test_force_never_replaces_the_current_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = tmp_path / "my.toml"
    scenario.write_text('name = "mine"\n[sim]\nduration = 0.2\n')
    monkeypatch.chdir(tmp_path)
    for out in (".", str(tmp_path), "..", "./"):
        code, _, err = run_cli(capsys, "run", "my.toml", "--out", out, "--force")
        assert code == 1 and "current folder" in err, out
    assert scenario.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["my.toml"]


def test_force_never_replaces_a_home_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    home = tmp_path / "home"
    home.mkdir()
    (home / MARKER).write_text(json.dumps({"files": []}))  # even with a marker
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.chdir(tmp_path)
    code, _, err = run_cli(capsys, "run", "paper", *SHORT, "--out", str(home), "--force")
    assert code == 1 and "home folder" in err
    assert (home / MARKER).exists()


def test_force_never_replaces_a_folder_holding_the_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert run_cli(capsys, "run", "paper", *SHORT, "--out", str(out))[0] == 0
    scenario = out / "scenario.toml"  # a file omnictrl wrote, now the input
    code, _, err = run_cli(capsys, "run", str(scenario), "--out", str(out), "--force")
    assert code == 1 and "input" in err
    assert scenario.exists()


def test_empty_out_is_a_usage_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["run", "paper", *SHORT, "--out", ""]) == 2
    assert list(tmp_path.iterdir()) == []


def test_run_without_out_writes_a_folder_named_after_the_scenario(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    assert run_cli(capsys, "run", "paper", *SHORT)[0] == 0
    assert (tmp_path / "out" / "paper" / "report.html").exists()
    code, _, err = run_cli(capsys, "run", "paper", *SHORT)
    assert code == 1 and "not empty" in err


def test_log_choice_thins_or_drops_the_trajectory(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    full, tenth, none = tmp_path / "full", tmp_path / "tenth", tmp_path / "none"
    assert run_cli(capsys, "run", "paper", *SHORT, "--out", str(full))[0] == 0
    assert run_cli(capsys, "run", "paper", *SHORT, "--out", str(tenth), "--log", "10")[0] == 0
    assert run_cli(capsys, "run", "paper", *SHORT, "--out", str(none), "--log", "none")[0] == 0
    rows = len((full / "trajectory.csv").read_text().splitlines()) - 1
    assert rows == 201
    assert len((tenth / "trajectory.csv").read_text().splitlines()) - 1 == 21
    assert not (none / "trajectory.csv").exists() and (none / "report.html").exists()
    assert (
        run_cli(capsys, "run", "paper", *SHORT, "--out", str(tmp_path / "x"), "--log", "0")[0] == 2
    )


# --------------------------------------------------------------------------
# operating-system errors and interrupts
# --------------------------------------------------------------------------


def test_an_os_error_is_one_line_naming_out(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    code, _, err = run_cli(capsys, "run", "paper", *SHORT, "--out", str(blocker / "run"))
    assert code == 1
    assert err.startswith("omnictrl: error: --out ") and err.count("\n") == 1
    assert ".tmp" not in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def _read_only_folder(tmp_path: Path) -> Path:
    """A folder nobody may create anything in: mode 555 binds users, sysfs binds root."""
    if os.geteuid() != 0:
        parent = tmp_path / "ro"
        parent.mkdir()
        parent.chmod(0o555)
        return parent
    parent = Path("/sys/kernel")
    try:
        (parent / "omnictrl-probe").mkdir()
    except OSError:
        return parent
    (parent / "omnictrl-probe").rmdir()
    pytest.skip("no read-only folder on this machine")


def test_read_only_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    parent = _read_only_folder(tmp_path)
    before = sorted(p.name for p in parent.iterdir())
    try:
        code, _, err = run_cli(capsys, "run", "paper", *SHORT, "--out", str(parent / "run"))
    finally:
        if parent.is_relative_to(tmp_path):
            parent.chmod(0o755)
    assert code == 1, err
    assert err.startswith(f"omnictrl: error: --out {parent / 'run'}: ") and err.count("\n") == 1
    assert ("Permission denied" in err) or ("Operation not permitted" in err)
    assert sorted(p.name for p in parent.iterdir()) == before


def test_a_refused_rename_leaves_the_old_folder_and_nothing_else(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A read-only file system refuses the final rename: the old folder stays, whole."""
    out = tmp_path / "run"
    write_output(out, lambda d: (d / "a.txt").write_text("old"))
    real = os.replace

    def refuse(src: object, dst: object) -> None:
        if str(src).endswith(".tmp"):
            raise OSError(30, "Read-only file system")
        real(src, dst)  # type: ignore[arg-type]

    monkeypatch.setattr(files.os, "replace", refuse)
    with pytest.raises(OutputError, match="Read-only file system") as info:
        write_output(out, lambda d: (d / "a.txt").write_text("new"), force=True)
    assert ".tmp" not in str(info.value) and ".old" not in str(info.value)
    assert (out / "a.txt").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_an_interrupt_while_writing_leaves_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from omnictrl.output import report

    def interrupted(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(report, "write_run", interrupted)
    code, _, err = run_cli(capsys, "run", "paper", *SHORT, "--out", str(tmp_path / "run"))
    assert code == 130
    assert err == "omnictrl: interrupted; nothing written\n"
    assert list(tmp_path.iterdir()) == []


def test_sigint_in_a_long_study(tmp_path: Path) -> None:
    """Ctrl-C during a Monte Carlo study: one line, status 130, nothing left behind."""
    out = tmp_path / "study"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "omnictrl.cli",
            "montecarlo",
            "paper",
            "--samples",
            "2000",
            "--vary",
            "plant.m=10%",
            "--workers",
            "2",
            "--out",
            str(out),
        ],
        cwd=tmp_path,
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120.0
    while time.monotonic() < deadline and proc.poll() is None:
        if len(os.listdir(f"/proc/{proc.pid}/task")) >= 3:  # main + the two workers
            break
        time.sleep(0.05)
    time.sleep(0.5)  # well into the runs
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert stderr.strip().splitlines()[-1] == "omnictrl: interrupted; nothing written"
    assert "Traceback" not in stderr
    assert list(tmp_path.iterdir()) == []


def test_check_destination_rules(tmp_path: Path) -> None:
    check_destination(tmp_path / "new", force=False)
    (tmp_path / "empty").mkdir()
    check_destination(tmp_path / "empty", force=False)
    (tmp_path / "f").write_text("")
    with pytest.raises(OutputError, match="not a folder"):
        check_destination(tmp_path / "f", force=True)
    with pytest.raises(OutputError, match="root"):
        check_destination(Path("/"), force=True)
