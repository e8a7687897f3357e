"""One OpenBLAS thread for the command's numpy, set before numpy loads (a user's own setting wins).

The mapper's matrix products are small ((N, 3) by (3, 3)): split over threads they cost more in
waiting than they save, and the two cores are already busy with reading, registration (KISS-ICP's
own thread pool) and the submaps. On the real KITTI drive this takes a quarter of the command's
CPU time off."""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
