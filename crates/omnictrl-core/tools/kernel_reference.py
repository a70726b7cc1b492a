"""Writes ``src/lanes/kernels/reference_f64.rs``: exact values for the tests of
the f64 SIMD kernels (``sin``, ``cos``, ``exp``), from mpmath at 256 bits.

Each exact value is stored as the nearest double and how far the exact value
is from it, in units in the last place of that double (``(rounded,
offset)``, ``|offset| <= 1/2``), so a test can measure a kernel's error in
ulp of the exact value. The inputs are seeded:

- ``sin``/``cos``: uniform on [-8, 8], log-uniform magnitudes from 1e-8 to
  2^20 with either sign, the doubles nearest to random multiples of pi/2 up
  to 2^20 and their neighbours (where the reduction loses the most), and
  29 pi/2 (the smallest reduced argument of the range);
- ``exp``: uniform on [-745, 709.7], uniform on [-5, 5], and arguments whose
  results are subnormal (below -708.4).

Needs mpmath (``pip install mpmath``); run from anywhere::

    python crates/omnictrl-core/tools/kernel_reference.py
"""

from __future__ import annotations

import math
import random
from pathlib import Path

import mpmath

mpmath.mp.prec = 256

OUT = Path(__file__).resolve().parent.parent / "src" / "lanes" / "kernels" / "reference_f64.rs"

#: Seed of every draw.
SEED = 20261216


def exact(value: mpmath.mpf) -> tuple[float, float]:
    """``(nearest double, offset of the exact value from it in ulp)``."""
    rounded = float(value)
    ulp = math.ulp(rounded) if rounded != 0.0 else math.ulp(0.0)
    offset = float((value - mpmath.mpf(rounded)) / mpmath.mpf(ulp))
    return rounded, round(offset, 6)


def sin_cos_inputs(rng: random.Random) -> list[float]:
    xs = [rng.uniform(-8.0, 8.0) for _ in range(300)]
    xs += [
        rng.choice((-1.0, 1.0)) * 10.0 ** rng.uniform(-8.0, math.log10(2.0**20)) for _ in range(100)
    ]
    for _ in range(24):
        k = rng.randint(1, int(2.0**20 * 2.0 / math.pi))
        x = float(mpmath.mpf(k) * mpmath.pi / 2)
        xs += [math.nextafter(x, -math.inf), x, math.nextafter(x, math.inf)]
    xs.append(float(29 * mpmath.pi / 2))
    return xs


def exp_inputs(rng: random.Random) -> list[float]:
    xs = [rng.uniform(-745.0, 709.7) for _ in range(300)]
    xs += [rng.uniform(-5.0, 5.0) for _ in range(100)]
    xs += [rng.uniform(-745.0, -708.4) for _ in range(50)]
    return xs


def pair(e: tuple[float, float]) -> str:
    return f"({e[0]!r}, {e[1]!r})"


def main() -> None:
    rng = random.Random(SEED)
    lines = [
        "//! Reference values for the f64 kernels, from mpmath at 256 bits: each",
        "//! exact value as the nearest double and how far the exact value is from",
        "//! it, in units in its last place (`(rounded, offset)`, |offset| <= 1/2).",
        "//! Written by `tools/kernel_reference.py` (seeded); do not edit.",
        "",
        "/// An exact value as `(rounded, offset)`.",
        "pub type Exact = (f64, f64);",
        "",
        "/// `(x, sin x, cos x)`.",
        "#[rustfmt::skip]",
        "pub const SIN_COS: &[(f64, Exact, Exact)] = &[",
    ]
    for x in sin_cos_inputs(rng):
        m = mpmath.mpf(x)
        lines.append(f"    ({x!r}, {pair(exact(mpmath.sin(m)))}, {pair(exact(mpmath.cos(m)))}),")
    lines += [
        "];",
        "",
        "/// `(x, exp x)`.",
        "#[rustfmt::skip]",
        "pub const EXP: &[(f64, Exact)] = &[",
    ]
    for x in exp_inputs(rng):
        lines.append(f"    ({x!r}, {pair(exact(mpmath.exp(mpmath.mpf(x))))}),")
    lines += ["];", ""]
    OUT.write_text("\n".join(lines))
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
