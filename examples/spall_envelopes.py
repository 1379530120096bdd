# SPDX-License-Identifier: Apache-2.0
"""The envelope spectra of the three spall kinds at 600 rpm, each against its characteristic
line (docs/guides/imperfections.md's figure): a 20 µm deep, 1 mm long spall on the nut groove,
on the screw groove and on a ball, 0.5 s of the table's axial acceleration each.

    python examples/spall_envelopes.py [--out docs/figures/spall-envelopes.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ballscrew_ros.analysis.signals import envelope_spectrum, spectral_peaks  # noqa: E402
from ballscrew_ros.model.build import build_model  # noqa: E402
from ballscrew_ros.model.frequencies import characteristic_frequencies  # noqa: E402
from ballscrew_ros.params import from_dict  # noqa: E402
from ballscrew_ros.session import AxisCommand, Session  # noqa: E402

FEED = 0.16  # m/s: 600 rpm of the 16 mm lead
RATE = 1e4  # output rate [Hz]
SPALL = {"spall_depth": [2e-5], "spall_length": [1e-3]}
#: label, the spall, the line it should show (a characteristic_frequencies field)
CASES = [
    ("nut groove", {"spall_surface": [0], "spall_angle": [1.0]}, "nut_passage_hz"),
    (
        "screw groove",
        {"spall_surface": [1], "spall_angle": [1.0], "spall_axial_position": [0.3]},
        "screw_passage_hz",
    ),
    ("ball", {"spall_surface": [2], "spall_ball": [7], "spall_section": [1]}, "twice_spin_hz"),
]


def table_acceleration(spall: dict) -> object:
    """z acceleration of the table [m/s²] over 0.02–0.52 s at the feed, nut at 0.3 m."""
    s = Session(
        from_dict({"integrator": {"dt": 1e-5}, "imperfections": {**SPALL, **spall}}),
        position=0.3,
        output_period=1.0 / RATE,
        backend="fast",
        command=AxisCommand(feed_velocity=FEED),
    )
    return s.advance(5200).a[200:, 2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("docs/figures/spall-envelopes.png"))
    out = ap.parse_args().out
    lines = characteristic_frequencies(build_model(from_dict({})), FEED)
    fig, axes = plt.subplots(len(CASES), 1, figsize=(8, 7), sharex=True)
    for ax, (label, spall, line) in zip(axes, CASES):
        spectrum = envelope_spectrum(table_acceleration(spall), RATE, 2.5)
        expected = getattr(lines, line)
        peak = spectral_peaks(spectrum, 1, 20.0, 1000.0)[0]
        print(f"{label} spall: strongest envelope line {peak.hz:.2f} Hz, {line} {expected:.2f} Hz")
        keep = spectrum.f <= 500.0
        ax.plot(spectrum.f[keep], spectrum.amplitude[keep], lw=0.8)
        ax.axvline(
            expected,
            color="C3",
            ls="--",
            lw=0.8,
            label=f"{line.removesuffix('_hz').replace('_', ' ')} {expected:.1f} Hz",
        )
        ax.set_title(f"{label} spall", fontsize=10)
        ax.set_ylabel("m/s²")
        ax.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("envelope frequency [Hz] (600 rpm, table z acceleration)")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
