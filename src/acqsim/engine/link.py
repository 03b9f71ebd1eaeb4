"""One link during one field: pointing draw, streams, passes, pieces, detector samples."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from acqsim.engine import kernel
from acqsim.engine.config import EngineConfig
from acqsim.physics.pointing import pointing_draw
from acqsim.scan import passes, spiral
from acqsim.streams import BlockStream, StreamKind, Terminal, field_stream, fov_draw


class LinkRecorder(Protocol):
    """What a link-field logs through (:class:`acqsim.engine.mission.Recorder`)."""

    def emit_link(self, lf: LinkField, event: str, *, t: float, **facts: Any) -> None:
        """A row of ``lf``'s detector at field time ``t`` (s)."""


__all__ = ["PIECE", "LinkField", "LinkRecorder", "StretchResult"]

# window ends evaluated per piece of a stretch (bounds memory; full mode uses it too)
PIECE = 1 << 18


@dataclass
class StretchResult:
    """Window averages of one piece of a stretch (window ends e0..e1)."""

    e0: int
    e1: int
    step: int  # window ends e0, e0 + step, ... (1: sliding, N: block)
    averages: NDArray[np.float64]
    crossing: int | None  # window-end sample index of the first average >= Q
    samples: int

    def end(self, i: int) -> int:
        """Window-end sample index of ``averages[i]``."""
        return self.e0 + i * self.step

    def count_upto(self, stop: int) -> int:
        """How many windows end at or before sample ``stop``."""
        return max(0, min(self.averages.size, (stop - self.e0) // self.step + 1))


class LinkField:
    """One link during one field: the scanning terminal's beam at its partner's detector.

    Parameters
    ----------
    cfg : EngineConfig
        The trial's configuration.
    trial, fld : int
        Trial and field indices.
    link : Terminal or int
        The link, named by its scanning terminal (1 or 2).

    Attributes
    ----------
    link : Terminal
        The scanning terminal (the link's name in the log's ``link`` column).
    detector_terminal : Terminal
        Its partner, whose detector sees the beam (the rows' ``terminal``).
    """

    def __init__(self, cfg: EngineConfig, trial: int, fld: int, link: int) -> None:
        self.cfg = cfg
        sc = cfg.scenario
        self.link = Terminal(link)
        self.detector_terminal = self.link.partner()
        point_field = fld if sc.redraw_each_field else 0
        rho, theta = pointing_draw(cfg.seed, trial, point_field, link, *sc.pointing_error)
        if cfg.force_rho is not None and cfg.force_theta is not None:
            rho, theta = cfg.force_rho, cfg.force_theta
        self.rho, self.theta = rho, theta
        self.in_fov = fov_draw(cfg.seed, trial, fld, link, sc.field_detection_probability)
        self.rx, self.ry = rho * math.cos(theta), rho * math.sin(theta)
        self.sx = field_stream(cfg.seed, trial, fld, link, StreamKind.VIBRATION_X)
        self.sy = field_stream(cfg.seed, trial, fld, link, StreamKind.VIBRATION_Y)
        self.st = field_stream(cfg.seed, trial, fld, link, StreamKind.TURBULENCE)
        self._st_y: BlockStream | None = None  # lane of the Y factor, made on first use
        radius = max(cfg.skip.radius, 1e-12)
        self.passes = passes.find_passes(rho, theta, sc.pitch, sc.speed, sc.fou, radius)
        self.pieces = self._pieces()
        self.next_piece = 0
        self.current: StretchResult | None = None
        self.committed = True
        self.snr_ok = False
        self.crossing: int | None = None
        self.samples = 0

    # -- which window ends to evaluate
    def _pieces(self) -> list[tuple[int, int]]:
        cfg = self.cfg
        sc = cfg.scenario
        n = sc.window_samples
        fs = sc.sample_rate_Hz
        last = cfg.field_samples - 1
        if sc.snr_averaging == "block":
            last = (cfg.field_samples // n) * n - 1  # end of the last complete block
            if last < n - 1:
                return []
        ranges: list[tuple[int, int]] = []
        if cfg.sampling == "full":
            ranges = [(n - 1 if sc.snr_averaging == "block" else 0, last)]
        else:
            margin = cfg.skip.cover_step_samples + 1
            for p in self.passes:
                a = math.ceil(p.t_enter * fs) - 1
                b = math.floor(p.t_exit * fs) + 1
                if sc.snr_averaging == "sliding":
                    lo, hi = a - margin, b + n - 1 + margin
                else:
                    # blocks whose samples meet [a, b]
                    lo = (max(a, 0) // n) * n + n - 1
                    hi = (b // n) * n + n - 1
                lo, hi = max(lo, 0), min(hi, last)
                if lo > hi:
                    continue
                if ranges and lo <= ranges[-1][1] + 1:
                    ranges[-1] = (ranges[-1][0], max(ranges[-1][1], hi))
                else:
                    ranges.append((lo, hi))
        pieces: list[tuple[int, int]] = []
        step = PIECE if sc.snr_averaging == "sliding" else max(1, PIECE // n) * n
        for lo, hi in ranges:
            start = lo
            while start <= hi:
                stop = min(hi, start + step - 1)
                pieces.append((start, stop))
                start = stop + 1
        return pieces

    # -- the detector samples of one piece
    def evaluate(self, e0: int, e1: int) -> StretchResult:
        """Window averages for window ends e0..e1, up to the first that reaches Q-bar.

        Runs the configured kernel (:mod:`acqsim.engine.kernel`): ``numba`` stops
        generating samples at the first crossing, ``numpy``
        (:meth:`evaluate_reference`) evaluates the whole piece; both give the
        same averages to rounding (about 1e-15 of Q-bar) up to the crossing.
        """
        if self.cfg.kernel == "numpy":
            return self.evaluate_reference(e0, e1)
        return self.evaluate_fast(e0, e1)

    def evaluate_fast(self, e0: int, e1: int) -> StretchResult:
        """The compiled path of :meth:`evaluate`: chunk by chunk, early exit.

        Chunks of :data:`acqsim.engine.kernel.CHUNK` samples aligned to the field
        start; per chunk the jitter comes from the NumPy matrix product and
        the spiral's exact nodes from :func:`acqsim.scan.spiral.position_nodes`,
        the interpolated positions with the squared offset and the window scan
        from :mod:`acqsim.engine.kernel`, the exponential from NumPy. ``averages``
        ends at the crossing.
        """
        cfg = self.cfg
        sc = cfg.scenario
        n = sc.window_samples
        s0 = e0 - n + 1
        first = max(s0, 0)
        step = 1 if sc.snr_averaging == "sliding" else n
        windows = (e1 - e0) // step + 1
        csum = np.empty(e1 - s0 + 2)
        csum[: first - s0 + 1] = 0.0
        averages = np.empty(windows)
        pos, k, crossing = first - s0, 0, -1
        fs, turb = sc.sample_rate_Hz, cfg.turbulence
        nc = turb.interval_samples if turb.scintillating else 1 << 62
        const = np.full(1, turb.scale)
        coef = cfg.budget.gain_exponent(sc.divergence)
        peak = cfg.peak_gain
        per_gain = cfg.snr_per_gain
        a = first
        chunk = kernel.CHUNK
        node = cfg.node_samples
        basis = spiral.hermite_basis(node)
        vib = cfg.vibration
        buf = np.empty(min(chunk, e1 + 1 - first))
        while a <= e1:
            b = min(e1 + 1, (a // chunk + 1) * chunk)
            k0, k1 = a // node, (b - 1) // node + 1
            nodes = (node, k0, basis, spiral.position_nodes(k0, k1, fs, sc.pitch, sc.speed, node))
            x = buf[: b - a]
            jitter = vib.window(self.sx, self.sy, a, b)
            kernel.positions_exponent(a, b - a, nodes, jitter, self.rx, self.ry, coef, x)
            np.exp(x, out=x)
            if turb.scintillating:
                j0 = a // nc
                values = self._interval_values(j0, (b - 1) // nc + 1)
                offset = a - j0 * nc
            else:
                values, offset = const, 0
            k, hit = kernel.window_scan(
                x,
                values,
                nc,
                offset,
                peak,
                per_gain,
                csum,
                pos,
                averages,
                k,
                n,
                step,
                sc.snr_threshold,
            )
            pos += b - a
            a = b
            if hit >= 0:
                crossing = e0 + hit * step
                break
            if k and averages[k - 1] >= kernel.NEAR_FRACTION * sc.snr_threshold:
                # near the threshold: short chunks, so little is generated past a crossing
                chunk = kernel.CHUNK_NEAR
        return StretchResult(
            e0, e1, step, averages[:k], None if crossing < 0 else crossing, a - first
        )

    def _interval_values(self, j0: int, j1: int) -> NDArray[np.float64]:
        """h_c of coherence intervals j0..j1-1 (:meth:`TurbulenceModel.interval_values`).

        The Y lane's stream is kept between chunks, so its last block is not
        drawn again for every chunk.
        """
        if self._st_y is None:
            self._st_y = self.st.on_lane(self.st.lane + 1)
        return self.cfg.turbulence.interval_values(self.st, j0, j1, y_stream=self._st_y)

    def evaluate_reference(self, e0: int, e1: int) -> StretchResult:
        """The NumPy reference of :meth:`evaluate`: every sample and window of the piece."""
        cfg = self.cfg
        sc = cfg.scenario
        n = sc.window_samples
        s0 = e0 - n + 1  # first sample of the first window (may be < 0: before the field)
        first = max(s0, 0)
        count = e1 + 1 - first
        x, y = spiral.sample_positions(
            first, e1 + 1, sc.sample_rate_Hz, sc.pitch, sc.speed, cfg.node_samples
        )
        jx, jy = cfg.vibration.window(self.sx, self.sy, first, e1 + 1)
        # phi^2 = |nominal + jitter - receiver|^2, in place in x
        x += jx
        x -= self.rx
        np.square(x, out=x)
        y += jy
        y -= self.ry
        np.square(y, out=y)
        x += y
        h_t = cfg.budget.gain_sq(x, sc.divergence, out=x)
        if cfg.turbulence.scintillating:
            h_c: NDArray[np.float64] | float = cfg.turbulence.window(self.st, first, e1 + 1)
        else:
            h_c = cfg.turbulence.scale
        snr = cfg.budget.snr(cfg.transmit_power_W, h_t, h_c, out=h_t)
        csum = np.empty(e1 - s0 + 2)
        csum[: first - s0 + 1] = 0.0  # samples before the field contribute nothing
        np.cumsum(snr, out=csum[first - s0 + 1 :])
        if sc.snr_averaging == "sliding":
            step = 1
            averages = csum[n:] - csum[:-n]
        else:
            step = n
            averages = csum[n::n] - csum[:-n:n]
        averages *= 1.0 / n
        hit = np.flatnonzero(averages >= sc.snr_threshold)
        crossing = e0 + int(hit[0]) * step if hit.size else None
        return StretchResult(e0, e1, step, averages, crossing, int(count))

    def evaluate_next(self) -> StretchResult:
        e0, e1 = self.pieces[self.next_piece]
        self.next_piece += 1
        res = self.evaluate(e0, e1)
        self.samples += res.samples
        self.current = res
        self.committed = False
        return res

    def commit(self, rec: LinkRecorder, upto: int | None = None) -> None:
        """Log the current piece up to its crossing, or up to sample ``upto`` (race over)."""
        res = self.current
        if res is None or self.committed:
            return
        self.committed = True
        stop = res.crossing if res.crossing is not None else res.e1
        if upto is not None:
            stop = min(stop, upto)
        kept = res.count_upto(stop)
        if kept == 0:
            return
        avg = res.averages[:kept]
        i = int(np.argmax(avg))
        ok = res.crossing is not None and res.crossing <= stop
        rec.emit_link(
            self,
            "window",
            t=float(res.end(i)) / self.cfg.scenario.sample_rate_Hz,
            window_snr=float(avg[i]),
            snr_ok=ok,
            samples=res.samples,
        )
        if ok:
            self.snr_ok = True
            self.crossing = res.crossing

    def finish_snr_test(self) -> None:
        """Settle whether the SNR test would pass in this field (statistics only).

        Used when a race ended before this link's detector had seen all its
        stretches; nothing is logged but the outcome and the samples it cost.
        """
        if self.snr_ok:
            return
        if self.current is not None and self.current.crossing is not None:
            self.snr_ok = True
            return
        while self.next_piece < len(self.pieces):
            res = self.evaluate_next()
            self.committed = True
            if res.crossing is not None:
                self.snr_ok = True
                return
