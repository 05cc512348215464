"""Test-wide isolation: DDS discovery on loopback, a domain id of this run's own, logs in a temporary folder."""
import os
import tempfile

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(5 + os.getpid() % 90))
os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="upu5dof-test-roslog-"))
