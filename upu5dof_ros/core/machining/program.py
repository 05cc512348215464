"""CAM programs: APT CL text (the neutral output of CAM post-processors) and a CSV of tool points, read into one
typed Program in the part frame and SI units, every point with the line it came from.

APT CL, as read here:
- `GOTO/x,y,z[,i,j,k]`: a move to the point with the tool axis (i, j, k) (from the tip toward the spindle); a GOTO
  without i, j, k keeps the last axis (at the start: the part's +z). `GODLTA/dx,dy,dz` moves by a step. `FROM/x,y,z
  [,i,j,k]` sets the start point.
- `FEDRAT/f[,MMPM|IPM|MMPR|IPR]`: the feed (per minute, or per revolution of the spindle: needs `SPINDL/rpm`);
  without a unit, per minute in the program's units. `RAPID`: the next move is a rapid (no feed cap).
- `UNITS/MM|INCHES` (default MM); `MULTAX[/ON|OFF]` (under OFF a GOTO carries x, y, z only).
- `MSYS/x0,y0,z0,xi,xj,xk,yi,yj,yk` or `MCS/` with the same nine numbers, or twelve (a 3x4 matrix [R | t] by rows):
  the work plane, applied to the points and axes that follow (part = R program + t). `MCS/OFF` (or `MSYS/OFF`)
  ends it.
- `$$` starts a comment; a `$` at a line's end continues the statement on the next line.
- Statements that do not move the tool (PARTNO, PPRINT, MACHIN, MODE, LOADTL, SPINDL, COOLNT, CUTTER, CUTCOM, TLAXIS,
  END, FINI, ...) are accepted, and one warning names them. A motion statement that is not interpolated here
  (CIRCLE, GOFWD, GOLFT, ...) is refused with its line number.

CSV: columns x y z i j k feed, in metres and m/s (a header line of names is allowed; feed 0 or empty: a rapid).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import List, Optional, Tuple

import numpy as np
from numpy.typing import NDArray

from ..errors import Upu5dofError
from ..rotations import is_unit
from ..tool import AXIS_NORM_TOLERANCE

INCH = 0.0254
#: Statements that never move the tool: accepted, and named once in a warning.
NON_MOTION = ("PARTNO", "PPRINT", "MACHIN", "MODE", "LOADTL", "SPINDL", "COOLNT", "CUTTER", "CUTCOM", "TLAXIS",
              "END", "FINI", "INSERT", "OPSKIP", "SELCTL", "TOOLNO", "TURRET", "CLEARP", "AUTOPS", "DISPLY",
              "OPSTOP", "STOP", "DELAY", "PREFUN", "AUXFUN", "CYCLE", "TRANS", "ORIGIN", "INTOL", "OUTTOL", "TOLER",
              "OFSTNO", "CALSUB", "PPFUN", "PITCH", "SEQNO", "HEAD", "MCHTOL", "TMARK", "REWIND", "OPNAME")
#: Motion statements this reader does not interpolate: refused with the line.
NOT_INTERPOLATED = ("CIRCLE", "GOFWD", "GOLFT", "GORGT", "GOBACK", "GOUP", "GODOWN", "GOHOME", "INDIRV", "INDIRP",
                    "PSIS", "GO", "ARCSLP", "CYCLE/ON", "ARC", "MOVARC", "GOCLER")
AXIS_ZERO = 1e-9                       # an i, j, k shorter than this is no direction


class ProgramError(Upu5dofError):
    """A program that cannot be read: `line` is its 1-based line number (None for the file as a whole)."""

    def __init__(self, reason: str, line: Optional[int] = None, source: str = "") -> None:
        self.reason, self.line = reason, line
        where = f"{source}:" if source else ""
        where += f"{line}: " if line is not None else (" " if source else "")
        super().__init__(f"{where}{reason}")


@dataclass(frozen=True)
class Program:
    """A tool path: points (n, 3) in metres and unit axes (n, 3) in the part frame, the feed (n,) in m/s of the
    move that ends at each point (inf for a rapid; the first point's is that of its own FEDRAT state), whether that
    move is a rapid (n,), and the program's line of each point (n,). warnings: what was read but ignored."""

    points: NDArray[np.float64]
    axes: NDArray[np.float64]
    feed: NDArray[np.float64]
    rapid: NDArray[np.bool_]
    lines: NDArray[np.int64]
    warnings: Tuple[str, ...] = field(default=())
    source: str = ""

    def __len__(self) -> int:
        return len(self.points)

    @property
    def length(self) -> float:
        """The programmed tip path's length (m): the sum of the straight moves."""
        return float(np.sum(np.linalg.norm(np.diff(self.points, axis=0), axis=1)))


def _statements(text: str):
    """(first line number, statement text) of APT CL text: comments dropped, '$' continuations joined."""
    pending, start = "", None
    for k, raw in enumerate(text.splitlines(), 1):
        line = raw.split("$$", 1)[0].rstrip()
        if not line.strip() and not pending:
            continue
        if start is None:
            start = k
        if line.endswith("$"):
            pending += line[:-1] + " "
            continue
        yield start, (pending + line).strip()
        pending, start = "", None
    if pending.strip():
        yield start, pending.strip()


def _numbers(args: List[str], line: int, word: str, src: str) -> List[float]:
    out = []
    for a in args:
        try:
            x = float(a)
        except ValueError:
            raise ProgramError(f"{word}: {a!r} is not a number", line, src) from None
        if not math.isfinite(x):
            raise ProgramError(f"{word}: {a} is not a finite number", line, src)
        out.append(x)
    return out


class _Reader:
    """The APT CL state machine: units, feed, rapid, axis, work plane, and the points read so far."""

    def __init__(self, source: str) -> None:
        self.src = source
        self.scale, self.units = 1e-3, "MM"
        self.feed: Optional[float] = None          # m/s
        self.rpm: Optional[float] = None
        self.rapid_next = False
        self.multax: Optional[bool] = None
        self.axis = np.array([0.0, 0.0, 1.0])
        self.R, self.t = np.eye(3), np.zeros(3)
        self.last: Optional[NDArray[np.float64]] = None
        self.rows: List[Tuple[NDArray[np.float64], NDArray[np.float64], float, bool, int]] = []
        self.ignored: List[str] = []

    def statement(self, line: int, text: str) -> None:
        word, _, rest = text.partition("/")
        word = word.strip().upper()
        args = [a.strip() for a in rest.split(",")] if rest.strip() else []
        if not word:
            raise ProgramError(f"no statement word in {text!r}", line, self.src)
        handler = getattr(self, "do_" + word, None)
        if handler is not None:
            handler(line, args)
        elif word in NOT_INTERPOLATED or word.startswith("GO"):
            raise ProgramError(f"{word}/ is a motion statement this reader does not interpolate (only GOTO, "
                               "GODLTA and FROM moves)", line, self.src)
        else:
            if word not in self.ignored:
                self.ignored.append(word)
            if word == "SPINDL":
                self._spindle(line, args)

    def _spindle(self, line: int, args: List[str]) -> None:
        for a in args:
            try:
                self.rpm = abs(float(a))
                return
            except ValueError:
                continue

    def do_UNITS(self, line: int, args: List[str]) -> None:
        unit = (args[0] if args else "").upper()
        if unit not in ("MM", "INCHES", "INCH"):
            raise ProgramError(f"UNITS/{unit}: unknown unit (MM or INCHES)", line, self.src)
        self.scale, self.units = (1e-3, "MM") if unit == "MM" else (INCH, "INCHES")

    def do_MULTAX(self, line: int, args: List[str]) -> None:
        mode = (args[0] if args else "ON").upper()
        if mode not in ("ON", "OFF"):
            raise ProgramError(f"MULTAX/{mode}: ON or OFF", line, self.src)
        self.multax = mode == "ON"

    def do_RAPID(self, line: int, args: List[str]) -> None:
        self.rapid_next = True

    def do_FEDRAT(self, line: int, args: List[str]) -> None:
        words = [a.upper() for a in args]
        unit = next((w for w in words if w in ("MMPM", "IPM", "MMPR", "IPR")), None)
        nums = _numbers([a for a in args if a.upper() not in ("MMPM", "IPM", "MMPR", "IPR")], line, "FEDRAT",
                        self.src)
        if len(nums) != 1:
            raise ProgramError(f"FEDRAT/ takes one feed and an optional unit, got {args}", line, self.src)
        f = nums[0]
        if not f > 0.0:
            raise ProgramError(f"FEDRAT/{f:g}: the feed must be > 0", line, self.src)
        if unit is None:
            unit = "MMPM" if self.units == "MM" else "IPM"
        if unit in ("MMPR", "IPR"):
            if not self.rpm:
                raise ProgramError(f"FEDRAT/{f:g},{unit}: a feed per revolution needs SPINDL/rpm first", line,
                                   self.src)
            per_rev = f * (1e-3 if unit == "MMPR" else INCH)
            self.feed = per_rev * self.rpm / 60.0
        else:
            self.feed = f * (1e-3 if unit == "MMPM" else INCH) / 60.0

    def _frame(self, line: int, args: List[str], word: str) -> None:
        if [a.upper() for a in args] == ["OFF"]:
            self.R, self.t = np.eye(3), np.zeros(3)
            return
        v = _numbers(args, line, word, self.src)
        if len(v) == 9:
            t, x, y = np.array(v[0:3]) * self.scale, np.array(v[3:6]), np.array(v[6:9])
        elif len(v) == 12:
            M = np.array(v).reshape(3, 4)
            t, x, y = M[:, 3] * self.scale, M[:, 0], M[:, 1]
        else:
            raise ProgramError(f"{word}/ takes 9 numbers (origin, x axis, y axis) or 12 (a 3x4 matrix), got "
                               f"{len(v)}", line, self.src)
        if not (abs(np.linalg.norm(x) - 1) < 1e-6 and abs(np.linalg.norm(y) - 1) < 1e-6 and abs(x @ y) < 1e-6):
            raise ProgramError(f"{word}/: the x and y axes must be orthonormal", line, self.src)
        self.R, self.t = np.column_stack([x, y, np.cross(x, y)]), t

    def do_MCS(self, line: int, args: List[str]) -> None:
        self._frame(line, args, "MCS")

    def do_MSYS(self, line: int, args: List[str]) -> None:
        self._frame(line, args, "MSYS")

    def _axis(self, ijk: List[float], line: int, word: str) -> NDArray[np.float64]:
        n = np.array(ijk)
        norm = float(np.linalg.norm(n))
        if not norm > AXIS_ZERO:
            raise ProgramError(f"{word}: the tool axis (i, j, k) = {ijk} is zero", line, self.src)
        if not is_unit(norm, max(AXIS_NORM_TOLERANCE, 1e-4)):
            raise ProgramError(f"{word}: the tool axis (i, j, k) = {ijk} is not a unit vector (norm {norm:.6g})",
                               line, self.src)
        return self.R @ (n / norm)

    def _move(self, line: int, point: NDArray[np.float64], axis: Optional[NDArray[np.float64]]) -> None:
        if axis is not None:
            self.axis = axis
        rapid = self.rapid_next
        if not rapid and self.feed is None and self.rows:
            raise ProgramError("a feed move before any FEDRAT/ (or RAPID)", line, self.src)
        self.rows.append((point, self.axis.copy(), math.inf if rapid else (self.feed or math.inf), rapid, line))
        self.last = point
        self.rapid_next = False

    def do_GOTO(self, line: int, args: List[str]) -> None:
        v = _numbers(args, line, "GOTO", self.src)
        if len(v) not in (3, 6):
            raise ProgramError(f"GOTO/ takes x,y,z or x,y,z,i,j,k, got {len(v)} numbers", line, self.src)
        if len(v) == 6 and self.multax is False:
            raise ProgramError("GOTO/ with i,j,k under MULTAX/OFF", line, self.src)
        point = self.R @ (np.array(v[0:3]) * self.scale) + self.t
        self._move(line, point, self._axis(v[3:6], line, "GOTO") if len(v) == 6 else None)

    def do_FROM(self, line: int, args: List[str]) -> None:
        if self.rows:
            raise ProgramError("FROM/ after the first move", line, self.src)
        self.rapid_next = True
        self.do_GOTO(line, args)

    def do_GODLTA(self, line: int, args: List[str]) -> None:
        v = _numbers(args, line, "GODLTA", self.src)
        if len(v) != 3 or self.last is None:
            raise ProgramError("GODLTA/ takes dx,dy,dz after a first point", line, self.src)
        self._move(line, self.last + self.R @ (np.array(v) * self.scale), None)


def _program(rows, warnings: List[str], source: str) -> Program:
    if not rows:
        raise ProgramError("the program has no motion (no GOTO)", None, source)
    if len(rows) < 2:
        raise ProgramError("the program has a single point: nothing to move along", rows[0][4], source)
    pts, axes, feed, rapid, lines = (np.array([r[k] for r in rows]) for k in range(5))
    return Program(points=pts.astype(float), axes=axes.astype(float), feed=feed.astype(float),
                   rapid=rapid.astype(bool), lines=lines.astype(np.int64), warnings=tuple(warnings), source=source)


def read_apt(text: str, source: str = "") -> Program:
    """The Program of APT CL text (ProgramError with the line number when a statement cannot be read)."""
    reader = _Reader(source)
    for line, statement in _statements(text):
        reader.statement(line, statement)
    warnings = ([f"ignored (they do not move the tool): {', '.join(reader.ignored)}"] if reader.ignored else [])
    return _program(reader.rows, warnings, source)


def read_csv(text: str, source: str = "") -> Program:
    """The Program of a CSV of x y z i j k feed (m, unit axis, m/s; feed 0 or empty: a rapid)."""
    rows = []
    for k, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        cells = [c.strip() for c in re.split(r"[,;\t ]+", line) if c.strip() != ""]
        if not rows and cells and not re.match(r"^[-+.\d]", cells[0]):
            continue                                            # the header
        if len(cells) not in (6, 7):
            raise ProgramError(f"a row needs x y z i j k [feed], got {len(cells)} values", k, source)
        v = _numbers(cells, k, "row", source)
        n = np.array(v[3:6])
        norm = float(np.linalg.norm(n))
        if not norm > AXIS_ZERO:
            raise ProgramError(f"the tool axis (i, j, k) = {v[3:6]} is zero", k, source)
        if not is_unit(norm, max(AXIS_NORM_TOLERANCE, 1e-4)):
            raise ProgramError(f"the tool axis (i, j, k) = {v[3:6]} is not a unit vector (norm {norm:.6g})", k,
                               source)
        f = v[6] if len(v) == 7 else 0.0
        if f < 0.0:
            raise ProgramError(f"the feed {f:g} m/s is negative", k, source)
        rows.append((np.array(v[0:3]), n / norm, f if f > 0.0 else math.inf, not f > 0.0, k))
    return _program(rows, [], source)


def read_program(path: str | Path) -> Program:
    """A program file: CSV by its .csv suffix, APT CL otherwise (ProgramError when unreadable)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8", errors="strict")
    except (OSError, UnicodeDecodeError) as exc:
        raise ProgramError(f"cannot read the program: {exc}", None, str(p)) from None
    return read_csv(text, str(p)) if p.suffix.lower() == ".csv" else read_apt(text, str(p))
