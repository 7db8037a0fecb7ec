"""Project-wide pytest options."""

import os

# as mphlang/__init__.py does: single-threaded BLAS for small matrices (set before numpy loads)
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")


def pytest_addoption(parser):
    parser.addoption("--update-goldens", action="store_true", default=False,
                     help="rewrite golden files from the current output instead of comparing")
    parser.addoption("--fuzz-n", type=int, default=200,
                     help="mutants run by tests/robust/test_fuzz.py (a long run: --fuzz-n 5000)")
    parser.addoption("--fuzz-seed", type=int, default=18, help="seed of the fuzz mutants (default 18)")
