"""The paper's closed loop written in C (``c_loop.c``), called through ctypes.

The C function is the Numba peer's loop (:mod:`peers.numba_loop`) statement
for statement, writing the same columns into a caller-owned array. It is
built on first use with the system's C compiler, ``cc -O3 -march=native``,
into ``target/bench/c_loop.so`` (again whenever ``c_loop.c`` is newer), and
loaded with :mod:`ctypes`.
"""

from __future__ import annotations

import ctypes
import functools
import os
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .numba_loop import COLUMNS
from .params import LoopParams, loop_params

SOURCE = Path(__file__).resolve().with_name("c_loop.c")
#: The built library.
LIBRARY = Path(__file__).resolve().parents[2] / "target" / "bench" / "c_loop.so"
#: The compiler and its flags (``CC`` overrides the compiler).
CFLAGS = ("-O3", "-march=native", "-shared", "-fPIC")
#: ``OMNI_COLUMNS`` of ``c_loop.c``.
C_COLUMNS = 66

_V3 = ctypes.c_double * 3
_M3 = (ctypes.c_double * 3) * 3


class Params(ctypes.Structure):
    """``omni_params`` of ``c_loop.c``: :class:`LoopParams` but the centres and counts."""

    _fields_ = [
        *((name, ctypes.c_double) for name in ("a1", "a2", "a3")),
        *((name, _M3) for name in ("B", "B_model", "B_inv")),
        *((name, _V3) for name in ("k1", "k2", "b1", "b2", "L1", "L2")),
        *((name, ctypes.c_double) for name in ("r1", "r2", "rho", "rho_w", "width")),
        *((name, _V3) for name in ("tau_min", "tau_max")),
        ("clip", ctypes.c_double),
        *((name, _V3) for name in ("ref_amp", "ref_omega", "ref_phase", "ref_offset")),
        *((name, _V3) for name in ("dist_amp", "dist_omega", "dist_phase", "dist_bias")),
        *((name, _V3) for name in ("q0", "V0", "beta10", "beta20")),
        ("dt", ctypes.c_double),
    ]

    @classmethod
    def of(cls, p: LoopParams) -> Params:
        """The C struct of the loop's parameters."""
        out = cls()
        for name, kind in cls._fields_:
            value = getattr(p, name)
            if kind is ctypes.c_double:
                setattr(out, name, float(value))
            elif kind is _V3:
                setattr(out, name, _V3(*np.asarray(value, dtype=np.float64)))
            else:
                rows = np.asarray(value, dtype=np.float64)
                setattr(out, name, _M3(*(_V3(*row) for row in rows)))
        return out


def build(force: bool = False) -> Path:
    """Compile ``c_loop.c`` into :data:`LIBRARY` unless it is up to date; return its path."""
    fresh = LIBRARY.exists() and LIBRARY.stat().st_mtime >= SOURCE.stat().st_mtime
    if fresh and not force:
        return LIBRARY
    compiler = os.environ.get("CC") or shutil.which("cc") or "cc"
    LIBRARY.parent.mkdir(parents=True, exist_ok=True)
    command = [compiler, *CFLAGS, "-o", str(LIBRARY), str(SOURCE), "-lm"]
    subprocess.run(command, check=True)
    return LIBRARY


@functools.cache
def library() -> Any:
    """The loaded library, its ``omni_loop`` typed."""
    lib = ctypes.CDLL(str(build()))
    lib.omni_loop.restype = ctypes.c_int
    lib.omni_loop.argtypes = [
        ctypes.POINTER(Params),
        ctypes.POINTER(ctypes.c_double),
        ctypes.c_long,
        ctypes.c_long,
        ctypes.c_long,
        ctypes.POINTER(ctypes.c_double),
    ]
    return lib


def compiler_version() -> str:
    """The first line of ``cc --version``."""
    compiler = os.environ.get("CC") or "cc"
    done = subprocess.run([compiler, "--version"], capture_output=True, text=True, check=False)
    return done.stdout.splitlines()[0] if done.stdout else compiler


def simulate(config: dict[str, Any], *, duration: float | None = None) -> NDArray[np.float64]:
    """:func:`peers.numba_loop.simulate` (the same arguments and log) with the C loop.

    Raises
    ------
    ValueError
        If the C loop refuses the parameters (too many RBF nodes).
    """
    if len(COLUMNS) != C_COLUMNS:
        msg = f"the C loop writes {C_COLUMNS} columns, the Numba loop's table has {len(COLUMNS)}"
        raise RuntimeError(msg)
    p = loop_params(config, duration=duration)
    params = Params.of(p)
    centres = np.ascontiguousarray(p.centres, dtype=np.float64)
    log = np.empty((p.n_steps + 1, len(COLUMNS)))
    status = library().omni_loop(
        ctypes.byref(params),
        centres.ctypes.data_as(ctypes.POINTER(ctypes.c_double)),
        centres.shape[0],
        p.substeps,
        p.n_steps,
        log.ctypes.data_as(ctypes.POINTER(ctypes.c_double)),
    )
    if status != 0:
        nodes = centres.shape[0]
        msg = f"the C loop refused the parameters ({nodes} RBF nodes, {p.substeps} substeps)"
        raise ValueError(msg)
    return log
