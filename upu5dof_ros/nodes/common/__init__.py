"""What the nodes share: messages and their validation (messages.py), serialised CDR (cdr.py), QoS (qos.py), the
base node with parameters, diagnostics and self-test (node_base.py, ros_params.py, status.py, self_test.py), every
published topic declared once (publishers.py), outputs and markers (outputs.py, tf_output.py, tool_outputs.py),
target validation (targets.py), the process runner (runner.py) and the two private APIs read (private_apis.py)."""
