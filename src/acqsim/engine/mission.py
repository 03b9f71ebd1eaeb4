"""SimPy processes of a trial: the mission, the detectors, the recorder."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, cast

import simpy

from acqsim.engine.config import EngineConfig
from acqsim.engine.link import LinkField
from acqsim.io.events import COLUMNS, EVENTS, EventRecorder
from acqsim.streams import Terminal

__all__ = ["Recorder", "TrialResult", "simulate_trial"]


@dataclass
class TrialResult:
    """The outcome of one trial (also derivable from its events)."""

    trial: int
    energy_J: float
    time_s: float
    fields: int
    resets: int
    winner: int  # detecting terminal that acquired (1 or 2; 0: not acquired)
    samples: int
    fov_fields: int  # link-fields with the receiver inside the FOU
    fov_snr_ok: int  # of which the SNR test passed
    terminal_energy_J: tuple[float, ...] = ()
    acquisition_field: int = 0

    @property
    def acquired(self) -> bool:
        return self.winner != 0


_COLUMNS = frozenset(COLUMNS)
_EVENTS = frozenset(EVENTS)


class Recorder:
    """Energy bookkeeping and event rows of one trial.

    It owns the energy account: :meth:`start_field` opens a transmitting span
    of the scanning terminals (``cfg.links``: a link is named by its scanning
    terminal), :meth:`end_field` closes it (P_t times its
    duration each), :meth:`reset` adds E_a per scanning terminal. A row's
    ``power_W`` is P_t while its terminal transmits and 0 otherwise; its
    columns are checked against the event-log schema
    (:data:`acqsim.io.events.COLUMNS`), so a misspelt fact raises.
    """

    def __init__(self, cfg: EngineConfig, trial: int, out: EventRecorder | None) -> None:
        self.cfg = cfg
        self.trial = trial
        self.out = out
        self.field = 0
        self.t0 = 0.0
        self.transmitting = False
        self.scanning = cfg.links
        # energy of each terminal at the start of the current transmitting span
        self._base: dict[int, float] = {k: 0.0 for k in Terminal}

    def start_field(self, fld: int, t: float) -> None:
        """Field ``fld`` starts at ``t`` (s): the scanning terminals transmit."""
        self.field = fld
        self.t0 = t
        self.transmitting = True

    def end_field(self, t: float) -> None:
        """The field ends at ``t`` (s): book P_t (t - t0) per scanning terminal."""
        elapsed = t - self.t0
        for k in self.scanning:
            self._base[k] += self.cfg.transmit_power_W * elapsed
        self.transmitting = False

    def reset(self) -> None:
        """A reset manoeuvre: book E_a per scanning terminal."""
        for k in self.scanning:
            self._base[k] += self.cfg.scenario.reset_energy_J

    def terminal_energy(self, terminal: int, t: float) -> float:
        """Energy of ``terminal`` at time ``t`` (J)."""
        e = self._base[terminal]
        if self.transmitting and terminal in self.scanning:
            e += self.cfg.transmit_power_W * (t - self.t0)
        return e

    def total_energy(self, t: float) -> float:
        """Energy of the trial at time ``t`` (J), both terminals."""
        return sum(self.terminal_energy(k, t) for k in Terminal)

    def terminal_energies(self) -> tuple[float, ...]:
        """Booked energy of each scanning terminal (J), outside a field."""
        return tuple(self._base[k] for k in self.scanning)

    def emit(self, terminal: int, event: str, t: float, **facts: Any) -> None:
        """One event row of ``terminal`` at trial time ``t`` (s).

        Raises
        ------
        ValueError
            If ``event`` is not an event of the log or a fact is not a column.
        """
        if event not in _EVENTS:
            raise ValueError(f"unknown event {event!r}; events are {EVENTS}")
        if not facts.keys() <= _COLUMNS:
            bad = sorted(set(facts) - _COLUMNS)
            raise ValueError(f"event {event!r}: unknown column(s) {bad}")
        if self.out is None:
            return
        power = (
            self.cfg.transmit_power_W if self.transmitting and terminal in self.scanning else 0.0
        )
        self.out.emit(
            trial=self.trial,
            mode=self.cfg.scenario.mode,
            terminal=int(terminal),
            field=self.field,
            event=event,
            t_s=t,
            power_W=power,
            energy_J=self.total_energy(t),
            terminal_energy_J=self.terminal_energy(terminal, t),
            **facts,
        )

    def emit_link(self, lf: LinkField, event: str, *, t: float, **facts: Any) -> None:
        """A row of ``lf``'s detector at field time ``t`` (s)."""
        self.emit(lf.detector_terminal, event, self.t0 + t, link=int(lf.link), **facts)


def _detector(env: simpy.Environment, lf: LinkField, rec: Recorder, acquired: simpy.Event) -> Any:
    """Jump from stretch to stretch; fire ``acquired`` at the first valid crossing."""
    fs = lf.cfg.scenario.sample_rate_Hz
    t0 = env.now
    try:
        while lf.next_piece < len(lf.pieces):
            e0, _ = lf.pieces[lf.next_piece]
            wait = t0 + e0 / fs - env.now
            if wait > 0:
                yield env.timeout(wait)
            res = lf.evaluate_next()
            stop = res.crossing if res.crossing is not None else res.e1
            wait = t0 + stop / fs - env.now
            if wait > 0:
                yield env.timeout(wait)
            lf.commit(rec)
            if res.crossing is not None:
                rec.emit_link(
                    lf,
                    "detect",
                    t=res.crossing / fs,
                    window_snr=float(res.averages[(res.crossing - res.e0) // res.step]),
                    in_fov=lf.in_fov,
                    snr_ok=True,
                    rho_rad=lf.rho,
                )
                if lf.in_fov and not acquired.triggered:
                    # the crossing's own time: the clock reached it by a chain of timeouts
                    # whose rounding depends on the pieces evaluated (windowed or full)
                    acquired.succeed((lf, t0 + res.crossing / fs))
                return
    except simpy.Interrupt:
        return


def _mission(env: simpy.Environment, cfg: EngineConfig, trial: int, rec: Recorder) -> Any:
    """Field after field until acquisition; the process value is the :class:`TrialResult`."""
    fld = 0
    samples = 0
    fov_fields = 0
    fov_ok = 0
    limit = cfg.scenario.time_limit_s  # an orbit's window is in it (resolved_scenario)
    while True:
        rec.start_field(fld, env.now)
        left = None if limit is None else limit - env.now  # time left in the mission
        links = [
            LinkField(cfg, trial, fld, link, t_stop=left, t_start=env.now) for link in cfg.links
        ]
        for lf in links:
            pa: dict[str, float] = {}
            if lf.point_ahead_xy is not None:
                pax, pay = lf.point_ahead_xy
                pa = {
                    "point_ahead_x_rad": pax,
                    "point_ahead_y_rad": pay,
                    "point_ahead_rad": math.hypot(pax, pay),
                }
            rec.emit(
                lf.link,
                "field_start",
                env.now,
                link=int(lf.link),
                rho_rad=lf.rho,
                theta_rad=lf.theta,
                in_fov=lf.in_fov,
                **pa,
            )
        acquired = env.event()
        procs = [env.process(_detector(env, lf, rec, acquired)) for lf in links]
        end = env.timeout(links[0].t_stop)
        yield acquired | end
        t_end = env.now
        winner: LinkField | None = None
        if acquired.triggered:
            winner, t_end = cast(tuple[LinkField, float], acquired.value)
        elapsed = t_end - rec.t0
        upto = int(math.floor(elapsed * cfg.scenario.sample_rate_Hz + 1e-9))
        for lf, proc in zip(links, procs, strict=True):
            if proc.is_alive:
                proc.interrupt()
            lf.commit(rec, upto=upto)
        for lf in links:
            for p in lf.passes:
                if p.t_closest <= elapsed:
                    rec.emit_link(lf, "pass", t=p.t_closest, cross_track_rad=p.cross_track)
        for lf in links:
            lf.finish_snr_test()
            samples += lf.samples
            if lf.in_region:
                fov_fields += 1
                fov_ok += int(lf.snr_ok)
        rec.end_field(t_end)
        for lf in links:
            rec.emit(
                lf.link,
                "field_end",
                t_end,
                link=int(lf.link),
                rho_rad=lf.rho,
                in_fov=lf.in_fov,
                snr_ok=lf.snr_ok,
                samples=lf.samples,
            )
        if winner is not None:
            rec.emit(winner.detector_terminal, "acquired", t_end, link=int(winner.link))
        # A persistent pointing error with no pass within the skip radius, still or drifting
        # away beyond the scan's reach, is never found (the skip bound: no field can reach
        # Q-bar there): the trial ends unacquired after this field, in both samplings (full
        # sampling evaluates the field all the same).
        hopeless = not cfg.scenario.redraw_each_field and all(lf.out_of_reach() for lf in links)
        expired = winner is None and limit is not None and env.now >= limit
        if expired:
            for k in cfg.links:
                rec.emit(k, "expired", env.now)
        if winner is not None or hopeless or expired or fld + 1 >= cfg.max_fields:
            energies = rec.terminal_energies()
            return TrialResult(
                trial=trial,
                energy_J=float(sum(energies)),
                time_s=t_end,
                fields=fld + 1,
                resets=fld,
                winner=0 if winner is None else int(winner.detector_terminal),
                samples=samples,
                fov_fields=fov_fields,
                fov_snr_ok=fov_ok,
                terminal_energy_J=energies,
                acquisition_field=fld,
            )
        for k in cfg.links:
            rec.emit(k, "reset_start", env.now)
        t_a = cfg.scenario.reset_duration_s
        if limit is not None:
            t_a = min(t_a, max(limit - env.now, 0.0))  # a reset ends no later than the window
        if t_a > 0:
            yield env.timeout(t_a)
        rec.reset()
        for k in cfg.links:
            rec.emit(k, "reset_end", env.now)
        fld += 1
        if limit is not None and env.now >= limit:
            # the window closed during the reset (its E_a is spent): no further field
            for k in cfg.links:
                rec.emit(k, "expired", env.now)
            energies = rec.terminal_energies()
            return TrialResult(
                trial=trial,
                energy_J=float(sum(energies)),
                time_s=env.now,
                fields=fld,
                resets=fld,
                winner=0,
                samples=samples,
                fov_fields=fov_fields,
                fov_snr_ok=fov_ok,
                terminal_energy_J=energies,
                acquisition_field=fld - 1,
            )


def simulate_trial(cfg: EngineConfig, trial: int, out: EventRecorder | None = None) -> TrialResult:
    """Simulate one trial; events go to ``out`` if given.

    Parameters
    ----------
    cfg : EngineConfig
        The derived configuration.
    trial : int
        Trial index (keys every random stream of the trial).
    out : EventRecorder, optional
        Receives the trial's event rows.

    Returns
    -------
    TrialResult
        The value of the trial's mission process.
    """
    env = simpy.Environment()
    mission = env.process(_mission(env, cfg, trial, Recorder(cfg, trial, out)))
    result = env.run(until=mission)
    assert isinstance(result, TrialResult)
    return result
