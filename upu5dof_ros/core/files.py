"""YAML files the package reads (parameter files, measurements, paths): numbers in every YAML spelling.

PyYAML's safe loader follows YAML 1.1, where a float needs a dot: `1e-05` and `2E3` are strings there (YAML 1.2
and every ROS 2 parser read them as numbers). NumberLoader reads them as floats too.
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Mapping, Optional, Tuple

import yaml

from .errors import ConfigError


class NumberLoader(yaml.SafeLoader):
    """yaml.SafeLoader that also reads exponent forms without a dot (1e-05, -2E+3, .5e1) as floats."""


NumberLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


def read_yaml_file(path: str | Path, error: type = ConfigError, keys: Optional[Tuple[str, ...]] = None,
                   required: Tuple[str, ...] = ()) -> Any:
    """The YAML document of the file `path` (OSError when it cannot be read). `error(message)` (an exception
    class) is raised when it is not YAML or not UTF-8 text and, given `keys`, when it is not a mapping holding
    every `required` key and no key outside `keys`; each message starts with the path."""
    try:
        with open(path, encoding="utf-8") as fh:
            data = yaml.load(fh, Loader=NumberLoader)
    except yaml.YAMLError as exc:
        raise error(f"{path}: not a YAML file ({str(exc).splitlines()[0]})") from None
    except UnicodeDecodeError:
        raise error(f"{path}: not a YAML file (not UTF-8 text)") from None
    if keys is not None:
        if not isinstance(data, Mapping) or any(k not in data for k in required):
            optional = ", ".join(repr(k) for k in keys if k not in required)
            raise error(f"{path}: expected a mapping" + (f" with {', '.join(map(repr, required))}" if required else "")
                        + (f" (and optionally {optional})" if optional else ""))
        unknown = sorted(str(k) for k in set(data) - set(keys))
        if unknown:
            raise error(f"{path}: unknown key(s) {', '.join(unknown)}")
    return data
