"""Runs: trials in shards, seeds, executors, manifests and resumption.

A run directory is a Parquet dataset: one shard per contiguous range of
trials (``shard-<first>-<stop>.parquet``) beside ``_manifest.json`` (the run's
description and each finished shard's SHA-256 and size), a lock file
``.acqsim.lock`` and, during a write, hidden ``.<name>.tmp`` files; Arrow,
pandas, DuckDB and Polars skip the names that start with ``_`` or ``.``, so
``pandas.read_parquet(run_dir)`` reads every event. Directories of earlier
versions (``manifest.json``) are still read and resumed.

Shard boundaries depend only on the trial count and the shard size, and every
trial's randomness is keyed by (seed, trial, ...), so a trial's result does
not depend on which worker ran it, in which shard, or with which other
trials. Shards are written atomically (:mod:`acqsim.atomic`); running again
into the same directory with the same manifest resumes, running only the
missing shards (a shard whose digest differs from the manifest runs again).

The package: this module (:func:`run`, the run directory, the manifest,
resuming), :mod:`acqsim.runner.shards` (trial ranges, one shard, per-trial
tables) and :mod:`acqsim.runner.executors` (in this process, worker
processes, Dask: identical results whichever runs the shards).
"""
