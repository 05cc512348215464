"""Writes the two shipped APT CL programs (run from the repository root: python docs/programs/generate.py).

- cone_frustum.apt: the cone-frustum test in the spirit of NAS 979 / ISO 10791-7, scaled to the reach: the tip
  on a circle of radius 50 mm (centred at x = 100 mm) about a cone axis tilted 10 deg from the part's z (about
  x), the tool axis along the cone's generatrix (15 deg half-angle, leaning outward), 200 points, FEDRAT 1000 mm/min.
- freeform_finish.apt: a surface-normal finishing pass over z = 6 sin(2 pi x / 160) cos(2 pi y / 200) mm,
  zig-zag rows along x in 1 mm steps (x in [40, 160] mm), 5 mm apart (y in [-50, 50] mm), the axis the normal,
  FEDRAT 2000 mm/min.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
#: Both parts are centred at x = 100 mm: away from alpha = lambda = 0, the singular slice (docs/machining.md).
CENTRE_X = 100.0


def _goto(p, n) -> str:
    return f"GOTO/{p[0]:.4f},{p[1]:.4f},{p[2]:.4f},{n[0]:.7f},{n[1]:.7f},{n[2]:.7f}"


def cone_frustum(points: int = 200) -> str:
    tilt, half, radius = math.radians(10.0), math.radians(15.0), 50.0
    Rx = np.array([[1, 0, 0], [0, math.cos(tilt), -math.sin(tilt)], [0, math.sin(tilt), math.cos(tilt)]])
    out = ["PARTNO/CONE FRUSTUM NAS 979 STYLE", "UNITS/MM", "MULTAX/ON", "CUTTER/10.0", "SPINDL/12000,CLW"]
    phi = np.linspace(0.0, 2 * math.pi, points + 1)[:-1]
    pts, axes = [], []
    for f in phi:
        radial = np.array([math.cos(f), math.sin(f), 0.0])
        p = Rx @ (radius * radial + np.array([0.0, 0.0, -20.0])) + np.array([CENTRE_X, 0.0, 0.0])
        n = Rx @ (math.cos(half) * np.array([0.0, 0.0, 1.0]) + math.sin(half) * radial)
        pts.append(p)
        axes.append(n / np.linalg.norm(n))
    out += ["RAPID", _goto(pts[0] + 20.0 * axes[0], axes[0]), "FEDRAT/1000,MMPM", _goto(pts[0], axes[0])]
    out += [_goto(p, n) for p, n in zip(pts[1:] + pts[:1], axes[1:] + axes[:1])]
    out += [_goto(pts[0] + 20.0 * axes[0], axes[0]), "END", "FINI"]
    return "\n".join(out) + "\n"


def freeform(step: float = 1.0, row: float = 5.0) -> str:
    A, Lx, Ly = 6.0, 160.0, 200.0
    out = ["PARTNO/FREEFORM SURFACE-NORMAL FINISH", "UNITS/MM", "MULTAX/ON", "CUTTER/6.0", "SPINDL/18000,CLW"]
    xs = np.arange(-60.0, 60.0 + 1e-9, step)
    ys = np.arange(-50.0, 50.0 + 1e-9, row)
    first = True
    for k, y in enumerate(ys):
        for x in (xs if k % 2 == 0 else xs[::-1]):
            z = A * math.sin(2 * math.pi * x / Lx) * math.cos(2 * math.pi * y / Ly)
            zx = A * 2 * math.pi / Lx * math.cos(2 * math.pi * x / Lx) * math.cos(2 * math.pi * y / Ly)
            zy = -A * 2 * math.pi / Ly * math.sin(2 * math.pi * x / Lx) * math.sin(2 * math.pi * y / Ly)
            n = np.array([-zx, -zy, 1.0])
            n /= np.linalg.norm(n)
            p = np.array([x + CENTRE_X, y, z])
            if first:
                out += ["RAPID", _goto(p + 20.0 * n, n), "FEDRAT/2000,MMPM"]
                first = False
            out.append(_goto(p, n))
    out += ["END", "FINI"]
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    (HERE / "cone_frustum.apt").write_text(cone_frustum())
    (HERE / "freeform_finish.apt").write_text(freeform())
