"""One thread per call for the command's native libraries (OpenBLAS under numpy, OpenMP under
Open3D), set before they load; a user's own setting wins.

The mapper's matrix products are small ((N, 3) by (3, 3)): split over threads they cost more in
waiting than they save, and the two cores are already busy with reading, registration (KISS-ICP's
own thread pool) and the submaps. On the real KITTI drive this takes a quarter of the command's
CPU time off. The loop search verifies on threads of its own: an OpenMP team under each for
Open3D's normals would only wait on the other's (the back end alone of a 40-minute drive took
70 s that way and 64 s with one OpenMP thread)."""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
