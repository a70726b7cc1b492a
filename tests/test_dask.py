"""Executors: studies on a real Dask cluster (scheduler and workers as processes) and threads.

The module starts a Dask scheduler and two workers of one thread each as
separate processes on 127.0.0.1 and runs Monte Carlo studies, sweeps and
comparisons on them and on threads of this process: the tables must be
equal bit for bit.
"""

from __future__ import annotations

import contextlib
import json
import math
import operator
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

dask = pytest.importorskip("dask")
distributed = pytest.importorskip("distributed")

from omnictrl.cli import main  # noqa: E402
from omnictrl.errors import ConfigError  # noqa: E402
from omnictrl.experiments.compare import compare  # noqa: E402
from omnictrl.experiments.executors import (  # noqa: E402
    DaskExecutor,
    ThreadExecutor,
    open_executor,
)
from omnictrl.experiments.montecarlo import monte_carlo, parse_variation  # noqa: E402
from omnictrl.experiments.sweep import parse_grid_axis, sweep  # noqa: E402

#: How long the cluster may take to come up, s (a loaded machine is slow to spawn).
STARTUP_S = 120.0
N_WORKERS = 2
VARIATIONS = ["plant.m=30%", "plant.Iv=30%", "initial.q=0.05"]
SHORT = ["sim.duration=2"]
CHUNK_PREFIX = "omnictrl-chunk-"


def _stop(procs: list[subprocess.Popen[bytes]]) -> None:
    for proc in reversed(procs):
        if proc.poll() is None:
            proc.terminate()
    for proc in procs:
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=30)


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """The address of a running scheduler with two one-thread workers (processes)."""
    folder = tmp_path_factory.mktemp("dask")
    scheduler_file = folder / "scheduler.json"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    procs: list[subprocess.Popen[bytes]] = []
    logs = []

    def start(name: str, argv: list[str]) -> None:
        log = (folder / f"{name}.log").open("wb")
        logs.append(log)
        procs.append(
            subprocess.Popen(
                [sys.executable, "-m", *argv], cwd=folder, env=env, stdout=log, stderr=log
            )
        )

    try:
        start(
            "scheduler",
            [
                "distributed.cli.dask_scheduler",
                "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                "--dashboard-address", "127.0.0.1:0",  # the health routes: any free port
                "--scheduler-file", str(scheduler_file),
            ],
        )  # fmt: skip
        deadline = time.monotonic() + STARTUP_S
        address = None
        while address is None:
            if procs[0].poll() is not None:
                pytest.fail(f"the scheduler exited: {(folder / 'scheduler.log').read_text()}")
            if time.monotonic() > deadline:
                pytest.fail("the scheduler did not start")
            try:
                address = json.loads(scheduler_file.read_text())["address"]
            except (OSError, ValueError, KeyError):
                time.sleep(0.1)
        for i in range(N_WORKERS):
            start(
                f"worker{i}",
                [
                    "distributed.cli.dask_worker", address,
                    "--nthreads", "1", "--nworkers", "1", "--no-dashboard",
                    "--host", "127.0.0.1", "--name", f"worker{i}",
                ],
            )  # fmt: skip
        with distributed.Client(address, timeout=STARTUP_S, set_as_default=False) as client:
            client.wait_for_workers(N_WORKERS, timeout=STARTUP_S)
        yield address
    finally:
        _stop(procs)
        for log in logs:
            log.close()


@pytest.fixture
def executor(scheduler: str) -> Iterator[DaskExecutor]:
    with DaskExecutor.connect(scheduler, timeout_s=30) as ex:
        yield ex


def _variations() -> list:
    return [parse_variation(v) for v in VARIATIONS]


# ----------------------------------------------------------------------------
# the same results on either executor
# ----------------------------------------------------------------------------


def test_monte_carlo_on_the_cluster_equals_threads(executor: DaskExecutor) -> None:
    kwargs = {"samples": 12, "variations": _variations(), "seed": 3, "overrides": SHORT}
    threads = monte_carlo("paper", executor=ThreadExecutor(2), **kwargs)
    calls: list[tuple[int, int]] = []
    cluster = monte_carlo(
        "paper", executor=executor, progress=lambda d, n: calls.append((d, n)), **kwargs
    )
    pd.testing.assert_frame_equal(
        cluster.results.table(timing=False), threads.results.table(timing=False)
    )
    pd.testing.assert_frame_equal(cluster.samples(), threads.samples())
    np.testing.assert_array_equal(cluster.envelope(), threads.envelope())
    assert cluster.counts() == threads.counts()
    # progress counts items, by chunk: 12 items in chunks of 2 (4 chunks per worker thread)
    assert executor.chunk_size_for(12) == 2
    assert len(calls) == 6
    assert [d for d, _ in calls] == sorted(d for d, _ in calls)
    assert calls[-1] == (12, 12) and {n for _, n in calls} == {12}


def test_sweep_on_the_cluster_equals_threads(executor: DaskExecutor) -> None:
    grid = [
        parse_grid_axis("controller.k1=[0.25, 1.0, 0]"),
        parse_grid_axis("plant.m=[8, 9.5]"),
    ]
    threads = sweep("paper", grid=grid, overrides=SHORT, executor=ThreadExecutor(2))
    cluster = sweep("paper", grid=grid, overrides=SHORT, executor=executor)
    pd.testing.assert_frame_equal(cluster.table(), threads.table())
    pd.testing.assert_frame_equal(
        cluster.results.table(timing=False), threads.results.table(timing=False)
    )
    assert list(cluster.table()["status"]).count("invalid") == 2  # k1 = 0 is refused


def test_compare_on_the_cluster_equals_threads(executor: DaskExecutor) -> None:
    controllers = "blf-dsc,eq21,sliding-mode"
    threads = compare("paper", controllers=controllers, overrides=SHORT)
    cluster = compare("paper", controllers=controllers, overrides=SHORT, executor=executor)
    pd.testing.assert_frame_equal(
        cluster.results.table(timing=False), threads.results.table(timing=False)
    )
    for run in threads.runs:  # the trajectories come back whole
        other = cluster[run.name].result
        assert run.result is not None and other is not None
        np.testing.assert_array_equal(other.data, run.result.data)


# ----------------------------------------------------------------------------
# chunks, order, errors, Ctrl-C
# ----------------------------------------------------------------------------


def _chunk_tasks(stream: list[dict]) -> list[str]:
    return [str(t["key"]) for t in stream if str(t["key"]).startswith(CHUNK_PREFIX)]


def test_items_go_in_chunks_and_come_back_in_order(executor: DaskExecutor) -> None:
    items = list(range(-10, 0))
    chunked = DaskExecutor(executor.client, chunk_size=3)
    calls: list[int] = []
    with distributed.get_task_stream(client=executor.client) as stream:
        got = chunked.map(operator.neg, items, progress=lambda d, n: calls.append(d))
    assert got == [-i for i in items]
    assert len(_chunk_tasks(stream.data)) == 4  # 3 + 3 + 3 + 1 items, not 10 tasks
    assert len(calls) == 4 and calls[-1] == 10
    # the default: about four chunks per worker thread
    with distributed.get_task_stream(client=executor.client) as stream:
        assert executor.map(operator.neg, list(range(40))) == [-i for i in range(40)]
    assert executor.chunk_size_for(40) == 5
    assert len(_chunk_tasks(stream.data)) == 8
    assert executor.map(operator.neg, []) == []
    assert executor.chunk_size_for(1) == 1


def test_an_error_on_a_worker_is_raised_here(executor: DaskExecutor) -> None:
    with pytest.raises(ValueError, match="math domain error"):
        DaskExecutor(executor.client, chunk_size=1).map(math.sqrt, [1.0, -1.0, 4.0])


def _chunk_tasks_on(client: distributed.Client) -> int:
    return client.run_on_scheduler(
        lambda dask_scheduler: sum(str(k).startswith(CHUNK_PREFIX) for k in dask_scheduler.tasks)
    )


def test_ctrl_c_cancels_the_outstanding_tasks(executor: DaskExecutor) -> None:
    def interrupt(done: int, total: int) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        monte_carlo(
            "paper",
            samples=16,
            variations=_variations(),
            overrides=SHORT,
            executor=DaskExecutor(executor.client, chunk_size=1),
            progress=interrupt,
        )
    deadline = time.monotonic() + 30.0
    while _chunk_tasks_on(executor.client) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _chunk_tasks_on(executor.client) == 0
    # the cluster still works afterwards
    assert executor.map(operator.neg, [1, 2]) == [-1, -2]


def test_threads_take_chunks_too() -> None:
    calls: list[int] = []
    got = ThreadExecutor(2, chunk_size=4).map(
        operator.neg, list(range(10)), progress=lambda d, n: calls.append(d)
    )
    assert got == [-i for i in range(10)]
    assert sorted(calls) == calls and len(calls) == 3 and calls[-1] == 10


# ----------------------------------------------------------------------------
# constructors and their errors
# ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("address", "needle"),
    [
        ("tcp://127.0.0.1:1", "cannot connect within 1 s"),
        ("127.0.0.1:8786", "not a scheduler address"),
        ("tcp://127.0.0.1", "not a scheduler address"),
        ("tcp://127.0.0.1:70000", "port 70000 outside 1..65535"),
    ],
)
def test_a_bad_scheduler_is_a_config_error(address: str, needle: str) -> None:
    with pytest.raises(ConfigError) as err:
        DaskExecutor.connect(address, timeout_s=1)
    assert err.value.field == "scheduler"
    assert err.value.message.startswith(f"scheduler {address}: ")
    assert needle in err.value.message


@pytest.mark.parametrize("timeout", [0, -1.0, math.nan])
def test_connect_timeout_is_checked(timeout: float) -> None:
    with pytest.raises(ConfigError, match=r"^timeout_s = ") as err:
        DaskExecutor.connect("tcp://127.0.0.1:8786", timeout_s=timeout)
    assert err.value.field == "timeout_s"


@pytest.mark.parametrize("n", [0, 257, -1])
def test_local_worker_count_is_checked(n: int) -> None:
    with pytest.raises(ConfigError, match=r"^dask_workers = ") as err:
        DaskExecutor.local(n)
    assert err.value.field == "dask_workers"


def test_chunk_size_is_checked(executor: DaskExecutor) -> None:
    for make in (
        lambda: DaskExecutor(executor.client, chunk_size=0),
        lambda: ThreadExecutor(chunk_size=0),
        lambda: DaskExecutor.local(1, chunk_size=-2),
    ):
        with pytest.raises(ConfigError, match=r"^chunk_size = ") as err:
            make()
        assert err.value.field == "chunk_size"


def test_open_executor_chooses(scheduler: str) -> None:
    with open_executor(workers=3, chunk_size=2) as ex:
        assert ex == ThreadExecutor(3, chunk_size=2)
    with open_executor(scheduler=scheduler, chunk_size=5) as ex:
        assert isinstance(ex, DaskExecutor) and ex.chunk_size == 5
        assert ex.threads() == N_WORKERS
    assert ex.client.status == "closed"
    with (
        pytest.raises(ConfigError, match=r"^scheduler \S+ and dask_workers = 2: ") as err,
        open_executor(scheduler=scheduler, dask_workers=2),
    ):
        pass
    assert err.value.field == "scheduler"


def test_local_cluster_starts_and_closes() -> None:
    with DaskExecutor.local(1) as ex:
        assert ex.threads() == 1
        cluster = ex._cluster
        assert ex.map(operator.neg, [1, 2, 3]) == [-1, -2, -3]
        # its workers run without the nanny's malloc trim threshold (see DaskExecutor.local)
        trim = ex.client.run(lambda: os.environ.get("MALLOC_TRIM_THRESHOLD_"))
        assert list(trim.values()) == [None]
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
    # the setting is back for everyone else
    assert dask.config.get("distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_")
    assert ex.client.status == "closed" and cluster.status.name == "closed"


def test_without_dask_the_message_says_what_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # `import distributed` fails
    with pytest.raises(ImportError, match=r"pip install 'omnictrl\[studies\]'"):
        DaskExecutor.local(1)
    code = main(["montecarlo", "paper", "--dask-workers", "1", "--out", "unused"])
    assert code == 1


def test_importing_omnictrl_does_not_import_dask() -> None:
    code = (
        "import sys, omnictrl, omnictrl.cli, omnictrl.experiments.executors\n"
        "assert 'dask' not in sys.modules and 'distributed' not in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


# ----------------------------------------------------------------------------
# the command line
# ----------------------------------------------------------------------------


def _montecarlo_cli(out: Path, *extra: str) -> int:
    return main(
        [
            "montecarlo", "paper", "--samples", "6", "--seed", "5",
            "--vary", "plant.m=30%", "--vary", "initial.q=0.05",
            "--set", "sim.duration=1", "--out", str(out), *extra,
        ]
    )  # fmt: skip


def test_cli_montecarlo_on_a_scheduler(
    scheduler: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert _montecarlo_cli(tmp_path / "threads", "--workers", "2") == 0
    assert _montecarlo_cli(tmp_path / "dask", "--scheduler", scheduler, "--chunk-size", "2") == 0
    assert "6 samples of paper" in capsys.readouterr().out
    pd.testing.assert_frame_equal(
        pd.read_csv(tmp_path / "dask" / "samples.csv"),
        pd.read_csv(tmp_path / "threads" / "samples.csv"),
    )
    code = main(
        [
            "sweep", "paper", "--grid", "controller.k1=[0.5, 1]", "--set", "sim.duration=1",
            "--scheduler", scheduler, "--out", str(tmp_path / "sweep"),
        ]
    )  # fmt: skip
    assert code == 0 and (tmp_path / "sweep" / "sweep.csv").is_file()


def test_cli_with_local_dask_workers(tmp_path: Path) -> None:
    assert _montecarlo_cli(tmp_path / "threads") == 0
    assert _montecarlo_cli(tmp_path / "local", "--dask-workers", "1") == 0
    pd.testing.assert_frame_equal(
        pd.read_csv(tmp_path / "local" / "samples.csv"),
        pd.read_csv(tmp_path / "threads" / "samples.csv"),
    )


def test_cli_unreachable_scheduler_exits_2_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "mc"
    assert _montecarlo_cli(out, "--scheduler", "tcp://127.0.0.1:1") == 2
    err = capsys.readouterr().err
    assert err.startswith("omnictrl: error: --scheduler tcp://127.0.0.1:1: cannot connect")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--scheduler", "localhost"], "--scheduler localhost: not a scheduler address"),
        (["--dask-workers", "0"], "--dask-workers = 0: allowed range: 1..256"),
        (["--chunk-size", "0"], "--chunk-size = 0: allowed range: >= 1"),
        (["--workers", "0"], "--workers = 0: allowed range: >= 1"),
        (["--workers", "2", "--dask-workers", "1"], "--workers 2 and --dask-workers: "),
        (
            ["--scheduler", "tcp://127.0.0.1:1", "--dask-workers", "1"],
            "--scheduler tcp://127.0.0.1:1 and --dask-workers 1: ",
        ),
    ],
)
def test_cli_bad_executor_options_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], needle: str
) -> None:
    for command in (
        ["montecarlo", "paper", "--vary", "plant.m=1%"],
        ["sweep", "paper", "--grid", "plant.m=[9]"],
        ["compare", "paper", "--controllers", "blf-dsc"],
    ):
        code = main([*command, "--set", "sim.duration=1", "--out", str(tmp_path / "x"), *args])
        assert code == 2
        assert needle in capsys.readouterr().err
        assert list(tmp_path.iterdir()) == []


def test_cli_compare_on_local_dask_workers(tmp_path: Path) -> None:
    args = ["compare", "paper", "--controllers", "blf-dsc,eq21", "--set", "sim.duration=1"]
    assert main([*args, "--timing-runs", "1", "--out", str(tmp_path / "threads")]) == 0
    assert (
        main([*args, "--timing-runs", "1", "--dask-workers", "2", "--out", str(tmp_path / "d")])
        == 0
    )
    columns = ["controller", "status", "iae_x", "rms_error_last_y", "margin_min"]
    threads = pd.read_csv(tmp_path / "threads" / "comparison.csv")
    dask = pd.read_csv(tmp_path / "d" / "comparison.csv")
    pd.testing.assert_frame_equal(dask[columns], threads[columns])


def test_cli_ctrl_c_on_local_dask_workers(tmp_path: Path) -> None:
    """Ctrl-C during a study on --dask-workers: one line, status 130, no process left."""
    proc = subprocess.Popen(
        [
            sys.executable, "-m", "omnictrl.cli", "montecarlo", "paper", "--samples", "2000",
            "--vary", "plant.m=10%", "--dask-workers", "2", "--out", str(tmp_path / "mc"),
        ],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    deadline = time.monotonic() + STARTUP_S
    while time.monotonic() < deadline and proc.poll() is None:
        if len(_children(proc.pid)) >= N_WORKERS:  # the worker processes are started
            break
        time.sleep(0.1)
    time.sleep(8.0)  # the workers import omnictrl and start their chunks
    assert proc.poll() is None, proc.communicate()
    workers = _children(proc.pid)
    assert len(workers) >= N_WORKERS
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert stderr.strip().splitlines() == ["omnictrl: interrupted; nothing written"]
    assert list(tmp_path.iterdir()) == []
    # the cluster went with it (a busy worker is killed on close; give it a moment)
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and any(_alive(pid) for pid in workers):
        time.sleep(0.2)
    left = {pid: _cmdline(pid) for pid in workers if _alive(pid)}
    assert not left


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def _children(pid: int) -> list[int]:
    """The child processes of ``pid``, whichever of its threads started them."""
    found = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        with contextlib.suppress(OSError):  # a thread that ended meanwhile
            found += [int(c) for c in (task / "children").read_text().split()]
    return found


def _alive(pid: int) -> bool:
    """Whether process ``pid`` exists and is not a zombie."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


# ----------------------------------------------------------------------------
# tuning on the cluster
# ----------------------------------------------------------------------------


def _small_tune(executor: object) -> pd.DataFrame:
    from omnictrl.experiments.tuning import tune

    result = tune(
        "paper-tight",
        params=["controller.k1=0.2:4", "controller.k2=0.05:40"],
        robust=VARIATIONS,
        robust_samples=3,
        trials=6,
        seed=11,
        executor=executor,
        overrides=SHORT,
    )
    assert len(result.references) == 4
    return result.to_pandas().assign(references=[str(result.references)] * 6)


def test_a_tune_on_the_cluster_equals_threads(executor: DaskExecutor) -> None:
    pytest.importorskip("optuna")
    on_cluster = _small_tune(executor)
    on_threads = _small_tune(ThreadExecutor(2))
    pd.testing.assert_frame_equal(on_cluster, on_threads)
    assert executor.describe().startswith(f"Dask, {N_WORKERS} workers")


def test_cli_tune_on_a_scheduler_and_unreachable(
    scheduler: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("optuna")
    args = ["tune", "paper-tight", "--set", "sim.duration=1", "--param", "controller.k1=0.2:4"]
    args += ["--trials", "3", "--no-references"]
    out = tmp_path / "t"
    assert main([*args, "--scheduler", scheduler, "--out", str(out)]) == 0
    assert "on Dask, 2 workers" in (out / "report.html").read_text()
    bad = tmp_path / "u"
    assert main([*args, "--scheduler", "tcp://127.0.0.1:1", "--out", str(bad)]) == 2
    assert "--scheduler tcp://127.0.0.1:1: cannot connect" in capsys.readouterr().err
    assert not bad.exists()
