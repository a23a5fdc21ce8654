"""Private helpers shared by every layer.

Atomic file writes and input protection (:mod:`~dynid._util.io`), the step progress bar, BLAS
on one thread, and calls shared out over worker processes.
"""
