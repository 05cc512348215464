"""The kernel buffers, declared once (core.kernels.layout, core.kernels.buffer): every buffer's fields follow each
other from 0 without gaps or overlaps, its size is the sum of their widths, each field has its module-level
offset PREFIX_FIELD (what the compiled kernels read) with the same value, and the numbers are the ones the kernels
and the typed results were written against (pinned below: a changed number is a changed layout, on purpose or
not). Also the typed views (buffer.View) and the calibrated motion kernel's named status codes."""
import numpy as np
import pytest

from upu5dof_ros.core.calibration.model import CalibratedModel
from upu5dof_ros.core.calibration.parameters import SIZE
from upu5dof_ros.core.geometry import Geometry
from upu5dof_ros.core.kernels import buffer, layout
from upu5dof_ros.core.kernels import calibrated_motion as motion_kernel
from upu5dof_ros.core.kernels import clearance as kc
from upu5dof_ros.core.kernels.clearance import BODY, OUT, WORK
from upu5dof_ros.core.solve import solve_inverse

pytestmark = pytest.mark.core

#: The offsets as the kernels were written against them (before the declarations made them).
PINNED = {
    "G": dict(BASE_RADIUS=0, PLATFORM_RADIUS=1, BASE_SIDE=2, PLATFORM_SIDE=3, A=4, M=13),
    "D": dict(GRAVITY=0, P_MASS=3, P_COM=4, P_INERTIA=7, L_MASS=13, L_COM=14, L_IT=15, L_IA=16, U_MASS=17, U_COM=18,
              U_IT=19, U_IA=20, ON=21, SIZE=22),
    "DS": dict(M=0, MC=25, H=30, G=36, SIZE=42),
    "CI": dict(Q=0, V=5, A=11, W=17, PROJECT=23, ACCEL_GIVEN=24, TWIST_TOL=25, ACCEL_TOL=26, POS=27, QUAT=30,
               FROM_POSE=34, POSE_TOL=35, LIMITS=36, CHECK_LIMITS=44, MASS=45, SIZE=67),
    "CX": dict(STATUS=0, TWIST_RES=1, ACCEL_RES=2, TWIST_PROJECTED=3, ACCEL_PROJECTED=4, DET=5, RATIO=6, COND=7,
               R=8, O=17, E=20, A=29, LEGS=38, DELTA=41, LINE=50, J=59, V=95, ACC=101, RATES=107, AIN=112, EFF=118,
               ACT=124, CWRENCH=129, Q=135, POSE_RES=140, POSE_PROJECTED=141, INSIDE=142, STATIC=143, GRAVITY=149,
               INERTIAL=155, SIZE=161),
    "FM": dict(STATUS=0, COND=1, DET=2, POS=3, TWIST=6, ACCEL=12, SIZE=18),
    "FIN": dict(ACT=0, RATES=5, ACCELS=10, PREV=15, HAS_RATES=20, HAS_ACCELS=21, LIMITS=22, SIZE=30),
    "FX": dict(VALID=0, STATUS=1, COUNT=2, BEST=3, JUMP=4, MODES=5, UPRIGHT=35, MOTION=41, QUAT=59, INSIDE=63,
               SIZE=64),
    "SP": dict(KP=0, KD=5, MAX=10, LO=15, HI=20, H=25, MAX_COND=26, SIZE=27),
    "SC": dict(POS=0, VEL=5, EFF=10, SIZE=15),
    "SO": dict(STATUS=0, STEPS=1, EFFORT=2, CONTACT=7, COND=12, SIZE=13),
    "CAL": dict(AXES=0, POINTS=15, HOME_R=30, HOME_T=39, BASE_BALLS=42, HOME_BALLS=48, OFFSETS=54, SIZE=59),
    "CF": dict(THETA=0, POS=2, QUAT=5, UPRIGHT=9, SIZE=10),
    "EQ": dict(ACT=0, POS=5, QUAT=8, Q=12, NOM_POS=17, NOM_QUAT=20, RES_POS=24, RES_ROT=25, THETA=26, ITERATIONS=28,
               CLOSURE=29, CODE=30, SIZE=31),
}
#: The clearance kernel's offsets, likewise (kernels.clearance: BODY, WORK, OUT).
PINNED_CLEARANCE = {
    "B_CYL_R": 0, "B_CYL_L": 3, "B_ROD_R": 6, "B_ROD_L": 9, "B_PLAT_T": 12, "B_BASE_T": 13, "B_TOOL_O": 14,
    "B_TOOL_AX": 17, "B_TOOL_L": 20, "B_TOOL_R": 21, "B_SPIN_L": 22, "B_SPIN_R": 23, "B_WP_P": 24, "B_WP_R": 27,
    "B_WP_H": 36, "BODY_SIZE": 39, "W_SEG": 0, "W_RAD": 66, "W_TRI": 77, "W_BOX_C": 95, "W_BOX_R": 98, "W_BOX_H": 107,
    "W_PLANE": 110, "W_ROT": 118, "W_ORIGIN": 127, "W_SCRATCH": 130, "WORK_SIZE": 162, "OUT_DISTANCE": 0,
    "OUT_PAIR": 1, "OUT_P1": 2, "OUT_P2": 5, "OUT_SIZE": 8,
}
#: Status codes and other module-level integers that share a buffer's prefix but are not its offsets.
NOT_OFFSETS = {"CAL_ALPHA", "CAL_THETA2", "CAL_R2", "CAL_THETA3", "CAL_LAMBDA"}


def all_buffers():
    return list(layout.BUFFERS) + [BODY, WORK, OUT]


@pytest.mark.parametrize("buf", all_buffers(), ids=lambda b: b.prefix)
def test_fields_follow_each_other_without_gaps_or_overlaps(buf):
    at = 0
    for f in buf.fields.values():
        assert f.offset == at, f"{buf.prefix}_{f.name} starts at {f.offset}, the previous field ends at {at}"
        assert f.width == int(np.prod(f.shape)) >= 1
        at += f.width
    assert buf.size == at == sum(f.width for f in buf.fields.values())


@pytest.mark.parametrize("buf", layout.BUFFERS, ids=lambda b: b.prefix)
def test_module_offsets_are_the_declared_ones(buf):
    """Every field's PREFIX_FIELD in layout is its declared offset (a Python int: numba freezes it), PREFIX_SIZE
    the size, and no other integer of layout claims the prefix."""
    names = buf.constants()
    for name, value in names.items():
        got = getattr(layout, name)
        assert type(got) is int and got == value, name
    claimed = {k for k, v in vars(layout).items() if k.startswith(buf.prefix + "_") and type(v) is int}
    codes = {k for k in claimed if k not in names and k not in NOT_OFFSETS}
    assert not codes, f"integers with the prefix {buf.prefix}_ that are not its fields: {sorted(codes)}"


def test_the_numbers_are_the_pinned_ones():
    got = {b.prefix: {**{f.name: f.offset for f in b.fields.values()}, **({"SIZE": b.size} if "SIZE" in
                                                                          PINNED.get(b.prefix, {}) else {})}
           for b in layout.BUFFERS if b.prefix in PINNED}
    assert got == PINNED


def test_the_clearance_numbers_are_the_pinned_ones():
    got = {name: getattr(kc, name) for name in PINNED_CLEARANCE}
    assert got == PINNED_CLEARANCE
    assert all(type(v) is int for v in got.values())
    assert kc.BODY_AT == {f.name: (f.offset, f.stop) for f in BODY.fields.values()}


def test_nested_buffers_have_the_inner_buffer_s_width():
    assert layout.CI["MASS"].width == layout.D_SIZE
    assert layout.FX["MOTION"].width == layout.FM_SIZE
    assert layout.CI["LIMITS"].width == layout.FIN["LIMITS"].width == 8


def test_a_declaration_refuses_a_repeated_field_a_bad_shape_and_a_late_field():
    b = buffer.Buffer("T", "test")
    b.field("A", 2, "a")
    with pytest.raises(ValueError, match="twice"):
        b.field("A", 1, "again")
    with pytest.raises(ValueError, match="positive integers"):
        b.field("B", (3, 0), "empty")
    with pytest.raises(ValueError, match="not closed"):
        b.size
    assert b.end() == 2
    with pytest.raises(ValueError, match="closed"):
        b.field("C", 1, "late")


def test_views_read_the_declared_fields():
    """InverseSolution's declared views read the same numbers as slicing the buffer by hand (an independent
    reading of the pinned offsets), as views (no copy), reshaped to the field's shape."""
    sol = solve_inverse(Geometry(), [0.1, -0.05, 0.2, 0.01, 1.1], np.arange(6.0) * 0.01, None, np.ones(6),
                        policy="project")
    out = sol.buffer
    assert np.array_equal(sol.q, out[135:140]) and np.shares_memory(sol.q, out)
    assert sol.J.shape == (6, 6) and np.array_equal(sol.J, out[59:95].reshape(6, 6))
    assert np.array_equal(sol.actuators, out[124:129]) and np.array_equal(sol.velocity, out[107:112])
    assert np.array_equal(sol.acceleration, out[112:117]) and np.array_equal(sol.twist, out[95:101])
    assert np.array_equal(sol.constraint_force, out[129:132]) and np.array_equal(sol.constraint_moment, out[132:135])
    assert np.array_equal(sol.wrench, np.ones(6)) and sol.status == layout.CHAIN_OK
    assert np.array_equal(layout.CX["J"].of(out), sol.J)
    two = np.stack([out, out])
    assert layout.CX["J"].of(two).shape == (2, 6, 6) and layout.CX["Q"].of(two).shape == (2, 5)
    assert type(sol).J.field is layout.CX["J"]                   # declared on the class: editors and checkers see it


def test_replace_static_efforts_moves_the_total_by_the_change():
    sol = solve_inverse(Geometry(), [0.1, -0.05, 0.2, 0.01, 1.1], None, None, np.ones(6))
    total, static = sol.efforts.copy(), sol.buffer[143:149].copy()
    new = static[:5] + np.array([1.0, -2.0, 3.0, 0.5, -0.25])
    sol.replace_static_efforts(new)
    assert np.allclose(sol.efforts[:5], total[:5] + [1.0, -2.0, 3.0, 0.5, -0.25], rtol=0, atol=1e-12)
    assert np.array_equal(sol.buffer[143:148], new) and sol.efforts[5] == total[5]


def test_measured_motion_says_why_by_its_named_codes():
    """MEASURED_OK at the prototype's home readings; MEASURED_NO_MODE for readings no assembly reaches (legs ten
    times too long)."""
    geom = Geometry()
    model = CalibratedModel(geom, np.zeros(SIZE))
    q = np.array([0.1, 0.0, 0.2, 0.0, 1.1])
    act = np.ascontiguousarray(solve_inverse(geom, q).actuators)
    row, twist = np.empty(layout.CF_SIZE), np.empty(6)
    args = (geom.packed, model.packed)
    assert motion_kernel.measured_motion(*args, act, q, np.zeros(5), True, row, twist) == layout.MEASURED_OK
    assert np.allclose(row[layout.CF_POS:layout.CF_POS + 3], solve_inverse(geom, q).ik.o, atol=1e-9)
    far = act * np.array([10.0, 10.0, 10.0, 1.0, 1.0])
    assert motion_kernel.measured_motion(*args, far, q, np.zeros(5), False, row, twist) == layout.MEASURED_NO_MODE
    assert len({layout.MEASURED_OK, layout.MEASURED_NO_MODE, layout.MEASURED_SINGULAR}) == 3


#: Kernels that keep 12 or more positional arguments, and why (docs/architecture.md "Buffers and warm-up").
LONG_SIGNATURES = {
    "distance.segment_segment_xyz": "the end points as scalars: no array per pair in the innermost loop",
    "dynamics.generalised_forces": "the simulator's inner loop: the pose tuple measured ~8 % slower there",
    "dynamics.dynamic_efforts": "the same",
    "dynamics._leg": "the same",
    "stiffness.figures_into": "the chain's pose terms as views of one solved pose (no copy per pose in the batch)",
}


def test_no_kernel_takes_twelve_arguments_but_the_listed_ones():
    """Long signatures are packed into buffers or the pose tuple (jog_kernel took 21); a new one of 12 or more
    is packed too, or listed above with its reason."""
    import ast
    from pathlib import Path
    long = []
    for path in (Path(layout.__file__).parent).glob("*.py"):
        for node in ast.parse(path.read_text()).body:
            if not isinstance(node, ast.FunctionDef) or len(node.args.args) < 12:
                continue
            if any(isinstance(d, ast.Name) and d.id in ("kernel", "batch_kernel") for d in node.decorator_list):
                long.append(f"{path.stem}.{node.name}")
    assert sorted(long) == sorted(LONG_SIGNATURES)
