"""Scenarios: :mod:`acqsim.scenario.schema` (the keys, their units and ranges, validation,
``--set`` overrides) and :mod:`acqsim.scenario.model` (loading a TOML file into the
validated :class:`~acqsim.scenario.model.Scenario` with SI accessors, and the adapters
that turn a scenario into physics arguments)."""
