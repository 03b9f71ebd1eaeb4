"""Platform jitter: :mod:`acqsim.physics.vibration.model` (the ``VibrationModel`` factory and
the ``JitterGenerator`` protocol), :mod:`~acqsim.physics.vibration.polyphase` and
:mod:`~acqsim.physics.vibration.multirate` (the two generators) and
:mod:`~acqsim.physics.vibration.psd` (PSD files and presets)."""
