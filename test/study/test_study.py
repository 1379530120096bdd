# SPDX-License-Identifier: Apache-2.0
"""Dynamic studies: stepped-sine sweeps against the linearised model, hardening, the jump of the
single-DOF model, the cache, bad study files, the CLI and the Dask path.

Everything runs at dt = 1e-5 s (MODEL.md §8: agrees with 1e-6 s to 0.25 %) on short grids.
"""

from __future__ import annotations

import csv
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from ballscrew_ros.params import load_params
from ballscrew_ros.session import Session
from ballscrew_ros.solvers.modal import linear_modes
from ballscrew_ros.study import tasks as study_task_module
from ballscrew_ros.study.outputs import differing_range, peak, write_outputs
from ballscrew_ros.study.runner import ResultCache, run_study
from ballscrew_ros.study.spec import StudyError, load_study, study_from_mapping
from ballscrew_ros.study.tasks import (
    PACKAGE_ROOT,
    PHYSICS_SOURCES,
    SweepResult,
    TimeHistoryResult,
    physics_digest,
    source_digest,
    study_tasks,
    task_key,
)

DT = 1e-5
LIGHT_LOAD = 200.0  # N: the contact stays close to linear (lift-off is near 4.8 kN)
HEAVY_LOAD = 5000.0  # N
JUMP_LOAD = 3000.0  # N: MODEL.md §8, single-DOF loop over about 4580–4930 rad/s
#: peak of the light-load sweep against the linearised ω_n: the contact stiffness varies with
#: the ball phase (ball passage), the load is small but not zero, and the peak is found by a
#: parabola through 10 rad/s grid points; damping itself moves a displacement peak by only
#: ω_n (1 − √(1 − 2ζ²)) ≈ 0.1 %.
PEAK_TOLERANCE = 0.01

BASE = {
    "name": "test",
    "kind": "sweep",
    "model": {"integrator": {"dt": DT}},
    "axis": {"position": 0.5, "screw_speed_rpm": 600},
    "load": {"amplitude": LIGHT_LOAD},
}


def _study_file(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


LOAD_STUDY = f"""
name: load_sweeps
kind: sweep
model: {{integrator: {{dt: {DT}}}}}
axis: {{position: 0.5, screw_speed_rpm: 600}}
load: {{amplitude: {LIGHT_LOAD}}}
vary: {{key: load.amplitude, values: [{LIGHT_LOAD}, {HEAVY_LOAD}], labels: [light, heavy]}}
sweep:
  start: 2250.0
  stop: 2650.0
  step: 50.0
  refine: [{{start: 2340.0, stop: 2560.0, step: 10.0}}]
  directions: [up]
"""


@pytest.fixture(scope="module")
def load_run(tmp_path_factory: pytest.TempPathFactory):
    tmp = tmp_path_factory.mktemp("load")
    study = load_study(_study_file(tmp, "load.yaml", LOAD_STUDY))
    out = tmp / "out"
    run = run_study(study, out, workers=2)
    write_outputs(run, out)
    return study, out, run


def _result(run, case: str, direction: str = "up"):
    for task, r in zip(run.tasks, run.results, strict=True):
        if task.case == case and task.direction == direction:
            return r
    raise KeyError(case)


def linear_axial_frequency(overrides: dict, position: float = 0.5) -> float:
    """ω_n of the mode that z_w moves most in: (K_s + K_t) φ = ω² M φ at the static state."""
    session = Session(
        load_params(overrides=overrides), position=position, output_period=DT, backend="reference"
    )
    return linear_modes(session.model, session.matrices, session.state.q).dominant(2)


@pytest.mark.slow
def test_light_load_peaks_at_the_linear_natural_frequency(load_run):
    _, _, run = load_run
    r = _result(run, "light")
    omega_n = linear_axial_frequency({"integrator.dt": DT})
    assert 2300 < omega_n < 2500  # MODEL.md §8: about 2400 rad/s at ξ = 0.5
    p = peak(r.value, r.amplitude)
    assert abs(p.value - omega_n) <= PEAK_TOLERANCE * omega_n, (p.value, omega_n)
    assert r.converged.all()
    assert (r.periods >= 30 + 2 * 10).all()  # discard 30, then two 10-period windows
    assert r.linear_omega == pytest.approx(omega_n, rel=1e-6)


@pytest.mark.slow
def test_peak_moves_up_with_the_load(load_run):
    _, _, run = load_run
    light = peak(_result(run, "light").value, _result(run, "light").amplitude)
    heavy = peak(_result(run, "heavy").value, _result(run, "heavy").amplitude)
    # hardening (MODEL.md §8: roughly 2450 → 2520 rad/s from 3 to 7 kN)
    assert heavy.value > light.value * 1.01, (light, heavy)
    # and a bigger response per newton would mean softening: the heavy peak is relatively lower
    assert heavy.amplitude / HEAVY_LOAD < light.amplitude / LIGHT_LOAD


@pytest.mark.slow
def test_steady_state_spectrum_and_poincare_points(load_run):
    _, _, run = load_run
    r = _result(run, "light")
    i = int(np.argmax(r.amplitude))
    # near-linear response: the first harmonic carries the (max − min)/2 amplitude
    h1 = r.spectrum[i][np.isclose(r.orders, 1.0)][0]
    assert h1 == pytest.approx(r.amplitude[i], rel=0.02)
    assert r.spectrum[i][np.isclose(r.orders, 3.0)][0] < 0.02 * h1
    # periodic steady state: the once-per-period samples fall on one point
    pz = r.poincare_z[i][np.isfinite(r.poincare_z[i])]
    assert pz.size >= 19
    assert np.ptp(pz) < 0.02 * r.amplitude[i]


@pytest.mark.slow
def test_outputs_hold_every_curve(load_run):
    _, out, run = load_run
    with (out / "curves.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == sum(r.value.size for r in run.results)
    light = [float(row["amplitude_m"]) for row in rows if row["case"] == "light"]
    np.testing.assert_allclose(light, _result(run, "light").amplitude, rtol=1e-12)
    for name in ("amplitude_frequency.png", "bifurcation.png", "waterfall_light.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = (out / "summary.md").read_text()
    assert "light" in summary and "heavy" in summary and "modal damping" in summary


@pytest.mark.slow
def test_study_resumes_from_its_cache(load_run):
    study, out, first = load_run
    again = run_study(study, out, workers=2)
    assert (again.stats.computed, again.stats.cached) == (0, again.stats.total)
    for a, b in zip(first.results, again.results, strict=True):  # stored and read back
        np.testing.assert_array_equal(a.amplitude, b.amplitude)
    # an interrupted study: one result missing, one written half → only those two recomputed
    cache = sorted((out / "cache").glob("*.npz"))
    cache[0].unlink()
    cache[1].write_bytes(cache[1].read_bytes()[:100])
    resumed = run_study(study, out, workers=1)
    assert (resumed.stats.computed, resumed.stats.cached) == (2, 0)


JUMP_STUDY = f"""
name: jump
kind: sweep
model: {{integrator: {{dt: {DT}}}, shaft: {{deformable: false}}}}
axis: {{position: 0.5, screw_speed_rpm: 600}}
load: {{amplitude: {JUMP_LOAD}}}
sweep:
  start: 4300.0
  stop: 5200.0
  step: 50.0
  max_change: 0.15
  min_step: 5.0
  directions: [up, down]
"""


@pytest.mark.slow
def test_single_dof_up_and_down_sweeps_differ_past_resonance(tmp_path):
    study = load_study(_study_file(tmp_path, "jump.yaml", JUMP_STUDY))
    run = run_study(study, tmp_path / "out", workers=2)
    up, down = _result(run, "base", "up"), _result(run, "base", "down")
    omega_n = linear_axial_frequency({"integrator.dt": DT, "shaft.deformable": False})
    assert 4200 < omega_n < 4600  # MODEL.md §8: rigid shaft about 4370 rad/s
    span = differing_range(up, down)
    assert span is not None, "up and down sweeps agree everywhere: no jump"
    assert span[0] > omega_n, span  # the hysteresis lies past the main resonance
    # on the up sweep the high branch survives to a higher frequency than on the way down
    x = up.value
    a_down = np.interp(x, down.value[::-1], down.amplitude[::-1])
    inside = (x >= span[0]) & (x <= span[1])
    assert (up.amplitude[inside] > 1.3 * a_down[inside]).any()
    # both sweeps meet again well above and below the loop
    assert up.amplitude[-1] == pytest.approx(down.amplitude[0], rel=0.01)
    assert up.amplitude[0] == pytest.approx(down.amplitude[-1], rel=0.01)


@pytest.mark.parametrize(
    "change, key",
    [
        ({"sweeps": {}}, "sweeps"),
        ({"kind": "sweeep"}, "kind"),
        ({"sweep": {"start": 2000, "stop": 2100, "step": -5}}, "sweep.step"),
        ({"sweep": {"start": 2000, "stop": 2100}}, "sweep.step"),
        (
            {"sweep": {"start": 2000, "stop": 2100, "step": 50, "steady_state": {"tolerance": 2}}},
            "sweep.steady_state.tolerance",
        ),
        ({"model": {"integrator": {"dt": -1}}}, "integrator.dt"),
        ({"vary": {"key": "preload.axial_prelod", "values": [1000]}}, "axial_prelod"),
        ({"vary": {"key": "axis.position", "values": [1.5]}}, "axis.position"),
        ({"load": {"amplitude": 0.0}}, "load.amplitude"),
        ({"cases": [{"label": "a", "set": {"load.amplitud": 3}}]}, "load.amplitud"),
    ],
)
def test_bad_study_gives_an_error_naming_the_key(change, key):
    data = {**BASE, "sweep": {"start": 2000, "stop": 2100, "step": 50}, **change}
    with pytest.raises(StudyError, match=key.replace(".", r"\.")):
        study_from_mapping(data)


def test_a_study_without_its_optional_keys_takes_the_shipped_defaults():
    """config/study_defaults.yaml fills what the file leaves out, and its feed is a screw speed:
    600 rpm is 0.16 m/s at the 16 mm lead and follows a case's model's lead."""
    data = {"name": "d", "kind": "sweep", "load": {"amplitude": LIGHT_LOAD}}
    study = study_from_mapping({**data, "sweep": {"start": 2000, "stop": 2100, "step": 50}})
    sweep = study.sweep
    assert sweep is not None and study.backend == "auto"
    assert (sweep.variable, sweep.refine, sweep.directions) == ("omega", (), ("up", "down"))
    assert (sweep.max_change, sweep.min_step, sweep.samples_per_period) == (0.0, 5.0, 32)
    assert sweep.spectrum_orders == 5.0 and sweep.steady.max_periods == 400
    assert study.cases[0].axis.position == 0.5
    assert study.cases[0].axis.feed_velocity == pytest.approx(0.16, rel=1e-12)
    long_lead = study_from_mapping(
        {**data, "model": {"geometry": {"lead": 0.02}}, "kind": "time_history"}
        | {"time_history": {"duration": 0.01}}
    )
    assert long_lead.cases[0].axis.feed_velocity == pytest.approx(0.2, rel=1e-12)  # 600 rpm
    th = long_lead.time_history
    assert th is not None and (th.discard, th.output_period) == (0.0, None)


STUDY_FILES = sorted((Path(__file__).resolve().parents[2] / "config" / "studies").glob("*.yaml"))


@pytest.mark.parametrize("path", STUDY_FILES, ids=[p.stem for p in STUDY_FILES])
def test_ready_made_study_files_are_valid(path):
    study = load_study(path)
    tasks = study_tasks(study)
    assert tasks and all(t.params.integrator.dt == DT for t in tasks)


def _cli(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run(
        [sys.executable, "-m", "ballscrew_ros.cli.study", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    "text, message",
    [
        ("name: [unclosed", "not valid YAML"),
        ("name: x\nkind: sweep\nload: {amplitude: 100}\n", "sweep: missing"),
        ("- a list\n", "expected a mapping"),
    ],
)
def test_cli_reports_a_bad_study_file_without_a_traceback(tmp_path, text, message):
    path = _study_file(tmp_path, "bad.yaml", text)
    done = _cli("run", str(path), "--out", str(tmp_path / "out"), "--quiet")
    assert done.returncode == 2
    assert message in done.stderr and "bad.yaml" in done.stderr
    assert "Traceback" not in done.stderr
    missing = _cli("run", str(tmp_path / "none.yaml"), "--out", str(tmp_path / "out"))
    assert missing.returncode == 2 and "cannot read" in missing.stderr


HISTORY_STUDY = f"""
name: history
kind: time_history
model: {{integrator: {{dt: {DT}}}}}
axis: {{position: 0.5, screw_speed_rpm: 600}}
load: {{force: 0.0, amplitude: 3000.0, omega: 1500.0}}
cases:
  - {{label: harmonic, set: {{}}}}
  - {{label: constant, set: {{load.force: 3000.0, load.amplitude: 0.0, load.omega: 0.0}}}}
time_history: {{duration: 0.02, discard: 0.02, output_period: 2.0e-5}}
"""


@pytest.mark.slow
def test_cli_time_history_writes_curves_figures_and_resumes(tmp_path):
    path = _study_file(tmp_path, "history.yaml", HISTORY_STUDY)
    out = tmp_path / "out"
    first = _cli("run", str(path), "--out", str(out), "--workers", "2")
    assert first.returncode == 0, first.stderr
    assert "2 computed" in first.stdout
    for name in (
        "time_history.csv",
        "spectrum.csv",
        "poincare.csv",
        "time_history.png",
        "phase_portrait.png",
        "spectrum.png",
        "summary.md",
    ):
        assert (out / name).stat().st_size > 0, name
    with (out / "spectrum.csv").open() as fh:
        rows = [r for r in csv.DictReader(fh) if r["case"] == "harmonic"]
    w = np.array([float(r["omega_rad_s"]) for r in rows])
    a = np.array([float(r["amplitude_m"]) for r in rows])
    assert w[np.argmax(a)] == pytest.approx(1500.0, abs=2 * np.pi / 0.02)  # one bin
    with (out / "time_history.csv").open() as fh:
        constant = [float(r["z_w_m"]) for r in csv.DictReader(fh) if r["case"] == "constant"]
    # 3 kN on ≈ 3.5e8 N/m (nut and shaft in series): about 8.6 µm, a few per cent of ripple
    assert 6e-6 < np.mean(constant) < 12e-6
    second = _cli("run", str(path), "--out", str(out), "--quiet")
    assert second.returncode == 0 and second.stdout == ""
    assert "0 computed" in (out / "summary.md").read_text()


@pytest.mark.slow
def test_time_history_over_a_parameter_gives_poincare_points_and_a_bifurcation_plot(tmp_path):
    data = {
        **BASE,
        "kind": "time_history",
        "load": {"amplitude": 1000.0, "omega": 1500.0},
        "vary": {"key": "load.amplitude", "values": [1000.0, 2000.0]},
        "time_history": {"duration": 0.0126, "discard": 0.1, "output_period": 2e-5},
    }
    run = run_study(study_from_mapping(data), tmp_path, workers=1)
    files = {p.name for p in write_outputs(run, tmp_path)}
    assert {"bifurcation.png", "poincare.csv", "phase_portrait.png"} <= files
    small, large = run.results
    # 3 load periods → 3 Poincaré points, one per period, all at one state (periodic response)
    assert small.poincare_z.size == 3
    span = np.ptp(small.q[:, 2])
    assert np.ptp(small.poincare_z) < 0.02 * span
    # well below resonance the response is close to linear in the load
    assert np.ptp(large.q[:, 2]) == pytest.approx(2 * span, rel=0.1)
    assert large.harmonics[0] == pytest.approx(np.ptp(large.q[:, 2]) / 2, rel=0.05)


@pytest.mark.slow
def test_interrupted_study_resumes_where_it_stopped(tmp_path):
    data = {
        **BASE,
        "kind": "time_history",
        "load": {"force": 1000.0},
        "vary": {"key": "load.force", "values": [1000.0, 2000.0, 3000.0, 4000.0]},
        "time_history": {"duration": 1.0, "output_period": 1e-3},
    }
    path = _study_file(tmp_path, "long.yaml", yaml.safe_dump(data))
    out = tmp_path / "out"
    cache = out / "cache"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ballscrew_ros.cli.study",
            "run",
            str(path),
            "--out",
            str(out),
            "--workers",
            "1",
            "--quiet",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    while proc.poll() is None and not list(cache.glob("*.npz")):
        time.sleep(0.05)  # waits for an event, asserts nothing about time
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 130, err
    assert "run again to resume" in err and "Traceback" not in err
    assert not list(cache.glob(".*.tmp")), "an interrupted write left its temporary file"
    done = len(list(cache.glob("*.npz")))
    assert 1 <= done < 4
    again = _cli("run", str(path), "--out", str(out))
    assert again.returncode == 0, again.stderr
    assert f"{4 - done} computed, {done} cached" in again.stdout


@pytest.mark.slow
def test_dask_local_cluster_runs_the_same_tasks(tmp_path):
    distributed = pytest.importorskip("distributed")
    study = load_study(_study_file(tmp_path, "history.yaml", HISTORY_STUDY))
    local = run_study(study, tmp_path / "local", workers=1)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        remote = run_study(study, tmp_path / "dask", dask_address=cluster.scheduler_address)
    assert remote.stats.computed == len(remote.tasks) == 2
    for a, b in zip(local.results, remote.results, strict=True):
        np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-12)
    assert sorted(p.name for p in (tmp_path / "dask" / "cache").glob("*.npz")) == sorted(
        p.name for p in (tmp_path / "local" / "cache").glob("*.npz")
    )


SHORT_HISTORY = {
    **BASE,
    "kind": "time_history",
    "load": {"force": 1000.0},
    "cases": [
        {"label": "constant", "set": {}},
        {"label": "harmonic", "set": {"load.amplitude": 500.0, "load.omega": 2000.0}},
    ],
    "time_history": {"duration": 0.004, "output_period": 1e-4},
}


def test_cached_results_come_back_typed_and_equal(tmp_path):
    study = study_from_mapping(SHORT_HISTORY)
    first = run_study(study, tmp_path, workers=1)
    again = run_study(study, tmp_path, workers=1)
    assert (again.stats.computed, again.stats.cached) == (0, 2)
    for a, b in zip(first.results, again.results, strict=True):
        assert type(a) is type(b) is TimeHistoryResult
        np.testing.assert_array_equal(a.q, b.q)  # the cache returns what it stored
        assert (a.backend, a.linear_omega, a.ball_passage_hz) == (
            b.backend,
            b.linear_omega,
            b.ball_passage_hz,
        )
    constant, harmonic = again.results
    assert constant.poincare_z is None and constant.harmonics is None  # constant load
    assert harmonic.poincare_z is not None and harmonic.harmonics.shape == (5,)


def test_changed_physics_sources_miss_the_cache(tmp_path, monkeypatch):
    study = study_from_mapping(SHORT_HISTORY)
    assert run_study(study, tmp_path, workers=1).stats.computed == 2
    monkeypatch.setattr(study_task_module, "physics_digest", lambda: "changed model sources")
    rerun = run_study(study, tmp_path, workers=1)
    assert (rerun.stats.computed, rerun.stats.cached) == (2, 0)
    monkeypatch.undo()
    monkeypatch.setattr("ballscrew_ros.__version__", "0.0.0-other")
    assert run_study(study, tmp_path, workers=1).stats.computed == 2


def test_physics_digest_follows_every_source_byte(tmp_path):
    for name in PHYSICS_SOURCES:
        assert (PACKAGE_ROOT / name).exists(), f"PHYSICS_SOURCES names {name}: moved?"
    copy = tmp_path / "pkg"
    for name in PHYSICS_SOURCES:
        source, target = PACKAGE_ROOT / name, copy / name
        target.parent.mkdir(parents=True, exist_ok=True)
        if source.is_dir():
            shutil.copytree(source, target, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(source, target)
    assert source_digest(copy) == physics_digest()
    edited = copy / "model" / "contact.py"
    edited.write_text(edited.read_text() + "\n# a changed contact law\n")
    assert source_digest(copy) != physics_digest()
    task = study_tasks(study_from_mapping(SHORT_HISTORY))[0]
    assert task_key(task, source_digest(copy)) != task_key(task)


def test_the_node_files_axis_defaults_are_in_the_key(monkeypatch):
    """A study's Session takes its speed limits (and the cascade, in servo mode) from
    config/feed_axis.yaml: a change there is a cache miss, a change elsewhere in it is not."""
    from ballscrew_ros.node_settings import node_defaults

    task = study_tasks(study_from_mapping(SHORT_HISTORY))[0]
    key = task_key(task, "sources")
    for name, value in (("limits.max_speed", 0.4), ("servo.kv", 20.0), ("pose_rate", 50)):
        changed = {**node_defaults(), name: value}
        monkeypatch.setattr("ballscrew_ros.study.tasks.node_defaults", lambda c=changed: c)
        assert (task_key(task, "sources") != key) == (name != "pose_rate"), name


def test_a_cache_entry_of_another_layout_is_a_miss(tmp_path):
    cache = ResultCache(tmp_path)
    np.savez(cache.path("old"), value=np.arange(3.0), amplitude=np.ones(3))  # a dict of old
    assert cache.load("old") is None
    assert SweepResult.__dataclass_fields__.keys() >= {"value", "amplitude", "backend"}
