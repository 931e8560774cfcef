"""The lane-change benchmark: scenarios, the runner, tables, figures and the CLI.

Every primitive set meets the same seeded scenarios; results are returned as
records for library use and printed as the paper's Tables 1-2 by ``plan-bench``.
"""

import os

# Planning multiplies tiny matrices; a multi-threaded BLAS only spin-waits on them. Set here, before
# any module of the package (each command's entry point among them) loads numpy.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
