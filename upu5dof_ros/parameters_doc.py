"""docs/parameters.md, generated from the one parameter table (config.PARAMETERS), so that the page cannot drift.

    python -m upu5dof_ros.parameters_doc --write docs/parameters.md    # regenerate
    python -m upu5dof_ros.parameters_doc --check docs/parameters.md    # exit 1 (one stderr line) when stale
    python -m upu5dof_ros.parameters_doc                               # print the page

No rclpy import: only config. The types are the ROS parameter types the nodes declare (nodes/common/ros_params.py), and
the range and choices columns say what the ParameterDescriptors say.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

from .config import PARAMETERS, ParameterSpec

COMMAND = "python -m upu5dof_ros.parameters_doc --write docs/parameters.md"

#: The hand-written part of the page: how the parameters are given and checked (not in the table).
INTRO = """\
Both nodes (`upu5dof_inverse`, `upu5dof_forward`) and the simulator (`upu5dof_sim`) declare every parameter below;
the CLI reads the same names from `--config FILE`. The defaults are the paper's prototype in SI units and equal
`msg_config/upu5dof.yaml` (`test/test_config.py` checks it). A parameter file is a ROS 2 parameter file; the dotted
names are its nesting:

```yaml
/**:
  ros__parameters:
    geometry:
      base_side: 1.0          # geometry.base_side
    limits:
      alpha: [-0.6, 0.6]      # limits.alpha
    constraint_policy: project
```

```bash
upu5dof_inverse --ros-args --params-file msg_config/upu5dof.yaml
upu5dof_inverse --ros-args --params-file msg_config/upu5dof.yaml --params-file msg_config/upu5dof_dynamics_example.yaml
ros2 param set /upu5dof_inverse marker_rate 5.0
.venv/bin/upu5dof inverse --config msg_config/upu5dof_dynamics_example.yaml --q 0.15 0 0.2 0 1.1
```

Every parameter has a `ParameterDescriptor` (description, range; `constraint_policy`, `controller.fields` and
`controller.commands` list their values). One rule checks every value, from a file, the services or the CLI
(`ParameterSpec.checked`): the default's type (a bool is not a number, `"false"` is not false), a list's length,
every number finite and inside the range below (each element of a list too), every string one of its choices. The
values then become the typed groups of the settings, and each other parameter a field named after it with "." as "_"
(`config.GROUPS`; `test/test_parameter_rule.py` checks both). An integer given for a double parameter (`ros2 param
set ... marker_rate 5`, or `base_side: 1` in a file) is taken as that double; the geometry may be changed live
(tested). Changes through the parameter services are validated as a whole (for example leg_min < leg_max); an
invalid set is refused with the reason and the old values stay. An invalid parameter file (YAML that does not parse,
a value out of range or of the wrong type, values invalid together) stops the node at start with exit code 2 and one
ERROR line with the reason (for YAML that does not parse, rcl adds a line of its own); a parameter in the file that
the node does not use gets a WARN naming it, and every start logs one INFO line with the geometry, limits, policy,
frames, masses and the kernel backend. A mass model (the `dynamics.*` parameters) is checked as a whole too:
negative masses, or a platform inertia that no rigid body has (not positive semi-definite, or against the triangle
inequality), are refused. Read-only parameters are fixed at start-up: a change at run time is refused (setting the
value they already have passes, so that a whole parameter file loads through the services).

Notes: `home` is a regular upright pose (condition number 26), off the singular slice alpha = lambda = 0; the
simulator's gains `sim.kp`, `sim.kd` are tuned for the example mass model ([simulator.md](simulator.md)) and its
drives saturate at `limits.actuator_effort`; the drives' limits are explained in
[planning.md](planning.md#the-limits), the mass model in [dynamics.md](dynamics.md). Units are in the descriptions;
array values are in the order the description gives (actuators: r1 r2 r3 alpha lambda).
"""


def _number(x: Any) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, float):
        if x.is_integer() and abs(x) < 1e6:
            return f"{x:.1f}"                     # 1.0, not 1: a double, as a parameter file should write it
        short = f"{x:g}"
        return short if float(short) == x else repr(x)
    return str(x)


def _value(x: Any) -> str:
    """A default as it would be written in a parameter file."""
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(_value(v) for v in x) + "]"
    if isinstance(x, str):
        return x if x else '""'
    return _number(x)


def ros_type(spec: ParameterSpec) -> str:
    """The ROS parameter type of the default (what the nodes declare)."""
    d = spec.default
    if isinstance(d, bool):
        return "bool"
    if isinstance(d, int):
        return "integer"
    if isinstance(d, float):
        return "double"
    if isinstance(d, str):
        return "string"
    if isinstance(d, (list, tuple)) and d:
        return ros_type(ParameterSpec(spec.name, d[0], "")) + "_array"
    raise TypeError(f"{spec.name}: no ROS parameter type for default {d!r}")


def constraint(spec: ParameterSpec) -> str:
    """The range or the allowed values, as the ParameterDescriptor states them; '' when there are none."""
    array = isinstance(spec.default, (list, tuple))
    if spec.choices:
        return ("each one of: " if array else "one of: ") + ", ".join(f"`{c}`" for c in spec.choices)
    if spec.low is not None:
        text = f"[{_number(spec.low)}, {_number(spec.high)}]"
        return f"each in {text}" if array else text
    return ""


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def group_of(name: str) -> str:
    return name.split(".", 1)[0] if "." in name else ""


def groups(specs: Sequence[ParameterSpec] = PARAMETERS) -> Dict[str, List[ParameterSpec]]:
    """Parameters by the prefix before the first dot ('' for the undotted ones), in order of first appearance."""
    out: Dict[str, List[ParameterSpec]] = {}
    for spec in specs:
        out.setdefault(group_of(spec.name), []).append(spec)
    return out


def parameters_markdown(specs: Optional[Sequence[ParameterSpec]] = None) -> str:
    """The whole page docs/parameters.md."""
    specs = PARAMETERS if specs is None else specs
    lines = ["# Parameters", "",
             f"Generated from `upu5dof_ros.config.PARAMETERS` by `{COMMAND}`; do not edit the tables by hand "
             "(`test/test_docs.py` fails when this page is stale).", "", INTRO.rstrip("\n"), ""]
    by_group = groups(specs)
    lines.append("Groups: " + " · ".join(
        f"[{g + '.*' if g else 'general'}](#{_slug(g)})" for g in by_group) + ".")
    for group, members in by_group.items():
        lines += ["", f"## {group + '.*' if group else 'general (no prefix)'}", ""]
        read_only = any(s.read_only for s in members)
        head = ["name", "type", "default", "range / choices"] + (["read-only"] if read_only else []) + ["description"]
        lines.append("| " + " | ".join(head) + " |")
        lines.append("|" + "---|" * len(head))
        for s in members:
            row = [f"`{s.name}`", ros_type(s), f"`{_value(s.default)}`", constraint(s)]
            if read_only:
                row.append("yes" if s.read_only else "")
            row.append(s.description)
            lines.append("| " + " | ".join(_cell(c) for c in row) + " |")
    return "\n".join(lines) + "\n"


def _slug(group: str) -> str:
    """The GitHub anchor of the group's heading."""
    return f"{group}" if group else "general-no-prefix"


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m upu5dof_ros.parameters_doc",
                                     description="Generate docs/parameters.md from config.PARAMETERS.")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--write", metavar="FILE", help="write the page to FILE")
    mode.add_argument("--check", metavar="FILE", help="exit 1 when FILE differs from the generated page")
    args = parser.parse_args(argv)
    text = parameters_markdown()
    if args.write:
        Path(args.write).write_text(text, encoding="utf-8")
        return 0
    if args.check:
        path = Path(args.check)
        current = path.read_text(encoding="utf-8") if path.is_file() else None
        if current != text:
            why = "missing" if current is None else "stale"
            print(f"{path} is {why}: regenerate it with `{COMMAND}`", file=sys.stderr)
            return 1
        return 0
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
