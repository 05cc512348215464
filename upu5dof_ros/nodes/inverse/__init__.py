"""upu5dof_inverse, one module per part: `node` assembles them; the inputs `pose` (target/pose), `motion`
(target/twist, target/accel, target/wrench), `trajectory` (target/trajectory), `path` (target/path, and the
worker's results of both planned inputs), `tool_path` (target/tool_path), `jog` (servo.enabled: the jog and
target/actuator_jog); `command` (the one way a solution is commanded: the online filter or the streamed outputs,
or a plan's bytes) and `refusal` (what a refused input does to the streams). Beside them, the inverse node's own
services: the planner worker (path_worker), the target/trajectory chunks (trajectory_chunks), jogging (servo),
the online filter (online), the stop (stop, commanded) and the clearance check (clearance_guard). Its entry point
is node.main."""
