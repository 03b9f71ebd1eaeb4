"""What the worker pool's fork server imports before it forks a worker.

The executors (:mod:`acqsim.runner.executors`: the engine, NumPy, SciPy's special
functions, pandas, pyarrow) and the engine's compiled kernels, loaded from numba's
cache (:func:`acqsim.engine.kernel.warm_default`): every worker forked from the
server starts with them, and the process that started the run never loads numba.
Importing this module has that effect; nothing else imports it.

What is loaded is then frozen out of the garbage collector (:func:`gc.freeze`, as
:mod:`acqsim.launcher` does in the process that started the run): when that process
ends, the server ends as well, and its interpreter's shut-down would otherwise trace
every object of NumPy, SciPy, pandas, numba and the engine once more, while it still
holds the run's standard output open: a pipe reading the run's output (``acqsim run
... | jq``, a benchmark's captured output) waited for it (measured on a loaded 2-core
machine: the pipe's end came 0.38-0.41 s after the process that started a 200-trial
run had ended; 0.09-0.11 s with the freeze). The workers forked from the server share
the frozen objects (they are never collected, as module objects are not) and end
without a shut-down.
"""

from __future__ import annotations

import gc

from acqsim.engine.kernel import warm_default
from acqsim.runner import executors

__all__ = ["executors"]

warm_default()
gc.freeze()
