"""Paths the tests share: the project root and the shipped scenarios.

A plain module (``from paths import MEDIUM``); pytest puts this directory on
``sys.path`` (rootdir-relative ``prepend`` import mode).
"""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
MEDIUM = SCENARIOS / "geo_ground_medium.toml"  # Table 1 of the seed paper, gamma = 0.5
WEAK = SCENARIOS / "geo_ground_weak.toml"  # Table 1 of the seed paper, gamma = 0.9
