"""launch/bringup.launch.py: the machine behind ros2_control as Jazzy starts it.

launch, launch_ros, controller_manager, the topic hardware plugin and robot_state_publisher are not on PyPI, so the
launch file runs against stand-ins of launch and launch_ros (test_launch's) and what it builds is checked against
the components' documented Jazzy interfaces: ros2_control's controller_manager (branch jazzy @ 9ffbf97f, 4.46.0)
reads robot_description from the topic that robot_state_publisher publishes (controller_manager.cpp subscribes
"robot_description", transient local) and its spawner takes `<controller names> --controller-manager NAME
--param-file FILE` (spawner.py) and finds a controller's section in that file under `name`, `/ns/name`,
`/**/name` or `/**/ns/name` (controller_manager_services.get_params_files_with_controller_parameters: a plain `name`
is fatal for a spawner in a namespace); joint_state_broadcaster publishes joint_states in the controller manager's
namespace; JTC subscribes <its name>/joint_trajectory. docs/nodes.md's plain commands are the same processes."""
import importlib.util
import re
import subprocess
import sys
import tempfile
import types
import xml.etree.ElementTree as ET
from importlib.metadata import entry_points
from pathlib import Path

import pytest
import yaml
from test_launch import _stub_launch_modules

from upu5dof_ros.config import default_params_file, load_settings
from upu5dof_ros.controllers import CONTROLLERS, controllers_yaml
from upu5dof_ros.description import prefixed, urdf

ROOT = Path(__file__).resolve().parent.parent
SPAWNED = {"joint_state_broadcaster", "joint_trajectory_controller"}


def launch_nodes(monkeypatch, tmp, **values):
    """The Nodes that bringup.launch.py's description builds for these launch arguments (stand-ins; a generated
    controllers file goes into the folder tmp)."""
    _stub_launch_modules(monkeypatch)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    spec = importlib.util.spec_from_file_location("bringup_launch_file", ROOT / "launch" / "bringup.launch.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    declared = {a.args[0]: a.kwargs for a in description.args[0] if "default_value" in a.kwargs}
    assert {k: v["default_value"] for k, v in declared.items()} == {"params_file": "", "prefix": "",
                                                                    "controllers_file": ""}
    opaque = next(a for a in description.args[0] if "function" in a.kwargs)
    context = types.SimpleNamespace(launch_configurations={**{k: "" for k in declared}, **values})
    return [n.kwargs for n in opaque.kwargs["function"](context)]


def by_executable(nodes):
    out = {}
    for n in nodes:
        out.setdefault(n["executable"], []).append(n)
    return out


def spawner_finds(path: str, controller: str, namespace: str) -> bool:
    """The spawner's lookup of a controller's section in a --param-file (documented above)."""
    doc = yaml.safe_load(Path(path).read_text())
    ns_name = f"/{controller}" if namespace == "/" else f"{namespace}/{controller}"
    for key in (controller, ns_name, f"/**/{controller}", f"/**{ns_name}"):
        if key in doc:
            return not (key == controller and namespace != "/")
    return False


@pytest.mark.parametrize("prefix", ["", "m1_"])
def test_bringup_starts_the_jazzy_ros2_control_stack(monkeypatch, tmp_path, prefix):
    nodes = launch_nodes(monkeypatch, tmp_path, prefix=prefix)
    ns = "/m1" if prefix else ""
    settings = prefixed(load_settings(default_params_file()), prefix) if prefix else load_settings()
    exe = by_executable(nodes)
    assert {(n["package"], n["executable"]) for n in nodes} == {
        ("robot_state_publisher", "robot_state_publisher"), ("controller_manager", "ros2_control_node"),
        ("controller_manager", "spawner"), ("upu5dof_ros", "upu5dof_sim"), ("upu5dof_ros", "upu5dof_inverse"),
        ("upu5dof_ros", "upu5dof_forward")} and len(nodes) == 7
    assert all(n["namespace"] == (ns or None) for n in nodes)
    scripts = {e.name for e in entry_points(group="console_scripts")}
    assert {n["executable"] for n in nodes if n["package"] == "upu5dof_ros"} <= scripts

    # robot_state_publisher: the generated URDF with the topic hardware, TF from the forward node's joint states
    (rsp,) = exe["robot_state_publisher"]
    description = rsp["parameters"][0]["robot_description"]
    assert description == urdf(settings, "topic")
    root = ET.fromstring(description)
    assert root.get("name") == f"{prefix}upu5dof"
    params = {p.get("name"): p.text for p in root.findall("ros2_control/hardware/param")}
    plugin = root.find("ros2_control/hardware/plugin").text
    assert plugin == "joint_state_topic_hardware_interface/JointStateTopicSystem"
    assert list(rsp["remappings"]) == [("joint_states", "platform/joint_states")]

    # ros2_control_node: the controllers file only; robot_description comes from the topic, never a parameter
    (cm,) = exe["ros2_control_node"]
    assert len(cm["parameters"]) == 1 and isinstance(cm["parameters"][0], str)
    controllers = cm["parameters"][0]
    assert Path(controllers).read_text() == controllers_yaml(settings)
    if not prefix:
        assert Path(controllers).read_text() == (ROOT / "msg_config" / "ros2_controllers.yaml").read_text()
    assert "robot_description" not in repr(cm["parameters"]) + repr(cm["remappings"]) + repr(cm["arguments"])
    sections = yaml.safe_load(Path(controllers).read_text())
    cm_params = sections[f"{ns}/controller_manager" if ns else "controller_manager"]["ros__parameters"]

    # the spawners: one per controller, on this controller manager, each of a type the file declares
    spawned = {}
    for s in exe["spawner"]:
        args = s["arguments"]
        name = args[0]
        assert args[args.index("--controller-manager") + 1] == f"{ns}/controller_manager"
        assert args[args.index("--param-file") + 1] == controllers
        assert cm_params[name]["type"] == CONTROLLERS[name]
        spawned[name] = spawner_finds(controllers, name, ns or "/")
    assert spawned == {"joint_state_broadcaster": False, "joint_trajectory_controller": True}

    # the simulator is the hardware: it publishes on the plugin's joint_states_topic and takes its commands on
    # sim/joint_commands (its own name), which is the plugin's joint_commands_topic in this namespace
    (sim,) = exe["upu5dof_sim"]
    remaps = dict(sim["remappings"])
    assert f"{ns}/{remaps['joint_states']}" == params["joint_states_topic"]
    assert f"{ns}/sim/joint_commands" == params["joint_commands_topic"]
    assert remaps["controller/commands"] != "controller/commands" and \
        remaps["controller/joint_trajectory"] != "controller/joint_trajectory"      # only the plugin drives it

    # the inverse node on the JTC's topic, the forward node on the broadcaster's joint_states
    (inv,) = exe["upu5dof_inverse"]
    jtc_topic = f"{ns}/joint_trajectory_controller/joint_trajectory"
    assert dict(inv["remappings"])["controller/joint_trajectory"] == jtc_topic
    (fwd,) = exe["upu5dof_forward"]
    assert dict(fwd["remappings"])["joint_states"] == f"{ns}/joint_states"
    assert {"tf.publish": False} in fwd["parameters"]            # robot_state_publisher owns the tree

    # every node of ours describes the same machine as the URDF
    for n in (sim, inv, fwd):
        assert n["parameters"][0] == str(default_params_file())
        overrides = {k: v for p in n["parameters"][1:] for k, v in p.items() if k != "tf.publish"}
        if prefix:
            assert overrides == {"description.prefix": "m1_", "joint_names": list(settings.joint_names),
                                 "base_frame": settings.base_frame, "platform_frame": settings.platform_frame}
        else:
            assert overrides == {}


def test_a_given_parameter_and_controllers_file_are_used(monkeypatch, tmp_path):
    cfg = tmp_path / "machine.yaml"
    cfg.write_text("/**:\n  ros__parameters:\n    joint_names: [a1, a2, a3, b1, b2]\n")
    nodes = by_executable(launch_nodes(monkeypatch, tmp_path, params_file=str(cfg)))
    generated = nodes["ros2_control_node"][0]["parameters"][0]
    assert yaml.safe_load(Path(generated).read_text())["joint_trajectory_controller"]["ros__parameters"][
        "joints"] == ["a1", "a2", "a3", "b1", "b2"]
    assert all(n["parameters"][0] == str(cfg) for k in ("upu5dof_sim", "upu5dof_inverse") for n in nodes[k])
    mine = tmp_path / "controllers.yaml"
    mine.write_text("controller_manager: {ros__parameters: {update_rate: 100}}\n")
    nodes = by_executable(launch_nodes(monkeypatch, tmp_path, controllers_file=str(mine)))
    assert nodes["ros2_control_node"][0]["parameters"] == [str(mine)]


def test_a_bad_prefix_stops_the_launch_with_the_reason(monkeypatch, tmp_path):
    with pytest.raises(ValueError, match="no valid ROS namespace"):
        launch_nodes(monkeypatch, tmp_path, prefix="1m_")


def plain(node, subs) -> str:
    """The command line that starts this Node by hand (`ros2 run`, or our console script)."""
    ros = []
    for p in node["parameters"]:
        if isinstance(p, str):
            ros += ["--params-file", subs[p]]
        else:
            ros += [a for k, v in p.items() for a in ("-p", f"{k}:={subs.get(k) or yaml.safe_dump(v).split()[0]}")]
    ros += [a for k, v in node["remappings"] for a in ("-r", f"{k}:={v}")]
    head = [node["executable"]] if node["package"] == "upu5dof_ros" else ["ros2", "run", node["package"],
                                                                          node["executable"]]
    return " ".join(head + [subs.get(a, a) for a in node["arguments"]] + (["--ros-args", *ros] if ros else []))


def docs_commands() -> list:
    text = (ROOT / "docs" / "nodes.md").read_text()
    section = text[text.index("**Behind controller_manager.**"):]
    block = re.search(r"```\n(.*?)```", section, re.S).group(1)
    return [" ".join(line.split()) for line in block.replace("\\\n", " ").splitlines() if line.strip()]


def test_the_docs_give_the_same_as_plain_commands(monkeypatch, tmp_path):
    nodes = launch_nodes(monkeypatch, tmp_path)
    controllers = by_executable(nodes)["ros2_control_node"][0]["parameters"][0]
    subs = {str(default_params_file()): "msg_config/upu5dof.yaml", controllers: "controllers.yaml",
            "robot_description": '"$(cat upu5dof.urdf)"'}
    commands = docs_commands()
    assert commands[:2] == ["upu5dof urdf --ros2-control topic > upu5dof.urdf",
                            "upu5dof controllers > controllers.yaml"]
    assert sorted(commands[2:]) == sorted(plain(n, subs) for n in nodes)
    # those two files are what the launch file generated
    for args, text in ((["urdf", "--ros2-control", "topic"], by_executable(nodes)["robot_state_publisher"][0][
            "parameters"][0]["robot_description"]), (["controllers"], Path(controllers).read_text())):
        out = subprocess.run([sys.executable, "-m", "upu5dof_ros.cli", *args], capture_output=True, text=True,
                             timeout=120, cwd=ROOT)
        assert out.stdout == text
