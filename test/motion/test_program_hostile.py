# SPDX-License-Identifier: Apache-2.0
"""Issue 23 items 7 and 12: a part program's LOAD beyond limits.max_force is refused when it
is parsed (line and word); two words for one address are refused as a CNC refuses them; a run
whose model leaves the physical envelope stops with an error (EnvelopeError, exit 3)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from ballscrew_ros.motion.gcode import DWELL, FEED, RAPID, Block, Program, ProgramError, parse
from ballscrew_ros.motion.program import (
    EnvelopeError,
    RunBound,
    max_series_duration,
    plan,
    plan_live,
    run_offline,
)
from ballscrew_ros.node_settings import node_defaults
from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import load_params
from ballscrew_ros.session import default_limits

FAST = load_params(overrides={"integrator.dt": 1e-4})
MAX_FORCE = node_defaults()["limits.max_force"]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("G1 Z5 Z6 F100\n", "line 1: two Z words in one block ('Z5' and 'Z6')"),
        ("G1 Z5 F100 F200\n", "line 1: two F words in one block"),
        ("G0 G1 Z5 F100\n", "line 1: two G words of the motion group in one block ('G0' and 'G1')"),
        ("G20 G21\n", "two G words of the units group"),
        ("G90 G91\n", "two G words of the distance mode group"),
        ("G4 P1 P2\n", "two P words"),
    ],
)
def test_two_words_for_one_address_are_refused(text: str, message: str) -> None:
    with pytest.raises(ProgramError) as info:
        parse(text)
    assert message in str(info.value)


@pytest.mark.parametrize(
    "word", ["Z\u0661\u0660", "F\u0666\u0660\u0660", "Z\uff11\uff10", "Z\u00b2"]
)
def test_a_number_in_other_digits_than_0_to_9_is_refused(word: str) -> None:
    """Arabic-Indic and full-width digits (a pasted or converted text): Python's regex \\d
    reads them as digits, so `G1 Z١٠` moved 10 mm; a CNC reads 0-9 only."""
    block = f"G1 {word} F600" if word[0] == "Z" else f"G1 Z1 {word}"
    with pytest.raises(ProgramError, match=rf"line 2: cannot read '{word}'"):
        parse(f"G21 G90\n{block}\nM30\n")


@pytest.mark.parametrize(
    "word", ["Z=\u0665\u0660\u0660\u0660", "AZ=\uff13\uff10", "FREQ=2\u0660\u0660", "Z=1_000"]
)
def test_a_load_number_in_other_digits_than_0_to_9_is_refused(word: str) -> None:
    """A LOAD comment's numbers as the program's words: `(LOAD Z=٥٠٠٠)` put 5000 N on the
    table (Python's float() reads any script's digits, and 1_000)."""
    key, _, value = word.partition("=")
    with pytest.raises(
        ProgramError, match=rf"line 2: LOAD {key}: expected a number, got '{value}'"
    ):
        parse(f"G21 G90\nG1 Z1 F600 (LOAD {word})\nM30\n")


def test_a_set_number_in_full_width_digits_is_refused() -> None:
    # a --set text is read as a number the same way
    with pytest.raises(ValueError, match="integrator.dt: expected a number, got '\uff11e-4'"):
        load_params(overrides={"integrator.dt": "\uff11e-4"})


def test_repeatable_words_still_pass() -> None:
    program = parse("N10 G21 G90 G1 Z5 F100 M0 M0\n")
    assert [b.target for b in program.blocks] == [pytest.approx(0.005)]


@pytest.mark.parametrize(
    "block", ["G20 G1 Z1 F10", "G1 Z1 F10 G20", "Z1 F10 G1 G20", "F10 Z1 G20 G1"]
)
def test_a_blocks_units_hold_for_all_its_words_wherever_they_stand(block: str) -> None:
    """As on a CNC, the order of a block's words does not matter: before the fix the words
    ahead of G20 were read in mm (Z1 G20 moved 1 mm, not 25.4)."""
    (move,) = parse(f"G21 G90\n{block}\n").blocks
    assert move.target == pytest.approx(0.0254, rel=1e-9)
    assert move.feed == pytest.approx(10 * 0.0254 / 60, rel=1e-9)


def test_a_motion_word_beside_a_dwell_stays_in_force() -> None:
    """G0 G4 P0.5 dwells and leaves G0 in force: before the fix the next Z10 was fed at F100."""
    program = parse("G21 G90\nG1 Z1 F100\nG0 G4 P0.5\nZ10\n")
    assert [b.kind for b in program.blocks] == [FEED, DWELL, RAPID]
    assert program.blocks[2].feed is None


def test_a_comment_that_only_begins_with_load_is_a_comment() -> None:
    """Before the fix (LOADING FIXTURE) was refused as a LOAD comment with the word 'ING'."""
    program = parse("G21 G90\nG1 Z1 F100 (LOADING FIXTURE)\n(load z=100)\nG1 Z2\n")
    assert [b.load for b in program.blocks] == [Load(), Load.axial(force=100.0)]


def test_a_semicolon_comment_after_a_parenthesis_holding_one_is_read() -> None:
    """Before the fix the ; comment was taken from the first ';' of the line, the one inside
    the parentheses, and its LOAD was lost."""
    (block,) = parse("G21 G90\nG1 Z1 F100 (rough; pass 1) ; LOAD Z=5000\n").blocks
    assert block.load == Load.axial(force=5000.0)


@pytest.mark.parametrize(
    ("comment", "word"),
    [
        ("(LOAD Z=5e5)", "line 2: LOAD Z=500000"),
        ("(LOAD Z=-1e6)", "line 2: LOAD Z=-1e+06"),
        ("(LOAD Z=25000)", "line 2: LOAD Z=25000"),
        ("(LOAD AZ=30000 FREQ=100)", "LOAD AZ=30000"),
    ],
)
def test_a_load_beyond_max_force_is_refused_at_parse(comment: str, word: str) -> None:
    text = f"G21 G90\nG1 Z5 F100 {comment}\n"
    with pytest.raises(
        ProgramError, match=f"{re.escape(word)}: .* N exceeds limits.max_force = {MAX_FORCE:g} N"
    ):
        parse(text, max_force=MAX_FORCE)
    assert parse(text).blocks  # without a limit (a live node's is checked by run_live)
    assert parse(f"G1 Z5 F100 (LOAD Z={MAX_FORCE:g})\n", max_force=MAX_FORCE).blocks


def test_cli_run_refuses_the_load_with_exit_2(tmp_path: Path) -> None:
    prog = tmp_path / "p.nc"
    prog.write_text("G21 G90\nG1 Z5 F100 (LOAD Z=5e5)\nM30\n")
    r = subprocess.run(
        [sys.executable, "-m", "ballscrew_ros.cli.program", "run", str(prog)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert r.returncode == 2, r.stderr
    assert "line 2: LOAD Z=500000" in r.stderr and "limits.max_force" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and "final_position_m" not in r.stdout


def test_cli_run_refuses_an_out_that_is_a_file_with_exit_2(tmp_path: Path) -> None:
    """Before the fix: a NotADirectoryError traceback (exit 1)."""
    prog = tmp_path / "p.nc"
    prog.write_text("G21 G90\nG1 Z1 F600\nM30\n")
    out = tmp_path / "notes.txt"
    out.write_text("kept\n")
    r = subprocess.run(
        [sys.executable, "-m", "ballscrew_ros.cli.program", "run", str(prog), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert r.returncode == 2, r.stderr
    assert f"--out {out}: exists and is not a folder" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and out.read_text() == "kept\n"


@pytest.mark.parametrize(
    ("text", "hint"),
    [
        ("", ""),
        ("%\n(setup only)\nG21 G90 F100\nM30\n", ""),
        ("G0 X10\nG1 X20 F100\n", "--axis-letter?"),
    ],
)
def test_a_program_with_nothing_to_run_is_refused(text: str, hint: str) -> None:
    """Before the fix an empty file, or a program for the X axis run on Z, ended with exit 0
    and a summary of 0 blocks."""
    with pytest.raises(
        ProgramError, match=rf"no block moves the Z axis or dwells: .*{re.escape(hint)}"
    ):
        parse(text)


def test_cli_run_refuses_an_empty_program_with_exit_2(tmp_path: Path) -> None:
    prog = tmp_path / "p.nc"
    prog.write_text("")
    r = subprocess.run(
        [sys.executable, "-m", "ballscrew_ros.cli.program", "run", str(prog), "--quiet"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert r.returncode == 2 and "nothing to run" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and not r.stdout


def test_servo_mode_refuses_a_load_its_motor_cannot_hold_with_exit_2(tmp_path: Path) -> None:
    """D21 offline: within limits.max_force, but beyond the servo drive's holding force."""
    prog = tmp_path / "p.nc"
    prog.write_text("G21 G90\nG1 Z5 F100\nG1 Z6 F100 (LOAD Z=15000)\nM30\n")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "ballscrew_ros.cli.program",
            "run",
            str(prog),
            "--set",
            "drive.model=servo",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert r.returncode == 2, r.stderr
    assert re.search(
        r"line 3: axial load 15000 N exceeds what the drive holds at its torque "
        r"limit: .* = 11781 N",
        r.stderr,
    ), r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize("block", ["G4 P99999999", "G1 Z10 F0.00001"])
def test_a_program_longer_than_a_run_holds_is_refused_before_it_runs(block: str) -> None:
    """Before the fix the dwell of three years ended in a MemoryError traceback (745 GiB of
    samples), and the feed of 10 µm/min planned 6e9 trajectory points before it got there."""
    with pytest.raises(
        ProgramError,
        match=rf"line 2 \({re.escape(block)}\): by this block's end the program runs "
        r"[0-9.e+]+ s, beyond the [0-9.]+ s a run holds",
    ):
        run_offline(parse(f"G21 G90\n{block}\nM30\n"), FAST)


@pytest.mark.parametrize("block", ["G4 P99999999", "G1 Z10 F0.00001"])
def test_a_program_longer_than_a_live_run_reads_back_is_refused_before_it_is_sent(
    block: str,
) -> None:
    """The live path's planning step (ballscrew-program live runs it on the node's parameters
    before it records or sends anything): before the fix it had no bound, so the feed of
    10 µm/min planned 6e9 trajectory points (a hang, then a MemoryError) and the dwell of three
    years was sent to the node."""
    node = {**node_defaults(), "pose_rate": 1000}
    with pytest.raises(
        ProgramError,
        match=rf"line 2 \({re.escape(block)}\): by this block's end the program runs "
        r"[0-9.e+]+ s, beyond the 1342[0-9.]+ s a live run reads back from the node's recording "
        r"at publish_rate 1000 Hz and pose_rate 1000 Hz .*: check the block's feed \(F\) or "
        r"dwell \(P\), or split the program",
    ):
        plan_live(parse(f"G21 G90\n{block}\nM30\n"), FAST, node)


def test_an_hour_long_program_runs_live() -> None:
    """An hour of 10 mm strokes at 60 mm/min (the series read back at a 1 kHz joint rate is
    290 MB, the bound 3.7 h; at the shipped pose_rate of 100 Hz it is 10 h), with its load."""
    assert max_series_duration(1000, 1000) == pytest.approx(13422, abs=1)
    assert max_series_duration(1000, 100) == pytest.approx(36275, abs=1)
    strokes = "".join(f"G1 Z{10 * (k % 2)} F60\n" for k in range(1, 361))
    program = parse(f"G21 G90\n(LOAD Z=1000)\n{strokes}M30\n")
    live = plan_live(program, FAST, {**node_defaults(), "pose_rate": 1000})
    assert sum(pb.total for pb in live.planned) == pytest.approx(3600.0, rel=0.01)


def test_a_live_plan_takes_the_nodes_limits() -> None:
    """The envelope a live run is judged by (limits.max_speed, max_acceleration) is the node's,
    not the shipped defaults' (before: only its servo.* profile was the node's)."""
    node = {**node_defaults(), "limits.max_speed": 0.8, "limits.max_acceleration": 7.0}
    live = plan_live(parse("G21 G90\nG1 Z1 F600\nM30\n"), FAST, node)
    assert (live.limits.max_speed, live.limits.max_acceleration) == (0.8, 7.0)


@pytest.mark.parametrize("position", [0.999, 0.01])
def test_a_program_zero_outside_the_travel_is_refused(position: float) -> None:
    """Before the fix a dwell-only program at ξ = 0.999 was refused for its trajectory's
    points[0].positions, naming no position."""
    with pytest.raises(
        ProgramError,
        match=rf"position ξ = {position:g} puts program zero at .* m, outside the soft travel",
    ):
        run_offline(parse("G21 G90\nG4 P0.05\nM30\n"), FAST, position=position)


def test_the_block_that_passes_max_duration_is_named() -> None:
    limits = default_limits(FAST)
    program = parse("G21 G90\nG4 P2\nG1 Z1 F600\nG4 P3\n")
    assert plan(program, 0.5, limits, lead=0.0, bound=RunBound(5.5, "x"))[-1].duration == 3.0
    with pytest.raises(
        ProgramError, match=r"line 4 \(G4 P3\): .* runs 5\.1[0-9]* s, beyond the 5 s"
    ):
        plan(program, 0.5, limits, lead=0.0, bound=RunBound(5.0, "x"))


def test_the_load_lead_counts_only_before_a_block_with_a_new_load() -> None:
    """A program whose blocks share one load has one lead at rest, not one per block: its
    planned total is what the bound is held against (a lead counted before every block refused
    this program, 3 × 1 s of leads against the 0.5 s of room)."""
    limits = default_limits(FAST)
    program = parse("G21 G90\n(LOAD Z=100)\nG4 P2\nG4 P2\nG4 P2\n")
    total = sum(b.total for b in plan(program, 0.5, limits, lead=1.0))
    assert total == pytest.approx(7.0)
    assert plan(program, 0.5, limits, lead=1.0, bound=RunBound(total + 0.5, "x"))


def test_a_run_that_leaves_the_envelope_stops_with_an_error() -> None:
    """The 1e12 N load of the issue given past the parser (a Program built by hand): before
    the fix the run ended normally with the nut 1951 m from program zero on a 1 m screw."""
    load = Load.axial(force=1e12)
    program = Program([Block(1, FEED, 0.005, 100e-3 / 60, 0.0, load, "G1 Z5 F100")])
    with pytest.raises(
        EnvelopeError,
        match=r"line 1 \(G1 Z5 F100\): the model left the "
        r"physical envelope: at t = .* s ",
    ):
        run_offline(program, FAST)


def test_a_run_inside_the_envelope_is_unchanged() -> None:
    run = run_offline(
        parse(f"G21 G90\nG1 Z5 F600 (LOAD Z={MAX_FORCE:g})\nM30\n", max_force=MAX_FORCE), FAST
    ).run
    # 5 mm and the deflection under 20 kN (about 60 µm: the nut stiffness of MODEL.md)
    assert run.summary["final_position_m"] == pytest.approx(0.005, abs=1e-4)
