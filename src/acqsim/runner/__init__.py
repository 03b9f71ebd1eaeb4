"""Runs: trials in shards, seeds, executors, manifests and resumption.

Modules: :mod:`acqsim.runner.run` (:func:`~acqsim.runner.run.run` and its
result), :mod:`acqsim.runner.manifest` (the run directory: its manifest, its
lock, which shards a resumed run reuses), :mod:`acqsim.runner.shards` (trial
ranges, one shard, per-trial tables), :mod:`acqsim.runner.executors` (in this
process, worker processes, Dask: identical results whichever runs the shards)
and :mod:`acqsim.runner.checks` (the scenario checks before a run).
"""
