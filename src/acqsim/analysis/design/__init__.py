"""The optimiser by simulation (``acqsim optimize --simulate``): the design space, CRN
batches, successive halving, controlled estimates, the surface and its figure
(:mod:`acqsim.analysis.design.optimize` is the entry point)."""
