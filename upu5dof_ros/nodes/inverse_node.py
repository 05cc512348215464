"""upu5dof_inverse's entry point (setup.py's console script, `python -m upu5dof_ros.nodes.inverse_node`): the node
itself is nodes/inverse/ (node.py assembles one module per input)."""
from __future__ import annotations

import sys

from .inverse.node import InverseNode, main

__all__ = ["InverseNode", "main"]

if __name__ == "__main__":
    sys.exit(main())
