"""ballscrew_ros: a nonlinear ball-screw feed-drive model as a virtual CNC feed axis for ROS 2."""

import os as _os

# The model's matrices are 8×8: BLAS threads only cost here, and OpenBLAS's spin-waiting workers
# took a whole second core from the studies' process pool and from the node's ROS thread
# (measured: 1 worker used 1.94 cores). Must be set before numpy loads; a user's value wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_var, "1")

__version__ = "0.1.0"
