"""One BLAS thread before numpy is imported, as `bfc_drake/__init__.py` sets for the
command line (test modules import numpy before the package)."""

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
