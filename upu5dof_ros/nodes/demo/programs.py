"""The shipped CAM programs (docs/programs/, installed under share/upu5dof_ros/programs/ by setup.py's data_files)
and the lookup of a program argument: a file, or a shipped program's name. No rclpy here: upu5dof_launch refuses an
unreadable --machine program with it before it starts anything."""
from __future__ import annotations

from pathlib import Path

from ...config import params_file_candidates
from ...core.machining.program import Program, ProgramError, read_program

DEFAULT_PROGRAM = "cone_frustum"
#: Where the shipped programs are, under each place a msg_config/ may be (config.params_file_candidates): the
#: checkout's docs/programs/, the installed share/upu5dof_ros/programs/.
PROGRAM_DIRS = ("docs/programs", "programs")


def program_path(name: str) -> Path:
    """The file of a program argument: an existing file (or any path with a folder), else a shipped program of that
    name (with or without .apt); ProgramError naming the shipped ones when there is neither."""
    p = Path(name)
    if p.is_file() or p.parent != Path("."):
        return p
    roots = [c.parent.parent for c in params_file_candidates()]
    for root in roots:
        for sub in PROGRAM_DIRS:
            for file in (name, f"{name}.apt"):
                if (root / sub / file).is_file():
                    return root / sub / file
    shipped = sorted({f.stem for r in roots for s in PROGRAM_DIRS if (r / s).is_dir() for f in (r / s).glob("*.apt")})
    raise ProgramError(f"no program file {name!r}, and no shipped program of that name (shipped: "
                       f"{', '.join(shipped) or 'none found'})")


def read_named_program(name: str) -> Program:
    """program_path and core.machining.program.read_program: ProgramError with the line when unreadable."""
    return read_program(program_path(name))
