"""Jogging, honestly: a twist in platform_frame is rotated into the base frame by the jog's
own present pose (the same motion jogged in base_link and in the platform frame gives the same set-points; other
frames are refused with the reason), and a twist off the 5-DoF motion follows the node's constraint_policy in core
(projected with a WARN under 'project', refused with the reason under 'reject'), and the node's jog always
projects with the WARN (core.jog_command.JOG_POLICY: it moved the admissible part before, silently); a linear.x
alone, whose admissible part is nothing, is refused under both, saying so (it was dropped silently: 220
set-points at home with status OK)."""
import numpy as np
import pytest
from helpers import GEOM, Trajectory, pose_elementary
from jog_harness import HOME, SETTINGS, jog_node, points, reset, stream, stream_until, statuses, twist_msg
from rclpy.parameter import Parameter

from upu5dof_ros.core.errors import InputRejected
from upu5dof_ros.core.kernels import JIT
from upu5dof_ros.core.jog_command import JogCommand, check_jog_twist
from upu5dof_ros.core.solve import solve_inverse
from upu5dof_ros.nodes.inverse.servo import Jogger

E, e = GEOM.E, GEOM.e
WARN, ERROR = b"\x01", b"\x02"


@pytest.mark.core
def test_a_platform_frame_twist_is_the_twist_of_the_platform_in_its_own_axes():
    """For a motion q(t), the twist of the platform frame (origin o) in its own axes is [R^T do/dt; R^T omega]
    (finite differences of the elementary rotations, no code under test): as a platform command it gives back the
    base-frame twist [do/dt; omega] about o."""
    rng = np.random.default_rng(61)
    for _ in range(20):
        q0 = HOME + rng.uniform(-0.2, 0.2, 5) * [1, 1, 1, 0.5, 0.5]
        tr = Trajectory(GEOM, q0, rng.normal(size=5) * 0.1, np.zeros(5))
        V, R = tr.twist(), pose_elementary(GEOM, q0)[1]
        body = np.concatenate([R.T @ V[:3], R.T @ V[3:]])
        J = solve_inverse(GEOM, q0).J
        np.testing.assert_allclose(JogCommand("platform", body).twist(R, J), V, atol=1e-10)
        np.testing.assert_array_equal(JogCommand("base", V).twist(R, J), V)


@pytest.mark.core
def test_jogging_in_the_platform_frame_rotates_the_twist_with_the_pose_at_every_step():
    """A constant platform-frame twist (turning and moving) gives the same set-points, step by step, as the base
    twist [R v_m; R omega_m] recomputed at each step from the present pose's R (elementary rotations), and differs
    from the constant base twist it equals at the start (the platform turned)."""
    V_m = np.array([0.01, -0.02, 0.03, 0.05, 0.08, -0.06])
    platform, rotated, constant = Jogger(), Jogger(), Jogger()
    R0 = pose_elementary(GEOM, HOME)[1]
    V0 = np.concatenate([R0 @ V_m[:3], R0 @ V_m[3:]])
    q_p = q_r = q_c = None
    for _ in range(60 if JIT else 20):
        q_p = platform.step(SETTINGS, q_p, JogCommand("platform", V_m), None).q
        R = pose_elementary(GEOM, rotated.present(SETTINGS, q_r).q)[1]
        q_r = rotated.step(SETTINGS, q_r, np.concatenate([R @ V_m[:3], R @ V_m[3:]]), None).q
        q_c = constant.step(SETTINGS, q_c, V0, None).q
        np.testing.assert_allclose(q_p, q_r, rtol=0, atol=1e-12)
    assert np.abs(q_p - HOME).max() > 1e-3 and np.abs(q_p - q_c).max() > 1e-7


@pytest.mark.core
@pytest.mark.parametrize("policy", ["reject", "project"])
def test_linear_x_alone_is_refused_under_both_policies_saying_why(policy):
    """A pure linear.x: its admissible part (v_x recomputed from the constraint) is zero. The reason says so, and
    what does move o along x here: angular.z = cos^2(alpha) / (E - Yo) per m/s (from Xo = (E - Yo) tan alpha with
    Yo fixed and omega = z alpha_dot)."""
    rng = np.random.default_rng(7)
    for _ in range(10):
        q = HOME + rng.uniform(-0.1, 0.1, 5) * [1, 1, 1, 0.5, 0.5]
        J = solve_inverse(GEOM, q).J
        vx = rng.uniform(0.01, 0.1)
        with pytest.raises(InputRejected, match="linear.x alone is not a motion of this machine") as err:
            check_jog_twist(J, np.array([vx, 0, 0, 0, 0, 0]), e, policy, 1e-6, "target/twist")
        k = np.cos(q[0]) ** 2 / (E - q[3])
        assert f"angular.z = {k:.4g} rad/s per m/s of linear.x" in str(err.value)
        assert ("policy 'reject'" in str(err.value)) == (policy == "reject")
        # the suggestion is a motion of the machine: no residual on row 6 of J
        assert abs(J[5] @ [vx, 0, 0, 0, 0, k * vx]) < 1e-9


@pytest.mark.core
def test_a_twist_off_the_constraint_is_projected_under_project_and_refused_under_reject():
    """(v_x, v_y, v_z) with omega = 0: alpha stays, so the admissible v_x is -v_y tan alpha (Eq. 4c)."""
    q = HOME
    J = solve_inverse(GEOM, q).J
    V = np.array([0.03, 0.04, 0.02, 0, 0, 0])
    with pytest.raises(InputRejected, match=r"target/twist is off the 5-DoF constraint by .* policy 'reject'$"):
        check_jog_twist(J, V, e, "reject", 1e-6, "target/twist")
    notes = check_jog_twist(J, V, e, "project", 1e-6, "target/twist")
    assert len(notes) == 1 and notes[0].startswith("target/twist projected onto the 5-DoF constraint")
    assert notes[0].endswith(f"linear.x 0.03 -> {-0.04 * np.tan(q[0]):.4g} m/s")
    admissible = np.array([-0.04 * np.tan(q[0]), 0.04, 0.02, 0, 0, 0])
    for policy in ("reject", "project"):                    # within the tolerance: taken as it is, no note
        assert check_jog_twist(J, admissible, e, policy, 1e-6, "target/twist") == ()


# -- through the inverse node ---------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def h():
    yield from jog_node()


@pytest.fixture
def policy(h):
    """The node's constraint_policy for one test (back to the default 'reject' after it)."""
    def set_policy(value):
        assert h.node.set_parameters([Parameter("constraint_policy", value=value)])[0].successful
    yield set_policy
    set_policy("reject")
    reset(h)


def jog_points(h, msg, seconds=0.5):
    reset(h)
    n = len(h.sent)
    stream(h, "target/twist", msg, seconds)
    return points(h, n)


def test_the_same_motion_in_base_link_and_in_the_platform_frame_gives_the_same_set_points(h):
    """v_z in base_link, and the same velocity of o in the platform frame's axes (R^T v at home, elementary
    rotations): from home, the same set-points, one by one, to 1 nm (the acceleration ramp mixes rates of
    successive J, so the jog turns the platform by ~1e-10 rad, which the platform-frame twist follows)."""
    v = np.array([0.0, 0.0, 0.05])
    R0 = pose_elementary(GEOM, HOME)[1]
    pos_b, vel_b, _ = jog_points(h, twist_msg([*v, 0, 0, 0]))
    pos_p, vel_p, _ = jog_points(h, twist_msg([*(R0.T @ v), 0, 0, 0], frame="platform"))
    k = min(len(pos_b), len(pos_p))
    assert k > 30 and np.abs(pos_b[k - 1] - pos_b[0]).max() > 5e-3
    np.testing.assert_allclose(pos_p[:k], pos_b[:k], rtol=0, atol=1e-9)
    np.testing.assert_allclose(vel_p[:k], vel_b[:k], rtol=0, atol=1e-9)
    assert h.states[-1][1] == "moving" or h.states[-1][1].startswith("slowing")


@pytest.mark.parametrize("frame", ["world", "tool"])
def test_other_frames_are_refused_with_the_reason(h, frame):
    reset(h)
    n, nd = len(h.sent), len(h.diags)
    assert stream_until(h, "target/twist", twist_msg([0, 0, 0.05, 0, 0, 0], frame),
                        lambda: any(f"target/twist is in frame '{frame}', expected 'base_link' or 'platform' (no tf "
                                    "lookups are done)" in msg for _, msg in statuses(h, nd)), 3.0)
    assert len(h.sent) == n and h.node.jog_status.state == "refused"


def test_linear_x_alone_is_never_dropped_silently(h, policy):
    """Under 'reject' (the default) and 'project' (the jog projects under both): refused with the reason, ERROR on
    /diagnostics, servo/status 'refused', nothing sent. A jog under way is stopped by it (ramped down to rest),
    not continued."""
    for value, words in (("reject", "target/twist: linear.x alone"), ("project", "target/twist: linear.x alone")):
        policy(value)
        reset(h)
        n, nd = len(h.sent), len(h.diags)
        linear_x = twist_msg([0.05, 0, 0, 0, 0, 0])
        assert stream_until(h, "target/twist", linear_x, lambda: any(
            level == ERROR and words in msg and "is not a motion of this machine" in msg
            for level, msg in statuses(h, nd)), 3.0)
        stream(h, "target/twist", linear_x, 0.3)
        assert len(h.sent) == n and h.node.jog_status.state == "refused"
    stream(h, "target/twist", twist_msg([0, 0, 0.05, 0, 0, 0]), 0.4)       # moving ...
    assert h.node.jog_status.state == "moving"
    n = len(h.sent)
    stream(h, "target/twist", linear_x, 0.5)                                # ... stopped by the refused twist
    _, vel, _ = points(h, n - 1)
    assert np.abs(vel[0]).max() > 0.04 and not np.any(vel[-1]) and h.node.jog_status.state == "refused"


def test_a_twist_off_the_constraint_is_projected_with_a_warn_under_project(h, policy):
    """(0.03, 0.04, 0.02) m/s: under 'reject' (the default) and 'project' alike the jog moves o along
    (-0.04 tan alpha, 0.04, 0.02) with alpha, beta, lambda unchanged, and /diagnostics says WARN with the note
    (the jog's policy is JOG_POLICY, not constraint_policy)."""
    V = [0.03, 0.04, 0.02, 0, 0, 0]
    for value in ("reject", "project"):
        policy(value)
        reset(h)
        nd = len(h.diags)
        stream(h, "target/twist", twist_msg(V), 0.6)
        q = h.node.jogger.sol.q
        np.testing.assert_allclose(q[:3], HOME[:3], atol=1e-7)            # (the ramp's ~1e-9 rad, as above)
        assert q[3] - HOME[3] > 5e-3
        assert (q[4] - HOME[4]) / (q[3] - HOME[3]) == pytest.approx(0.5, rel=1e-6)
        note = "target/twist projected onto the 5-DoF constraint (residual was "
        assert h.spin_until(lambda: any(level == WARN and note in msg and f"-> {-0.04 * np.tan(HOME[0]):.4g} m/s"
                                        in msg for level, msg in statuses(h, nd)), 3.0)
        assert not any(level == ERROR for level, _ in statuses(h, nd))
