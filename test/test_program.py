"""The CAM program reader (core.machining.program): every APT CL statement, units, continuation lines, the work
plane, the CSV form, and each bad line refused with its line number. Expected values are written by hand."""
import math

import numpy as np
import pytest

from upu5dof_ros.core.machining.program import INCH, ProgramError, read_apt, read_csv, read_program

pytestmark = pytest.mark.core


def test_goto_fedrat_rapid_units_and_comments():
    prog = read_apt("""PARTNO/TEST $$ a comment
UNITS/MM
MULTAX
RAPID
GOTO/10,20,30,0,0,1
FEDRAT/600,MMPM
GOTO/11,20,30 $$ keeps the axis
GOTO/11,21,30,0.6,0,0.8
FEDRAT/12,IPM
GOTO/12,21,30
FINI
""")
    assert np.allclose(prog.points, [[0.010, 0.020, 0.030], [0.011, 0.020, 0.030], [0.011, 0.021, 0.030],
                                     [0.012, 0.021, 0.030]])
    assert np.allclose(prog.axes, [[0, 0, 1], [0, 0, 1], [0.6, 0, 0.8], [0.6, 0, 0.8]])
    assert prog.rapid.tolist() == [True, False, False, False]
    assert math.isinf(prog.feed[0])
    assert np.allclose(prog.feed[1:], [0.01, 0.01, 12 * INCH / 60])           # 600 mm/min = 0.01 m/s
    assert prog.lines.tolist() == [5, 7, 8, 10]
    assert len(prog.warnings) == 1 and "PARTNO" in prog.warnings[0] and "FINI" in prog.warnings[0]
    assert prog.length == pytest.approx(0.003)


def test_inches_continuation_and_feed_per_revolution():
    prog = read_apt("UNITS/INCHES\nSPINDL/1000,RPM,CLW\nGOTO/1,2,$\n3\nFEDRAT/0.01,IPR\nGOTO/2,2,3\n")
    assert np.allclose(prog.points, np.array([[1, 2, 3], [2, 2, 3]]) * INCH)
    assert prog.lines.tolist() == [3, 6]                   # a continued statement counts from its first line
    assert prog.feed[1] == pytest.approx(0.01 * INCH * 1000 / 60)


def test_godlta_from_and_the_work_plane():
    # MSYS: origin (100, 0, 0) mm, x axis = base y, y axis = -base x (a quarter turn about z)
    prog = read_apt("FROM/0,0,50\nMSYS/100,0,0,0,1,0,-1,0,0\nFEDRAT/60\nGOTO/10,0,0,1,0,0\nGODLTA/0,5,0\n"
                    "MCS/OFF\nGOTO/0,0,0\n")
    assert np.allclose(prog.points, [[0, 0, 0.05], [0.1, 0.01, 0], [0.095, 0.01, 0], [0, 0, 0]])
    assert np.allclose(prog.axes[1], [0, 1, 0])             # (1, 0, 0) in the plane is base +y
    assert np.allclose(prog.axes[3], [0, 1, 0])             # kept (an axis is not moved back by MCS/OFF)
    twelve = read_apt("MCS/0,-1,0,0.1,1,0,0,0,0,0,1,0\nFEDRAT/60\nGOTO/0,0,0\nGOTO/1,0,0\n")
    assert np.allclose(twelve.points, [[0.0001, 0, 0], [0.0001, 0.001, 0]])


def test_csv_rows_in_metres_and_metres_per_second():
    prog = read_csv("x,y,z,i,j,k,feed\n0,0,0,0,0,1,0\n0.01,0,0,0,0,1,0.02\n0.01,0.01,0,0,0.6,0.8,0.02\n")
    assert prog.rapid.tolist() == [True, False, False]
    assert np.allclose(prog.feed[1:], 0.02) and np.allclose(prog.axes[2], [0, 0.6, 0.8])


@pytest.mark.parametrize("text, line, match", [
    ("GOTO/0,0,0\nFEDRAT/60\nGOTO/1,0,0,0,0,0\n", 3, "zero"),
    ("GOTO/0,0,0\nFEDRAT/60\nGOTO/nan,0,0\n", 3, "finite"),
    ("UNITS/FEET\n", 1, "unknown unit"),
    ("GOTO/0,0,0\nFEDRAT/60\nCIRCLE/0,0,0,0,0,1,5\n", 3, "does not interpolate"),
    ("GOTO/0,0,0\nGOFWD/PS\n", 2, "does not interpolate"),
    ("GOTO/0,0,0\nGOTO/1,0,0\n", 2, "before any FEDRAT"),
    ("FEDRAT/0\n", 1, "> 0"),
    ("FEDRAT/0.1,MMPR\n", 1, "SPINDL"),
    ("MULTAX/OFF\nGOTO/0,0,0,0,0,1\n", 2, "MULTAX/OFF"),
    ("GOTO/0,0\n", 1, "x,y,z"),
    ("GOTO/0,0,0\nFEDRAT/60\nGOTO/1,0,0,0,0,2\n", 3, "not a unit vector"),
    ("MSYS/0,0,0,1,0,0,1,0,0\n", 1, "orthonormal"),
    ("GOTO/a,0,0\n", 1, "not a number"),
])
def test_bad_lines_are_refused_with_their_line_number(text, line, match):
    with pytest.raises(ProgramError, match=match) as info:
        read_apt(text, "part.apt")
    assert info.value.line == line and str(info.value).startswith(f"part.apt:{line}: ")


def test_empty_and_single_point_programs(tmp_path):
    with pytest.raises(ProgramError, match="no motion"):
        read_apt("PARTNO/EMPTY\n$$ nothing\n")
    with pytest.raises(ProgramError, match="single point"):
        read_apt("GOTO/0,0,0\n")
    with pytest.raises(ProgramError, match="cannot read"):
        read_program(tmp_path / "missing.apt")
    f = tmp_path / "p.csv"
    f.write_text("0,0,0,0,0,1\n0,0,0.1,0,0,1,0.01\n")
    assert len(read_program(f)) == 2
    with pytest.raises(ProgramError, match="zero"):
        read_csv("0,0,0,0,0,0,0.1\n0,0,1,0,0,1,0.1\n", "p.csv")
