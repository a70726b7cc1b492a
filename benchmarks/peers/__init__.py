"""Peers of the native core: the paper's closed loop written with Numba and with JAX.

These are comparison baselines for the benchmarks, not part of the installed
library and not oracles (``tests/oracle.py`` is the test oracle). Numba and
JAX are imported only by the modules that need them, so that the linters and
the test suite run without them.
"""

import os

PIN_ENV = {
    "XLA_FLAGS": "--xla_force_host_platform_device_count=1 --xla_cpu_multi_thread_eigen=false",
    "OMP_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
}


def pin(cpu: int, xla_max_isa: str | None) -> None:
    """Run on one CPU; one thread for XLA, Numba and BLAS (before they are imported)."""
    for key, value in PIN_ENV.items():
        os.environ.setdefault(key, value)
    if xla_max_isa:
        os.environ["XLA_FLAGS"] += f" --xla_cpu_max_isa={xla_max_isa}"
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {cpu})
