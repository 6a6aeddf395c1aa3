"""bfc_drake: the balance-force controller of Hamze et al. 2022 on Drake.

One BLAS thread unless the environment says otherwise (issue 9): every matrix here is
small (the LQR's Riccati pencil is 144 × 144 with four contacts), and on a loaded
2-core machine OpenBLAS's threads turned the 15 ms LQR synthesis into 0.7–1.3 s. Set
before numpy is imported (the command line imports this package first).
"""

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
