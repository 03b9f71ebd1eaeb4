"""The closed form of a scenario and its optima (no simulation): ``python examples/closed_form.py``.

Prints the transmit power, the scan-stare and dual-scan energies and times of the seed
paper (eqs. 19, 34) and the numeric optimum, one ``name: value`` line each (SI units).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import acqsim
from acqsim.theory import optimize_numeric

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "geo_ground_medium.toml"))
    args = parser.parse_args()
    sc = acqsim.load_scenario(args.scenario)
    pred = acqsim.predict(sc)
    print(f"transmit_power_W: {pred['transmit_power_W']:.6g}")
    print(f"scan_stare_energy_J: {pred['scan_stare']['energy_J']:.6g}")
    print(f"scan_stare_time_s: {pred['scan_stare']['time_s']:.6g}")
    print(f"dual_scan_energy_J: {pred['dual_scan']['energy_J']:.6g}")
    print(f"dual_scan_time_s: {pred['dual_scan']['time_s']:.6g}")
    stare = optimize_numeric(sc)["numeric"]["scan_stare"]
    print(f"optimum_pitch_rad: {stare['spiral_pitch_rad']:.6g}")
    print(f"optimum_fou_rad: {stare['fou_rad']:.6g}")
    print(f"optimum_energy_J: {stare['energy_J']:.6g}")


if __name__ == "__main__":
    main()
