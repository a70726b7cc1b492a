"""The benchmarks' plumbing: provenance headers, the report, the generated blocks.

Fast, times nothing: the report is rendered from small fake inputs, and the
READMEs are checked for the generated blocks that hold their figures (so a
figure typed by hand into the Speed section is caught).
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS = ROOT / "benchmarks"
if str(BENCHMARKS) not in sys.path:
    sys.path.append(str(BENCHMARKS))

import provenance  # noqa: E402 - benchmarks/, on the path above
import report  # noqa: E402 - benchmarks/, on the path above

#: A measured figure typed as text: a duration below a second, a ratio, a
#: share or a rate (``193 ns``, ``22.0 ms``, ``442×``, ``537x``, ``1.7 times``,
#: ``46 %``, ``3.5 M``).
TYPED_FIGURE = re.compile(
    r"\d+(?:\.\d+)?\s?(?:ns|µs|us|ms)\b"
    r"|\d+(?:\.\d+)?\s?×|\d+(?:\.\d+)?x\b"
    r"|\d+(?:\.\d+)?\s?times\b"
    r"|\d+(?:\.\d+)?\s?%"
    r"|\d+(?:\.\d+)?\s?M\b"
)

#: What benchmarks/README.md must not type outside its generated blocks: a
#: duration below a second or a ratio (its prose states the method's spreads,
#: ``±30 %``, and the targets, ``5 M steps/s``, with figures of their own).
TYPED_TIME_OR_RATIO = re.compile(
    r"\d+(?:\.\d+)?\s?(?:ns|µs|us|ms)\b|\d+(?:\.\d+)?\s?×|\d+(?:\.\d+)?x\b"
)

#: The method's constants that benchmarks/README.md states with a unit: the
#: controller period and the MuJoCo step.
METHOD_CONSTANTS = {"1 ms", "0.5 ms"}

#: Scripts outside make bench, each with its block in benchmarks/README.md.
RECORDED = ("batch", "lanes", "peers", "dask_montecarlo", "step_latency", "firmware")


def _estimate(directory: Path, group: str | None, function: str, median_ns: float) -> None:
    """A criterion bench's ``benchmark.json`` and ``new/estimates.json``."""
    full_id = function if group is None else f"{group}/{function}"
    new = directory / full_id / "new"
    new.mkdir(parents=True)
    meta = {"group_id": group or function, "function_id": function, "full_id": full_id}
    (new / "benchmark.json").write_text(json.dumps(meta), encoding="utf-8")

    def point(x: float) -> dict[str, Any]:
        return {
            "confidence_interval": {
                "confidence_level": 0.95,
                "lower_bound": 0.9 * x,
                "upper_bound": 1.1 * x,
            },
            "point_estimate": x,
            "standard_error": 0.01 * x,
        }

    estimates = {"mean": point(1.05 * median_ns), "median": point(median_ns)}
    (new / "estimates.json").write_text(json.dumps(estimates), encoding="utf-8")


def _timed(median: float) -> dict[str, Any]:
    return {"runs": [median, 1.2 * median, 0.9 * median], "median_s": median, "min_s": 0.9 * median}


def _fake_run(tmp_path: Path) -> tuple[Path, Path]:
    """Criterion estimates and the four scripts' JSON of a pretend make bench."""
    criterion = tmp_path / "criterion"
    _estimate(criterion, None, "controller_step_f64", 200.0)
    _estimate(criterion, None, "controller_step_f32", 100.0)
    _estimate(criterion, "paper_60s", "no_logging", 20e6)
    _estimate(criterion, "paper_60s", "full_logging", 25e6)
    _estimate(criterion, "paper_60s", "streamed_metrics", 30e6)
    bench = tmp_path / "bench"
    fake_prov = {
        "date": "2026-01-02T03:04:05Z",
        "command": "python benchmarks/x.py",
        "machine": provenance.machine(),
        "commit": {"hash": "0000000", "dirty": False},
    }
    paper = {
        "scenario": "paper",
        "duration_s": 60.0,
        "dt_s": 0.001,
        "n_steps": 60000,
        "rows": 60001,
        "columns": 63,
        "figures": {
            "simulate": {**_timed(0.040), "us_per_step": 0.040 / 60000 * 1e6},
            "core_simulate": {**_timed(0.032), "us_per_step": 0.032 / 60000 * 1e6},
            "numpy_oracle": {**_timed(20.0), "us_per_step": 20.0 / 60000 * 1e6},
        },
        "python_overhead_s": 0.008,
        "python_overhead_min_s": 0.007,
        "speedup_simulate": 500.0,
        "speedup_core": 625.0,
        "max_abs_diff_core_vs_oracle": 4.4e-12,
        "environment": {"python": "3.11.7"},
    }
    montecarlo = {
        "scenario": "paper",
        "variations": ["plant.m=30%"],
        "study": {
            "samples": 16,
            "workers": {
                "1": {"wall_s": 1.6, "per_run_s": 0.1, "held": 16},
                "2": {"wall_s": 0.8, "per_run_s": 0.05, "held": 16},
            },
            "speedup": 2.0,
            "cpus": 2,
        },
        "paths": {
            "samples": 16,
            "repeat": 1,
            "envelope_points": 600,
            "logged": {**_timed(0.150), "mean_s": 0.155},
            "streamed": {**_timed(0.075), "mean_s": 0.08},
            "speedup_median": 2.0,
            "speedup_min": 2.0,
            "max_rel_diff": 4e-16,
        },
    }
    fig = {"real_time_factor": 15.0}
    mujoco = {
        "scenario": "paper",
        "simulated_s": 60.0,
        "controller_dt_s": 0.001,
        "mujoco_timestep_s": 0.0005,
        "rollers": "8 ellipsoid per wheel",
        "figures": {
            "closed_loop": {**_timed(4.0), **fig},
            "mujoco_alone": {**_timed(2.0), "real_time_factor": 30.0},
            "ideal_plant": {**_timed(0.030), "real_time_factor": 2000.0},
        },
    }
    single = {
        "scenario": "paper",
        "duration_s": 60.0,
        "n_steps": 60000,
        "rows": 60001,
        "columns": 66,
        "figures": {
            name: {**_timed(median), "us_per_step": median / 60000 * 1e6}
            for name, median in (
                ("simulate", 0.040),
                ("core_simulate", 0.032),
                ("numba", 0.050),
                ("c", 0.060),
            )
        },
        "ratios": {
            "numba": {"simulate": 1.25, "core_simulate": 1.56},
            "c": {"simulate": 1.5, "core_simulate": 1.9},
        },
        "targets": {"numba": 1.5, "c": 1.2},
        "numba_compile_s": 3.0,
        "agreement": {
            "duration_s": 2.0,
            "numba": {"pose": 1e-16, "tau": 1e-12, "log": 1e-12},
            "c": {"pose": 1e-16, "tau": 1e-12, "log": 1e-12},
        },
        "compiler": "cc 12",
    }
    scripts = {
        "paper": paper,
        "single_run": single,
        "montecarlo": montecarlo,
        "mujoco_speed": mujoco,
    }
    for name, data in scripts.items():
        provenance.write_json(name, {**data, "provenance": fake_prov}, bench / f"{name}.json")
    return bench, criterion


def _readme(tmp_path: Path) -> Path:
    path = tmp_path / "README.md"
    path.write_text(
        "# x\n\n## Speed\n\nprose before\n\n"
        f"{provenance.begin_marker('speed', 'test')}\n\nold table\n\n"
        f"{provenance.end_marker('speed')}\n\nprose after\n",
        encoding="utf-8",
    )
    return path


def test_report_renders_header_and_tables_from_fake_inputs(tmp_path: Path) -> None:
    bench, criterion = _fake_run(tmp_path)
    out, readme = tmp_path / "results.md", _readme(tmp_path)
    args = ["--bench-dir", str(bench), "--criterion-dir", str(criterion)]
    status = report.main([*args, "--out", str(out), "--readme", str(readme)])
    assert status == 0
    text = out.read_text(encoding="utf-8")
    assert "*Generated by `make bench`; do not edit.*" in text
    assert re.search(r"^- date: \d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ$", text, re.M)
    assert f"- machine: {provenance.cpu_model()}, " in text
    assert re.search(r"^- toolchain: Python \d+\.\d+", text, re.M)
    assert f"- commit: {provenance.describe_commit(provenance.commit())}\n" in text
    # medians (criterion's in ns, converted) and targets
    assert "| one controller step, f64 | 200 ns | ≤ 150 ns: not met |" in text
    assert "| one controller step, f32 | 100 ns | ≤ 150 ns: met |" in text
    assert (
        "| 60 s paper scenario in the core, full logging | 25.0 ms | ≤ 12.0 ms: not met |" in text
    )
    assert '| `omnictrl.simulate("paper")`, full logging | 40.0 ms |' in text
    assert "| Monte Carlo per run, 2 worker threads (wall time / runs) | 50.0 ms |" in text
    # ratios of the same run
    assert "| step f64 / step f32 | 2.00× |" in text
    assert "| numpy loop / `omnictrl.simulate` (`paper.py`) | 500× | ≥ 400×: met |" in text
    assert "| 60 s in the core: full logging / no logging | 1.25× |" in text
    assert "| MuJoCo closed loop / MuJoCo alone | 2.00× |" in text
    assert "| Numba peer / `omnictrl.simulate`, full logging | 1.25× | ≥ 1.50×: not met |" in text
    assert "| C peer / `omnictrl.simulate`, full logging | 1.50× | ≥ 1.20×: met |" in text
    # the inputs measured at another commit are named
    assert "Measured at another commit" in text and "2026-01-02T03:04:05Z" in text
    # the README's block is rewritten, the prose around it kept
    new = readme.read_text(encoding="utf-8")
    assert "old table" not in new
    assert new.startswith("# x\n\n## Speed\n\nprose before\n\n") and new.endswith("prose after\n")
    body = provenance.block_body(new, "speed")
    assert "*Generated by `make bench`; do not edit.*" in body
    assert "| step f64 / step f32 | 2.00× |" in body
    assert "(benchmarks/results.md)" in body


def test_report_fails_when_an_input_is_missing(tmp_path: Path) -> None:
    bench, criterion = _fake_run(tmp_path)
    (bench / "montecarlo.json").unlink()
    out, readme = tmp_path / "results.md", _readme(tmp_path)
    args = ["--bench-dir", str(bench), "--criterion-dir", str(criterion)]
    args += ["--out", str(out), "--readme", str(readme)]
    assert report.main(args) == 1
    assert not out.exists()
    assert report.main([*args, "--allow-missing"]) == 0
    assert "| one study run, logged (log + numpy metrics) | not measured |" in out.read_text(
        encoding="utf-8"
    )


def test_criterion_estimates_are_read_from_json(tmp_path: Path) -> None:
    _estimate(tmp_path, "paper_60s", "no_logging", 21.5e6)
    (estimate,) = report.read_criterion(tmp_path).values()
    assert estimate.name == "paper_60s/no_logging"
    assert estimate.median_ns == 21.5e6
    assert (estimate.low_ns, estimate.high_ns) == pytest.approx((0.9 * 21.5e6, 1.1 * 21.5e6))


@pytest.mark.parametrize(
    ("seconds", "text"),
    [
        (193e-9, "193 ns"),
        (1.5e-5, "15.0 µs"),
        (0.022, "22.0 ms"),
        (3.64, "3.64 s"),
        (None, "not measured"),
    ],
)
def test_format_seconds(seconds: float | None, text: str) -> None:
    assert report.format_seconds(seconds) == text


def test_replace_block_needs_exactly_one_pair_of_markers(tmp_path: Path) -> None:
    path = _readme(tmp_path)
    assert provenance.replace_block(path, "speed", "new", source="test")
    assert provenance.block_body(path.read_text(encoding="utf-8"), "speed").strip() == "new"
    assert not provenance.replace_block(path, "speed", "new", source="test")
    with pytest.raises(ValueError, match="opening markers"):
        provenance.replace_block(path, "other", "x", source="test")
    doubled = path.read_text(encoding="utf-8") * 2
    path.write_text(doubled, encoding="utf-8")
    with pytest.raises(ValueError):
        provenance.replace_block(path, "speed", "x", source="test")
    assert path.read_text(encoding="utf-8") == doubled


def test_record_block_heads_the_output_with_its_provenance(tmp_path: Path) -> None:
    path = tmp_path / "README.md"
    path.write_text(
        f"a\n{provenance.begin_marker('lanes', 'x')}\n{provenance.end_marker('lanes')}\nb\n",
        encoding="utf-8",
    )
    prov = provenance.provenance(["python", "benchmarks/lanes.py", "--samples", "8"])
    with provenance.Tee() as out:
        print("on lanes   8   0.50")
    assert out.getvalue() == "on lanes   8   0.50\n"
    provenance.record_block(path, "lanes", out.getvalue(), prov, source="benchmarks/lanes.py")
    body = provenance.block_body(path.read_text(encoding="utf-8"), "lanes")
    assert "*Generated by `benchmarks/lanes.py`; do not edit.*" in body
    assert f"- date: {prov['date']}" in body
    assert "- command: `python benchmarks/lanes.py --samples 8`" in body
    assert "```text\non lanes   8   0.50\n```" in body


def test_record_block_keeps_markdown_output_as_it_is(tmp_path: Path) -> None:
    path = tmp_path / "README.md"
    path.write_text(
        f"{provenance.begin_marker('firmware', 'x')}\n{provenance.end_marker('firmware')}\n",
        encoding="utf-8",
    )
    prov = provenance.provenance(["python", "benchmarks/firmware.py"])
    table = "| section | bytes |\n|---|---|\n| `.text` | 42 |"
    output = f"agree bit for bit\ntoolchain: x\n{table}"
    provenance.record_block(path, "firmware", output, prov, source="f", markdown=True)
    body = provenance.block_body(path.read_text(encoding="utf-8"), "firmware")
    shown = f"agree bit for bit\n\ntoolchain: x\n\n{table}"  # one paragraph a line
    assert body.rstrip().endswith(f"- command: `python benchmarks/firmware.py`\n\n{shown}")
    assert "```" not in body


def test_cpu_model_from_cpuinfo(tmp_path: Path) -> None:
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text("processor\t: 0\nmodel name\t: Example CPU @ 2.00GHz\n", encoding="utf-8")
    assert provenance.cpu_model(cpuinfo) == "Example CPU @ 2.00GHz"


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_commit_is_dirty_with_changes_outside_the_generated_files(tmp_path: Path) -> None:
    def git(*args: str) -> None:
        subprocess.run(
            ["git", "-c", "user.name=t", "-c", "user.email=t@example.com", *args],
            cwd=tmp_path,
            check=True,
            capture_output=True,
        )

    git("init", "-q")
    (tmp_path / "benchmarks").mkdir()
    for name in ("README.md", "benchmarks/README.md", "code.py"):
        (tmp_path / name).write_text("x\n", encoding="utf-8")
    git("add", "-A")
    git("commit", "-q", "-m", "x")
    info = provenance.commit(tmp_path)
    assert re.fullmatch(r"[0-9a-f]{4,}", info["hash"]) and not info["dirty"]
    (tmp_path / "README.md").write_text("figures\n", encoding="utf-8")
    (tmp_path / "benchmarks" / "README.md").write_text("figures\n", encoding="utf-8")
    assert not provenance.commit(tmp_path / "benchmarks")["dirty"]
    (tmp_path / "code.py").write_text("changed\n", encoding="utf-8")
    info = provenance.commit(tmp_path / "benchmarks")
    assert info["dirty"]
    assert provenance.describe_commit(info) == f"{info['hash']} + uncommitted changes"


def _section(text: str, heading: str) -> str:
    """From the line that starts with ``heading`` to the next ``## `` heading."""
    start = text.index(f"\n{heading}")
    end = text.find("\n## ", start + 1)
    return text[start : len(text) if end < 0 else end]


def _outside_blocks(text: str) -> str:
    """``text`` without its generated blocks."""
    return re.sub(
        r"<!-- BEGIN GENERATED ([a-z0-9_-]+)[ :].*?<!-- END GENERATED \1 -->", "", text, flags=re.S
    )


def test_readme_speed_section_takes_its_figures_from_the_generated_block() -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    speed = _section(text, "## Speed")
    body = provenance.block_body(speed, "speed")
    assert "Generated by `make bench`" in body and "- commit: " in body, "make bench fills it"
    assert "benchmarks/results.md" in speed
    prose = _outside_blocks(speed)
    typed = [m.group() for m in TYPED_FIGURE.finditer(prose)]
    assert typed == [], f"figures typed into README.md's Speed section: {typed}"


def test_benchmarks_readme_figures_are_generated() -> None:
    text = (BENCHMARKS / "README.md").read_text(encoding="utf-8")
    for name in RECORDED:
        provenance.block_body(text, name)  # present once, closed
        assert (BENCHMARKS / f"{name}.py").is_file()
    for script in ("paper", "montecarlo", "mujoco_speed"):
        section = _section(text, f"## `benchmarks/{script}.py`")[:4000]
        assert "(results.md)" in section, f"{script}: link to its generated figures"
    prose = _outside_blocks(text)
    outside_code = re.sub(r"```.*?```", "", prose, flags=re.S)
    assert "```text" not in prose, "example output outside a generated block"
    typed = {m.group() for m in TYPED_TIME_OR_RATIO.finditer(outside_code)} - METHOD_CONSTANTS
    assert typed == set(), f"figures typed into benchmarks/README.md: {sorted(typed)}"


def test_make_bench_ends_with_the_report() -> None:
    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    recipe = makefile.split("\nbench:", 1)[1].split("\n\n", 1)[0]
    lines = [line.strip() for line in recipe.splitlines()[1:]]
    assert lines[-1].startswith("$(PY) benchmarks/report.py"), lines
    for script in ("paper", "single_run", "montecarlo", "mujoco_speed"):
        assert f"$(PY) benchmarks/{script}.py" in lines
