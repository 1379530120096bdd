# SPDX-License-Identifier: Apache-2.0
"""Makes the sample data in examples/data/ (shipped; run this to make it again, about a minute):
a measured run made by the model at known "true" parameters, as a CSV table and as a sensor bag,
and a static load–deflection test of the same axis. The true parameters go to true_params.yaml.

    python examples/make_sample_data.py [--out examples/data]
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import numpy as np
import yaml

from ballscrew_ros.analysis import static_fit
from ballscrew_ros.analysis import synthetic_run as run
from ballscrew_ros.params import load_params

HERE = Path(__file__).resolve().parent
#: the load–deflection test: 11 loads from −10 to +10 kN at half, full and double preload
FORCES = np.tile(np.linspace(-10e3, 10e3, 11), 3)
FACTORS = np.repeat([0.5, 1.0, 2.0], 11)
GAUGE_NOISE_UM = 0.05


def true_params_tree() -> dict[str, dict[str, float]]:
    tree: dict[str, dict[str, float]] = {}
    for key, value in run.TRUE.items():
        group, name = key.split(".")
        tree.setdefault(group, {})[name] = value
    return tree


def write_load_deflection(path: Path) -> Path:
    test = static_fit.synthetic_test(
        load_params(overrides=run.TRUE),
        FORCES,
        preload_factor=FACTORS,
        noise_um=GAUGE_NOISE_UM,
        seed=3,
    )
    lines = ["force_n,z_um,preload_factor"]
    lines += [
        f"{f:.1f},{z * 1e6:.4f},{k:g}" for f, z, k in zip(test.force, test.z, test.preload_factor)
    ]
    path.write_text("\n".join(lines) + "\n")
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=HERE / "data", help="folder (default: here)")
    out = ap.parse_args(argv).out
    out.mkdir(parents=True, exist_ok=True)
    (out / "true_params.yaml").write_text(
        "# the parameters the sample data was made with (the rest: config/ballscrew.yaml)\n"
        + yaml.safe_dump(true_params_tree())
    )
    truth = run.true_run()
    run.write_table(out / "measured_run.csv", run.table(truth))
    shutil.rmtree(out / "sensor_bag", ignore_errors=True)
    run.write_bag(out / "sensor_bag", run.topic_series(truth))
    write_load_deflection(out / "load_deflection.csv")
    for path in sorted(out.rglob("*")):
        if path.is_file():
            print(f"{path.relative_to(out)}  {path.stat().st_size / 1024:.0f} KiB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
