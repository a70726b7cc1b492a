"""Peers of the native core: the paper's closed loop written with Numba and with JAX.

These are comparison baselines for the benchmarks, not part of the installed
library and not oracles (``tests/oracle.py`` is the test oracle). Numba and
JAX are imported only by the modules that need them, so that the linters and
the test suite run without them.
"""
