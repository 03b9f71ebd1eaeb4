"""The paper-reproduction scripts in their reduced (--quick) form: each writes a PNG and a CSV
and prints the paper's numbers beside ours."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import matplotlib.image as mpimg
import pandas as pd
import pytest

from paths import ROOT

pytestmark = pytest.mark.reproduction

SCRIPTS = ["fig4", "fig5", "fig6", "fig7", "fig8", "table2", "fig9"]


@pytest.mark.parametrize("name", SCRIPTS)
def test_quick_form_writes_png_and_csv(name: str, tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, str(ROOT / "analysis" / f"{name}.py"), "--quick", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=170,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "quick (reduced) form" in proc.stdout
    assert "paper" in proc.stdout  # the paper's claim beside ours
    png, csv = tmp_path / f"{name}.png", tmp_path / f"{name}.csv"
    assert png.stat().st_size > 10_000
    img = mpimg.imread(png)
    assert img.shape[0] > 300 and img.shape[1] > 500
    assert (img[..., :3].min(axis=2) < 0.9).mean() > 0.01
    table = pd.read_csv(csv)
    assert len(table) >= 4 and table["trials"].min() == 3
    assert table["energy_pred_J"].gt(0).all() and table["energy_mean_J"].gt(0).all()
