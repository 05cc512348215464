"""ament_python package upu5dof_ros: `colcon build` + `ros2 run upu5dof_ros <node>`, or `pip install .`.

install_requires is the runtime set (requirements.txt), the `test` extra the test set (requirements-test.txt): one
list each, read from those files (docs/dependencies.md)."""
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

package_name = "upu5dof_ros"
HERE = Path(__file__).resolve().parent


def requirements(name):
    """The requirements of one of our requirements files: each line without its comment, blank lines left out."""
    lines = (line.split("#", 1)[0].strip() for line in (HERE / name).read_text(encoding="utf-8").splitlines())
    return [line for line in lines if line]


setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(include=[package_name, f"{package_name}.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
        (f"share/{package_name}/msg_config", glob("msg_config/*.yaml")),
        (f"share/{package_name}/urdf", glob("urdf/*.urdf")),
        (f"share/{package_name}/rviz", glob("rviz/*.rviz")),
        (f"share/{package_name}/launch", glob("launch/*.launch.py")),
        # the shipped CAM programs (upu5dof_launch --machine NAME finds them here in an install)
        (f"share/{package_name}/programs", glob("docs/programs/*.apt")),
    ],
    install_requires=requirements("requirements.txt"),
    # colcon test runs pytest (not unittest) when the test extra names it
    extras_require={"test": requirements("requirements-test.txt")},
    zip_safe=True,
    maintainer="upu5dof_ros developers",
    maintainer_email="upu5dof@example.com",
    description="Kinematics, statics and ROS 2 nodes for the 2SPS+UPU 5-DoF parallel manipulator",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={
        "console_scripts": [
            "upu5dof = upu5dof_ros.cli:main",
            "upu5dof_inverse = upu5dof_ros.nodes.inverse.node:main",
            "upu5dof_forward = upu5dof_ros.nodes.forward.node:main",
            "upu5dof_launch = upu5dof_ros.launch:main",
            "upu5dof_demo = upu5dof_ros.nodes.demo.targets:main",
            "upu5dof_demo_plan = upu5dof_ros.nodes.demo.plan:main",
            "upu5dof_demo_machine = upu5dof_ros.nodes.demo.machine:main",
            "upu5dof_sim = upu5dof_ros.nodes.sim.node:main",
        ],
    },
)
