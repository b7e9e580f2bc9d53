#!/usr/bin/env python3
"""Draws assets/hex_arena.map: the Looper arena, a hexagon like the course's with two
boxes so the arena is not symmetric. 10 m x 10 m at 0.05 m, origin (-5, -5); walls are
log odds 100, inside free (-100), outside unknown (0). Re-run from the crate root (python3 assets/make_hex_arena.py) to regenerate."""
import math

RES, N, ORIGIN = 0.05, 200, -5.0
CX, CY, APOTHEM, WALL = 0.5, 0.5, 1.55, 0.10
BOXES = [(1.55, 0.95, 0.20, 0.20), (-0.55, -0.15, 0.30, 0.15), (0.45, 1.75, 0.25, 0.10)]


def hex_dist(x, y):
    """Largest projection on the six edge normals (the hexagon's 'radius' at a point)."""
    return max((x - CX) * math.cos(a) + (y - CY) * math.sin(a)
               for a in [math.radians(30 + 60 * k) for k in range(6)])


def in_box(x, y):
    return any(abs(x - bx) <= w / 2 and abs(y - by) <= h / 2 for bx, by, w, h in BOXES)


rows = []
for j in range(N):
    row = []
    for i in range(N):
        x, y = ORIGIN + (i + 0.5) * RES, ORIGIN + (j + 0.5) * RES
        d = hex_dist(x, y)
        if APOTHEM <= d <= APOTHEM + WALL or (d < APOTHEM and in_box(x, y)):
            row.append("100")
        elif d < APOTHEM:
            row.append("-100")
        else:
            row.append("0")
    rows.append(" ".join(row) + " ")
with open("assets/hex_arena.map", "w") as f:
    f.write(f"{ORIGIN:g} {ORIGIN:g} {N} {N} {RES:g}\n")
    f.write("\n".join(rows) + "\n")
