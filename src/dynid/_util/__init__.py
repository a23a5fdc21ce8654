"""Private helpers shared by every layer.

Atomic file writes and input protection (:mod:`~dynid._util.io`), the packages of the optional
extras imported on first use (:mod:`~dynid._util.optional`), progress bars, BLAS on one thread,
calls shared out over worker processes, and the runs of True in a mask.
"""
