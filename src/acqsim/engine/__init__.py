"""The mission simulator: SimPy processes for terminals, fields, resets and detectors.

One trial is one :class:`simpy.Environment`:

* a *mission* process runs field after field: every scanning terminal draws its
  pointing error toward the partner (Rayleigh kappa, uniform angle, eq. 8),
  scans the Archimedean spiral out to U at speed v, and the field ends on
  acquisition or when the spiral reaches U; a failed field is followed by a
  reset (a timeout of t_a costing E_a per terminal);
* a *detector* process per link (the scanning terminal's beam on the partner's
  detector) jumps from stretch to stretch of detector samples, found from the
  passes of the beam by the receiver (:func:`acqsim.scan.passes.find_passes`):
  samples outside the stretches are farther than the skip radius of
  :func:`acqsim.skip.radius.skip_radius`, whose stated bound caps the probability
  that a skipped stretch would have reached Q-bar. In a stretch it generates
  the jitter, turbulence and coherent SNR sample by sample, averages the SNR
  over T_stat (``sliding`` or ``block``) and fires at the first window whose
  average reaches Q-bar, if the line of sight is in its field of view
  (Bernoulli P_V per field);
* scan-stare has one link (T1 scans, T2 stares); dual-scan has two, fields
  synchronous, and the first acquisition stops both (an ``AnyOf`` race).

Every random number is keyed by (seed, trial, field, link, kind) so that a
stretch's samples are the same whether it is simulated alone (``windowed``) or
as part of every sample of the field (``full``). The engine composes the
physics modules and never imports :mod:`acqsim.theory`.

Modules: :mod:`acqsim.engine.config` (:class:`EngineConfig`, derived once from
a scenario), :mod:`acqsim.engine.link` (:class:`LinkField`: one link during
one field, its pieces and their detector samples, through the kernel of
:mod:`acqsim.engine.kernel` or the NumPy reference), :mod:`acqsim.engine.mission`
(the SimPy processes, the :class:`Recorder` and :func:`simulate_trial`; the
mission process's value is the :class:`TrialResult`).
"""
