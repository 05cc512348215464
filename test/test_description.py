"""The URDF, loaded by an independent library (yourdfpy): with joint_values at a pose, each SPS leg's rod ends at its
platform ball joint and the platform link sits at the pose (the loop closures a URDF cannot state)."""
import io
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import pose_elementary, random_poses

from upu5dof_ros.config import load_settings, settings_from_values
from upu5dof_ros.description import PASSIVE_JOINTS, joint_values, platform_joint_names, urdf

yourdfpy = pytest.importorskip("yourdfpy")
ROOT = Path(__file__).resolve().parent.parent
GEOMETRIES = [{}, {"geometry.base_side": 2.0, "geometry.platform_side": 0.5, "limits.leg_min": 1.5,
                   "limits.leg_max": 2.6},
              {"geometry.base_side": 0.3, "geometry.platform_side": 0.25, "limits.leg_min": 0.2,
               "limits.leg_max": 0.5, "base_frame": "world", "platform_frame": "tool"}]


def load(text):
    return yourdfpy.URDF.load(io.StringIO(text), build_scene_graph=True, load_meshes=False)


@pytest.mark.parametrize("values", GEOMETRIES)
def test_loop_closures_and_platform_pose(values):
    settings = settings_from_values(values)
    g = settings.geometry
    robot = load(urdf(settings))
    assert set(robot.actuated_joint_names) == set(platform_joint_names(settings))
    rng = np.random.default_rng(3)
    poses = random_poses(rng, 20)
    scale = g.base_side / 1.0
    poses[:, 3:] *= scale                         # the same shapes on each geometry
    for q in poses:
        o, R = pose_elementary(g, q)              # independent of the package's pose code
        cfg = joint_values(settings, q)
        robot.update_cfg(cfg)
        T = robot.get_transform(settings.platform_frame, settings.base_frame)
        np.testing.assert_allclose(T[:3, :3], R, atol=1e-9)
        np.testing.assert_allclose(T[:3, 3], o, atol=1e-9)
        for i, leg in ((0, 1), (2, 3)):
            tip = robot.get_transform(f"sps{leg}_rod", settings.base_frame)[:3, 3]
            np.testing.assert_allclose(tip, o + R @ g.platform_joints[i], atol=1e-9)
        rod2 = robot.get_transform("upu_rod", settings.base_frame)[:3, 3]
        np.testing.assert_allclose(rod2, o + R @ g.platform_joints[1], atol=1e-9)
        np.testing.assert_allclose(cfg["upu_tilt"] + cfg["upu_r3"], q[1], atol=1e-12)


def test_cli_prints_the_shipped_default():
    out = subprocess.run([sys.executable, "-m", "upu5dof_ros.cli", "urdf"], capture_output=True, text=True,
                         timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout == (ROOT / "urdf" / "upu5dof.urdf").read_text()
    assert out.stdout == urdf(load_settings())


def test_cli_uses_the_config(tmp_path):
    cfg = tmp_path / "p.yaml"
    cfg.write_text("/**:\n  ros__parameters:\n    geometry: {base_side: 2.0, platform_side: 0.5}\n"
                   "    limits: {leg_min: 1.5, leg_max: 2.6}\n")
    out = subprocess.run([sys.executable, "-m", "upu5dof_ros.cli", "urdf", "--config", str(cfg)],
                         capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    robot = load(out.stdout)
    lim = robot.joint_map["r1"].limit
    assert (lim.lower, lim.upper) == (1.5, 2.6)


def test_passive_joints_listed_once():
    names = platform_joint_names(load_settings())
    assert len(set(names)) == len(names) == 5 + len(PASSIVE_JOINTS)


def test_rviz_config_shows_the_nodes_topics():
    import yaml

    from upu5dof_ros.config import defaults
    cfg = yaml.safe_load((ROOT / "rviz" / "upu5dof.rviz").read_text())
    manager = cfg["Visualization Manager"]
    assert manager["Global Options"]["Fixed Frame"] == defaults()["base_frame"]
    topics = {d["Class"].split("/")[-1]: d.get("Topic", d.get("Description Topic", {})).get("Value")
              for d in manager["Displays"]}
    # relative names: rviz2 in a namespace (-r __ns:=/robot1) shows that machine's topics
    assert topics["RobotModel"] == "robot_description"
    assert topics["MarkerArray"] == "markers" and topics["Wrench"] == "constraint/wrench"

