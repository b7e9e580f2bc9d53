#!/usr/bin/env python3
"""Draws the simulated worlds under assets/ as course .map files (10 m x 10 m at
0.05 m, origin (-5, -5)); walls are log odds 100, the inside free (-100), the outside
unknown (0). Run from the crate root: python3 assets/make_arenas.py

hex_arena.map   the Looper arena: a hexagon like the course's, with three boxes so it is
                not symmetric.
dungeon.map     the Dungeon Explorer arena: four rooms, doors and a corridor in a
                5 m x 4 m box, about the size of the course's exploration arena,
                turned 10 degrees about the start: a real arena's walls do not lie on
                the map's cell boundaries (walls exactly on them are a degenerate case
                for a grid likelihood, see README).
"""
import math

RES, N, ORIGIN = 0.05, 200, -5.0


def write(path, wall, inside):
    rows = []
    for j in range(N):
        row = []
        for i in range(N):
            x, y = ORIGIN + (i + 0.5) * RES, ORIGIN + (j + 0.5) * RES
            row.append("100" if wall(x, y) else ("-100" if inside(x, y) else "0"))
        rows.append(" ".join(row) + " ")
    with open(path, "w") as f:
        f.write(f"{ORIGIN:g} {ORIGIN:g} {N} {N} {RES:g}\n")
        f.write("\n".join(rows) + "\n")


# --- Looper: a hexagon -------------------------------------------------------------
CX, CY, APOTHEM, WALL = 0.5, 0.5, 1.55, 0.10
BOXES = [(1.55, 0.95, 0.20, 0.20), (-0.55, -0.15, 0.30, 0.15), (0.45, 1.75, 0.25, 0.10)]


def hex_dist(x, y):
    """Largest projection on the six edge normals (the hexagon's 'radius' at a point)."""
    return max((x - CX) * math.cos(a) + (y - CY) * math.sin(a)
               for a in [math.radians(30 + 60 * k) for k in range(6)])


def in_box(x, y, boxes):
    return any(abs(x - bx) <= w / 2 and abs(y - by) <= h / 2 for bx, by, w, h in boxes)


write("assets/hex_arena.map",
      lambda x, y: APOTHEM <= hex_dist(x, y) <= APOTHEM + WALL
      or (hex_dist(x, y) < APOTHEM and in_box(x, y, BOXES)),
      lambda x, y: hex_dist(x, y) < APOTHEM)

# --- Dungeon Explorer: rooms and corridors ------------------------------------------
# Walls as segments (x0, y0, x1, y1), 0.1 m thick; doors are gaps between segments.
X0, Y0, X1, Y1, T = -1.0, -1.0, 4.0, 3.0, 0.10
SEGMENTS = [
    (X0, Y0, X1, Y0), (X0, Y1, X1, Y1), (X0, Y0, X0, Y1), (X1, Y0, X1, Y1),  # outer box
    (X0, 1.0, 0.0, 1.0), (0.7, 1.0, 2.5, 1.0),      # room A | room C, door x 0.0-0.7
    (1.5, Y0, 1.5, -0.6), (1.5, 0.1, 1.5, 1.0),     # room A | room B, door y -0.6-0.1
    (2.5, 1.0, 2.5, 1.8), (2.5, 2.5, 2.5, Y1),      # room C | room D, door y 1.8-2.5
    (2.5, 1.0, 3.0, 1.0), (3.7, 1.0, X1, 1.0),      # room B | room D, door x 3.0-3.7
    (2.2, 0.0, X1, 0.0),                            # splits room B: a corridor below
]
PILLARS = [(0.5, 2.0, 0.3, 0.3), (3.3, 2.3, 0.2, 0.4)]


def near_segment(x, y):
    for x0, y0, x1, y1 in SEGMENTS:
        if min(x0, x1) - T / 2 <= x <= max(x0, x1) + T / 2 and min(y0, y1) - T / 2 <= y <= max(y0, y1) + T / 2:
            return True
    return False


TURN = math.radians(10.0)


def arena(x, y):
    """World point to arena coordinates (the arena is turned by TURN about the origin)."""
    c, s = math.cos(TURN), math.sin(TURN)
    return c * x + s * y, -s * x + c * y


write("assets/dungeon.map",
      lambda x, y: near_segment(*arena(x, y)) or in_box(*arena(x, y), PILLARS),
      lambda x, y: X0 < arena(x, y)[0] < X1 and Y0 < arena(x, y)[1] < Y1)
