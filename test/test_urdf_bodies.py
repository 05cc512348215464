"""The URDF's visual and collision shapes are the clearance model's bodies (settings.bodies): read from the
XML against the parameters, and placed by an independent URDF library (yourdfpy) at poses against the bodies'
segments computed here from the pose (elementary rotations, the Eq. 3 joint layout)."""
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from helpers import Rx, Ry, Rz, pose_elementary, random_poses
from scipy.spatial.transform import Rotation

from upu5dof_ros.config import load_settings, settings_from_values
from upu5dof_ros.description import joint_values, urdf

yourdfpy = pytest.importorskip("yourdfpy")

AXIS = np.array([0.3, -0.2, -math.sqrt(1.0 - 0.13)])
BODIES = {"bodies.cylinder_radius": 0.035, "bodies.cylinder_length": 0.8, "bodies.rod_radius": 0.025,
          "bodies.rod_length": 0.7, "bodies.upu_cylinder_radius": 0.045, "bodies.upu_cylinder_length": 0.85,
          "bodies.upu_rod_radius": 0.03, "bodies.upu_rod_length": 0.6, "bodies.platform_thickness": 0.02,
          "bodies.base_thickness": 0.03, "bodies.spindle_radius": 0.05, "bodies.spindle_length": 0.2,
          "tool.offset": [0.02, -0.01, 0.12], "tool.axis": AXIS.tolist(), "tool.length": 0.06, "tool.radius": 0.006,
          "workpiece.size": [0.3, 0.2, 0.1], "workpiece.position": [0.05, 0.1, 1.4],
          "workpiece.orientation": (Rotation.from_rotvec([0.2, -0.3, 0.4])).as_quat().tolist()}
#: The part turned a quarter turn about y: URDF's rpy at pitch 90 deg (only roll - yaw is defined there).
QUARTER_TURN = {**BODIES, "workpiece.orientation": [0.0, math.sqrt(0.5), 0.0, math.sqrt(0.5)],
                "tool.axis": [1.0, 0.0, 0.0]}
#: Each leg's two links and the values the UPU leg (2) takes from bodies.upu_*.
LEG_LINKS = (("sps1_cylinder", "sps1_rod"), ("upu_cylinder", "upu_rod"), ("sps3_cylinder", "sps3_rod"))
UNIT = np.stack([np.cos(np.radians([-30.0, 90.0, 210.0])), np.sin(np.radians([-30.0, 90.0, 210.0])), np.zeros(3)],
                -1)


def leg(values: dict, name: str, i: int) -> float:
    upu = values.get(f"bodies.upu_{name}", 0.0)
    return upu if i == 1 and upu > 0.0 else values[f"bodies.{name}"]


def numbers(text: str) -> np.ndarray:
    return np.array([float(x) for x in text.split()])


def shapes(root, link: str) -> list:
    """[(kind, {attributes as floats}, xyz (3), R (3, 3))] of a link's collisions; each visual is the same."""
    node = root.find(f"./link[@name='{link}']")
    out = []
    visuals, collisions = node.findall("visual"), node.findall("collision")
    assert len(visuals) == len(collisions)
    for v, c in zip(visuals, collisions):
        assert ET.tostring(v.find("origin")) == ET.tostring(c.find("origin"))
        assert ET.tostring(v.find("geometry")) == ET.tostring(c.find("geometry"))
        (shape,) = list(c.find("geometry"))
        roll, pitch, yaw = numbers(c.find("origin").get("rpy"))
        out.append((shape.tag, {k: numbers(x) for k, x in shape.attrib.items()}, numbers(c.find("origin").get("xyz")),
                    Rz(yaw) @ Ry(pitch) @ Rx(roll)))
    return out


def cylinder(entry, radius, length, centre, axis):
    kind, attrs, xyz, R = entry
    assert kind == "cylinder"
    assert attrs["radius"][0] == pytest.approx(radius, abs=1e-15) and attrs["length"][0] == pytest.approx(length,
                                                                                                         abs=1e-15)
    np.testing.assert_allclose(xyz, centre, atol=1e-12)
    np.testing.assert_allclose(R[:, 2], axis, atol=1e-12)


@pytest.mark.parametrize("values", [BODIES, QUARTER_TURN], ids=["tilted tool", "quarter turn"])
def test_the_shapes_are_the_bodies_parameters(values):
    s = settings_from_values(values)
    g = s.geometry
    root = ET.fromstring(urdf(s))
    (base,) = shapes(root, s.base_frame)
    cylinder(base, g.E, values["bodies.base_thickness"], [0, 0, -0.5 * values["bodies.base_thickness"]], [0, 0, 1])
    disc, tool, spindle = shapes(root, s.platform_frame)
    tp = values["bodies.platform_thickness"]
    cylinder(disc, g.e, tp, [0, 0, 0.5 * tp], [0, 0, 1])
    tip, n, lt, ls = (np.array(values["tool.offset"]), np.array(values["tool.axis"]), values["tool.length"],
                      values["bodies.spindle_length"])
    cylinder(tool, values["tool.radius"], lt, tip + 0.5 * lt * n, n)
    cylinder(spindle, values["bodies.spindle_radius"], ls, tip + (lt + 0.5 * ls) * n, n)
    for i, (cyl, rod) in enumerate(LEG_LINKS):
        lc, lr = leg(values, "cylinder_length", i), leg(values, "rod_length", i)
        (c,) = shapes(root, cyl)
        cylinder(c, leg(values, "cylinder_radius", i), lc, [0, 0, 0.5 * lc], [0, 0, 1])
        (r,) = shapes(root, rod)
        cylinder(r, leg(values, "rod_radius", i), lr, [0, 0, -0.5 * lr], [0, 0, 1])
    (box,) = shapes(root, "workpiece")
    size = np.array(values["workpiece.size"])
    assert box[0] == "box"
    np.testing.assert_array_equal(box[1]["size"], size)
    np.testing.assert_allclose(box[2], [0, 0, -0.5 * size[2]], atol=1e-15)
    joint = root.find("./joint[@name='workpiece_fixed']")
    assert joint.get("type") == "fixed" and joint.find("parent").get("link") == s.base_frame
    np.testing.assert_allclose(numbers(joint.find("origin").get("xyz")), values["workpiece.position"], atol=1e-15)
    roll, pitch, yaw = numbers(joint.find("origin").get("rpy"))
    np.testing.assert_allclose(Rz(yaw) @ Ry(pitch) @ Rx(roll),
                               Rotation.from_quat(values["workpiece.orientation"]).as_matrix(), atol=1e-12)


def test_zero_sized_bodies_have_no_shape_and_no_part_means_no_workpiece_link():
    s = settings_from_values({"tool.radius": 0.0, "bodies.spindle_length": 0.0})
    root = ET.fromstring(urdf(s))
    assert len(shapes(root, s.platform_frame)) == 1              # the disc alone
    assert root.find("./link[@name='workpiece']") is None and root.find("./joint[@name='workpiece_fixed']") is None
    d = load_settings()                                          # the defaults: the shapes of the clearance model
    root = ET.fromstring(urdf(d))
    (c,) = shapes(root, "sps1_cylinder")
    assert c[1]["radius"][0] == d.bodies.cylinder_radius and c[1]["length"][0] == d.bodies.cylinder_length
    (r,) = shapes(root, "upu_rod")
    assert r[1]["radius"][0] == d.bodies.rod_radius and r[1]["length"][0] == d.bodies.rod_length


def ends(T, c):
    """The two end centres of a yourdfpy collision cylinder c placed by T (4x4): along its frame's z."""
    F = T @ c.origin
    half = 0.5 * c.geometry.cylinder.length * F[:3, 2]
    return np.array([F[:3, 3] - half, F[:3, 3] + half]), F


@pytest.mark.parametrize("values", [BODIES, QUARTER_TURN], ids=["tilted tool", "quarter turn"])
def test_yourdfpy_places_the_bodies_where_the_model_has_them(values):
    """At random poses: the tool's and the spindle's cylinders from the tip along tool.axis, each leg's cylinder
    from A_i along the leg and rod from a_i back, the plates and the part's box, all from the pose alone."""
    import io
    s = settings_from_values(values)
    g = s.geometry
    robot = yourdfpy.URDF.load(io.StringIO(urdf(s)), build_scene_graph=True, load_meshes=False)
    A, am = g.base_side / math.sqrt(3.0) * UNIT, g.platform_side / math.sqrt(3.0) * UNIT
    tip0, n0 = np.array(values["tool.offset"]), np.array(values["tool.axis"])
    lt, ls, tp = values["tool.length"], values["bodies.spindle_length"], values["bodies.platform_thickness"]
    Rw = Rotation.from_quat(values["workpiece.orientation"]).as_matrix()
    for q in random_poses(np.random.default_rng(272), 12):
        o, R = pose_elementary(g, q)
        robot.update_cfg(joint_values(s, q))
        T = robot.get_transform(s.platform_frame, s.base_frame)
        disc, tool, spindle = robot.link_map[s.platform_frame].collisions
        tip, n = o + R @ tip0, R @ n0
        np.testing.assert_allclose(ends(T, tool)[0], [tip, tip + lt * n], atol=1e-9)
        np.testing.assert_allclose(ends(T, spindle)[0], [tip + lt * n, tip + (lt + ls) * n], atol=1e-9)
        assert tool.geometry.cylinder.radius == values["tool.radius"]
        assert spindle.geometry.cylinder.radius == values["bodies.spindle_radius"]
        np.testing.assert_allclose(ends(T, disc)[0], [o, o + tp * R[:, 2]], atol=1e-9)  # above the joints
        for i, (cyl, rod) in enumerate(LEG_LINKS):
            a = R @ am[i] + o
            u = (a - A[i]) / np.linalg.norm(a - A[i])
            lc, lr = leg(values, "cylinder_length", i), leg(values, "rod_length", i)
            (c,) = robot.link_map[cyl].collisions
            np.testing.assert_allclose(ends(robot.get_transform(cyl, s.base_frame), c)[0], [A[i], A[i] + lc * u],
                                       atol=1e-9)
            (r,) = robot.link_map[rod].collisions
            np.testing.assert_allclose(ends(robot.get_transform(rod, s.base_frame), r)[0], [a - lr * u, a],
                                       atol=1e-9)
        (b,) = robot.link_map[s.base_frame].collisions
        tb = values["bodies.base_thickness"]
        np.testing.assert_allclose(ends(np.eye(4), b)[0], [[0, 0, -tb], [0, 0, 0]], atol=1e-12)   # below z = 0
        (box,) = robot.link_map["workpiece"].collisions
        F = robot.get_transform("workpiece", s.base_frame) @ box.origin
        size = np.array(values["workpiece.size"])
        np.testing.assert_allclose(F[:3, :3], Rw, atol=1e-12)
        np.testing.assert_allclose(F[:3, 3], np.array(values["workpiece.position"]) - 0.5 * size[2] * Rw[:, 2],
                                   atol=1e-12)
        np.testing.assert_allclose(box.geometry.box.size, size)
