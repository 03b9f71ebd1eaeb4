"""Simulation against the closed forms, from the event logs alone.

An analysis reads a run directory or a sweep directory, re-derives the
scenario and the model parameters from the shards' metadata, and compares
per-trial energy, time and fields with the seed paper's closed forms
(:mod:`acqsim.theory`). One module a concept:

* :mod:`~acqsim.analysis.statistics`: intervals of a mean (CLT) and of a proportion (Wilson);
* :mod:`~acqsim.analysis.reading`: run and sweep directories, shards verified;
* :mod:`~acqsim.analysis.compare`: a run or a sweep against theory, a run's summary;
* :mod:`~acqsim.analysis.sweeps`: running a grid of scenario overrides;
* :mod:`~acqsim.analysis.figures` and :mod:`~acqsim.analysis.report`: figures, HTML, CSV;
* :mod:`~acqsim.analysis.timeline`: one trial's acquisition sequence as a figure;
* :mod:`~acqsim.analysis.cv`: sharp-threshold companions, their exact
  means, control-variate estimates and paired differences (``docs/estimators.md``);
* :mod:`~acqsim.analysis.precision`: running to a target precision (``run --precision``);
* :mod:`~acqsim.analysis.design`: the optimiser by simulation (``optimize --simulate``).
"""
