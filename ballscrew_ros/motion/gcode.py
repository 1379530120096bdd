# SPDX-License-Identifier: Apache-2.0
"""The G-code subset a single-axis part program needs, parsed into blocks in SI units.

Accepted: ``G0``/``G1`` with the axis letter (default Z; the other axis letters X Y Z A B C U V W
are ignored with one warning for the program), ``F`` feed in program units per minute,
``G4 P`` dwell [s],
``G20``/``G21`` (inch/mm), ``G90``/``G91`` (absolute/incremental), ``M0``/``M2``/``M30``,
``N`` line numbers, comments ``( )`` and ``;``, a ``%`` tape marker line. Anything else is
rejected naming its line and word.

A comment ``(LOAD Z=5000)`` or ``(LOAD Z=5000 AZ=60 FREQ=200)`` sets the axial force on the
worktable F_z [N], a harmonic shaker amplitude A_z [N] and its frequency [Hz] from that line's
block on (keys not given keep their value): the z components of the one
:class:`~ballscrew_ros.operating_point.Load`, each checked against its range (FREQ in Hz,
converted to ω here).

Coordinates are travel from program zero [m]; M0 (program stop) is taken as an end of block
with no wait (nobody presses cycle start), M2/M30 end the program.

As on a CNC, a block's G words hold for all its words whatever their order (``Z1 G20`` is an
inch), and a block may not give one address twice (``G1 Z5 Z6``, two F or P words) nor two
G words of one modal group (``G0 G1``, ``G20 G21``, ``G90 G91``). A LOAD force or amplitude
beyond the axis' ``limits.max_force`` is refused when the program is parsed (``max_force``;
`check_loads` for a limit known later, a live node's), naming the line and the word: it is the
limit the node refuses a cmd_force or excitation beyond.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

from ballscrew_ros.errors import BallscrewError
from ballscrew_ros.operating_point import Load, axial_load, checked_hz
from ballscrew_ros.schema import check_number

AXIS_LETTERS = "XYZABCUVW"
MM, INCH = 1e-3, 25.4e-3  # m per program unit
RAPID, FEED, DWELL = "rapid", "feed", "dwell"


class ProgramError(BallscrewError, ValueError):
    """A program that cannot run; the text names the line and the word."""


@dataclass(frozen=True)
class Block:
    """A block that takes time: a rapid or feed move to ``target`` [m of travel from program
    zero] at ``feed`` [m/s, None = rapid], or a dwell of ``dwell`` [s]; with its load (z only)."""

    line: int
    kind: str
    target: float
    feed: float | None
    dwell: float
    load: Load
    text: str


@dataclass(frozen=True)
class LoadWord:
    """One ``KEY=value`` word of a LOAD comment, where it was written (line, text), the value
    as written (N, or Hz for FREQ)."""

    line: int
    key: str
    value: float


@dataclass
class Program:
    blocks: list[Block] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    load_words: list[LoadWord] = field(default_factory=list)


def check_loads(program: Program, max_force: float) -> None:
    """ProgramError naming the line and word of the first LOAD force or amplitude whose size
    exceeds ``max_force`` [N] (the axis' limits.max_force, per component as the node checks
    cmd_force and excitation.amplitude)."""
    for w in program.load_words:
        if w.key in ("Z", "AZ") and abs(w.value) > max_force:
            raise ProgramError(
                f"line {w.line}: LOAD {w.key}={w.value:g}: {abs(w.value):g} N "
                f"exceeds limits.max_force = {max_force:g} N"
            )


def scaled(program: Program, factor: float) -> Program:
    """Every travel and dwell times ``factor`` (feeds and loads kept): a shorter run of the
    same program (the demo's --quick)."""
    blocks = [
        Block(b.line, b.kind, b.target * factor, b.feed, b.dwell * factor, b.load, b.text)
        for b in program.blocks
    ]
    return Program(blocks, list(program.warnings), list(program.load_words))


_WORD = re.compile(r"([A-Za-z])\s*([-+]?(?:\d+\.?\d*|\.\d+))", re.ASCII)  # 0-9 only, as a CNC reads
#: the Load field whose z component (or ω) each LOAD key sets
_LOAD_KEYS = {"Z": "force", "AZ": "amplitude", "FREQ": "omega"}


def _load_comment(text: str, line: int, load: Load, words: list[LoadWord]) -> Load:
    """The load after a ``LOAD`` comment (other comments leave it); its words are appended to
    ``words``."""
    head, *items = text.split() or [""]
    if head.upper() != "LOAD":  # (LOADING FIXTURE) is an operator's note
        return load
    for item in items:
        key, _, value = item.partition("=")
        word = key.upper()
        name = _LOAD_KEYS.get(word)
        if name is None:
            raise ProgramError(
                f"line {line}: LOAD comment word {item!r}: expected Z=<N>, AZ=<N> or FREQ=<Hz>"
            )
        where = f"line {line}: LOAD {word}"
        number = (
            checked_hz(where, value, ProgramError, parse_text=True)
            if name == "omega"
            else axial_load(where, name, value, ProgramError, parse_text=True)
        )
        load = load.with_axial(name, number)
        words.append(LoadWord(line, word, load.frequency_hz if name == "omega" else number))
    return load


def _strip_comments(raw: str, line: int) -> tuple[str, list[str]]:
    """The code of a line without comments, and the comments' texts."""
    code: list[str] = []
    comments: list[str] = []
    current: list[str] = []
    depth = 0
    for i, ch in enumerate(raw):
        if depth == 0 and ch == ";":
            comments.append(raw[i + 1 :])
            break
        if ch == "(":
            if depth:
                raise ProgramError(f"line {line}: nested '(' in a comment")
            depth, current = 1, []
        elif ch == ")" and depth:
            depth = 0
            comments.append("".join(current))
        elif depth:
            current.append(ch)
        else:
            code.append(ch)
    if depth:
        raise ProgramError(f"line {line}: comment '(' is not closed")
    return "".join(code), comments


#: the G words of one modal group: a block may give at most one of each group
_MODAL_GROUPS: dict[float, str] = {
    0: "motion",
    1: "motion",
    4: "dwell",
    20: "units",
    21: "units",
    90: "distance mode",
    91: "distance mode",
}


def _refuse_repeats(words: list[tuple[str, float]], line: int) -> None:
    """ProgramError for an address given twice in a block (G words: twice in a modal group;
    M and N may repeat, as their meaning does not depend on which one wins)."""
    seen: dict[str, str] = {}
    for letter, value in words:
        if letter in "MN":
            continue
        slot = f"G {_MODAL_GROUPS.get(value, value)}" if letter == "G" else letter
        word = f"{letter}{value:g}"
        if slot in seen:
            what = (
                f"two G words of the {slot[2:]} group" if letter == "G" else f"two {letter} words"
            )
            raise ProgramError(f"line {line}: {what} in one block ({seen[slot]!r} and {word!r})")
        seen[slot] = word


def parse(text: str, axis_letter: str = "Z", max_force: float | None = None) -> Program:
    """The blocks of a program; ProgramError names the line and word that cannot run (with
    ``max_force`` [N]: also a LOAD beyond it, see check_loads), or says that no block takes
    time (an empty file, or one for other axes)."""
    axis = axis_letter.upper()
    if len(axis) != 1 or axis not in AXIS_LETTERS:
        raise ProgramError(f"--axis-letter {axis_letter!r} is not one of {AXIS_LETTERS}")
    program = Program()
    unit, absolute, motion = MM, True, None
    feed: float | None = None  # m/s
    position, load, ended = 0.0, Load(), False
    ignored = False
    for line, raw in enumerate(text.splitlines(), start=1):
        code, comments = _strip_comments(raw, line)
        for c in comments:
            load = _load_comment(c, line, load, program.load_words)
        code = code.strip()
        if not code or code == "%":
            continue
        if ended:
            raise ProgramError(f"line {line}: {code!r} after the program's end (M2/M30)")
        rest = _WORD.sub(" ", code).strip()
        if rest:
            raise ProgramError(f"line {line}: cannot read {rest.split()[0]!r}")
        words = [(m.group(1).upper(), float(m.group(2))) for m in _WORD.finditer(code)]
        _refuse_repeats(words, line)
        target: float | None = None
        dwell: float | None = None
        p_word: float | None = None
        new_motion = None
        # the G words first: as on a CNC, a block's units and modes hold for all its words,
        # wherever they stand in it (Z1 G20 is an inch)
        for value in (v for letter, v in words if letter == "G"):
            if value in (0, 1):
                new_motion = RAPID if value == 0 else FEED
            elif value == 4:
                dwell = math.nan  # P follows
            elif value in (20, 21):
                unit = INCH if value == 20 else MM
            elif value in (90, 91):
                absolute = value == 90
            else:
                raise ProgramError(f"line {line}: unsupported word 'G{value:g}'")
        for letter, value in words:
            word = f"{letter}{value:g}"
            if letter in "GN":
                continue
            if letter == "M":
                if value == 0:
                    continue
                if value in (2, 30):
                    ended = True
                else:
                    raise ProgramError(f"line {line}: unsupported word {word!r}")
            elif letter == "F":
                feed = (
                    check_number(
                        f"line {line}: feed F", value, 0.0, lo_open=True, error=ProgramError
                    )
                    * unit
                    / 60.0
                )
            elif letter == "P":
                p_word = value
            elif letter == axis:
                target = value * unit
            elif letter in AXIS_LETTERS:
                if not ignored:
                    ignored = True
                    program.warnings.append(
                        f"line {line}: axis word {word!r} ignored (only "
                        f"{axis} is driven), and every other axis word"
                    )
            else:
                raise ProgramError(f"line {line}: unsupported word {word!r}")
        motion = new_motion or motion  # modal: a G0/G1 beside G4 holds for the next blocks
        if dwell is not None:
            if p_word is None:
                raise ProgramError(f"line {line}: G4 needs P<seconds ≥ 0>")
            check_number(f"line {line}: G4 P", p_word, 0.0, unit="s", error=ProgramError)
            if target is not None:
                raise ProgramError(f"line {line}: G4 with an axis word")
            program.blocks.append(Block(line, DWELL, position, None, p_word, load, code))
            continue
        if p_word is not None:
            raise ProgramError(f"line {line}: word 'P{p_word:g}' without G4")
        if target is None:
            continue
        if motion is None:
            raise ProgramError(f"line {line}: axis word with no G0/G1 in force")
        if motion == FEED and feed is None:
            raise ProgramError(f"line {line}: G1 with no feed rate (F) in force")
        position = target if absolute else position + target
        program.blocks.append(
            Block(line, motion, position, feed if motion == FEED else None, 0.0, load, code)
        )
    if not program.blocks:
        other = " (its axis words drive other axes: --axis-letter?)" if ignored else ""
        raise ProgramError(f"no block moves the {axis} axis or dwells: nothing to run{other}")
    if max_force is not None:
        check_loads(program, max_force)
    return program
