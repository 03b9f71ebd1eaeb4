"""The event recorder and the shard reader's edges."""

from __future__ import annotations

from acqsim.io.eventlog import read_events
from acqsim.io.events import COLUMNS, EventRecorder


def test_recorder_extend_and_clear() -> None:
    a, b = EventRecorder(), EventRecorder()
    a.emit(trial=0, mode="scan-stare", terminal=1, field=0, event="field_start", t_s=0.0,
           power_W=1.0, energy_J=0.0, terminal_energy_J=0.0)  # fmt: skip
    b.extend(a)
    b.extend(a)
    assert b.rows == 2 and b.table().num_rows == 2
    b.clear()
    assert b.rows == 0 and b.table().num_rows == 0


def test_reading_no_shards_gives_the_columns() -> None:
    empty = read_events([])
    assert list(empty.columns) == list(COLUMNS) and empty.empty
