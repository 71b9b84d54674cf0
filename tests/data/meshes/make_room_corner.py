#!/usr/bin/env python3
"""Writes the CLI test's mesh fixture: room_corner.ply (a room corner, a box and a pyramid, the
same geometry as tests/mesh_registration_test.cpp's RoomCorner), room_corner_scan.xyz (3000
area-weighted samples of it with 2 mm Gaussian noise, seen from the pose in
room_corner_truth.txt, i.e. mapped by its inverse) and room_corner_init.txt (the truth
perturbed by 5 degrees and 4 cm). Deterministic (seeded); run it from this folder."""
import math
import random

quads = []
def quad(a, b, c, d):
    quads.append((a, b, c, d))

quad((0, 0, 0), (2, 0, 0), (2, 2, 0), (0, 2, 0))
quad((0, 0, 0), (0, 0, 0.75), (2, 0, 0.75), (2, 0, 0))
quad((0, 0, 0), (0, 2, 0), (0, 2, 0.75), (0, 0, 0.75))
lo, hi = (1.1, 0.4, 0.0), (1.5, 0.9, 0.6)
quad((lo[0], lo[1], 0), (lo[0], lo[1], hi[2]), (lo[0], hi[1], hi[2]), (lo[0], hi[1], 0))
quad((hi[0], lo[1], 0), (hi[0], hi[1], 0), (hi[0], hi[1], hi[2]), (hi[0], lo[1], hi[2]))
quad((lo[0], lo[1], 0), (hi[0], lo[1], 0), (hi[0], lo[1], hi[2]), (lo[0], lo[1], hi[2]))
quad((lo[0], hi[1], 0), (lo[0], hi[1], hi[2]), (hi[0], hi[1], hi[2]), (hi[0], hi[1], 0))
quad((lo[0], lo[1], hi[2]), (hi[0], lo[1], hi[2]), (hi[0], hi[1], hi[2]), (lo[0], hi[1], hi[2]))
vertices, faces, triangles = [], [], []
for q in quads:
    i = len(vertices)
    vertices += list(q)
    faces.append((i, i + 1, i + 2, i + 3))  # written as quads: the reader fans them
    triangles += [(q[0], q[1], q[2]), (q[0], q[2], q[3])]
apex = len(vertices)
vertices.append((0.6, 1.3, 0.5))
base = [(0.35, 1.05, 0), (0.85, 1.05, 0), (0.85, 1.55, 0), (0.35, 1.55, 0)]
vertices += base
for k in range(4):
    faces.append((apex, apex + 1 + k, apex + 1 + (k + 1) % 4))
    triangles.append((vertices[apex], base[k], base[(k + 1) % 4]))

with open("room_corner.ply", "w") as f:
    f.write("ply\nformat ascii 1.0\ncomment vkslam test fixture (make_room_corner.py)\n")
    f.write("element vertex %d\nproperty float x\nproperty float y\nproperty float z\n" % len(vertices))
    f.write("element face %d\nproperty list uchar int vertex_indices\nend_header\n" % len(faces))
    for v in vertices:
        f.write("%g %g %g\n" % v)
    for face in faces:
        f.write("%d %s\n" % (len(face), " ".join(str(i) for i in face)))

def sub(a, b): return [a[i] - b[i] for i in range(3)]
def cross(a, b): return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
def norm(a): return math.sqrt(sum(x * x for x in a))

def rotation(axis, deg):
    n = norm(axis); x, y, z = (c / n for c in axis)
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg)); C = 1 - c
    return [[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C]]

def matmul(A, B): return [[sum(A[i][k] * B[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
def apply(R, v): return [sum(R[i][k] * v[k] for k in range(3)) for i in range(3)]

R_true, t_true = rotation((0.2, 1, 0.3), 8.0), [0.1, -0.05, 0.08]
R_pert, t_pert = rotation((1, 0, 1), 5.0), [0.03, 0.02, -0.025]
R_init = matmul(R_pert, R_true)
t_init = [a + b for a, b in zip(apply(R_pert, t_true), t_pert)]

def write_matrix(path, R, t):
    with open(path, "w") as f:
        for i in range(3):
            f.write("%.12g %.12g %.12g %.12g\n" % (R[i][0], R[i][1], R[i][2], t[i]))
        f.write("0 0 0 1\n")

write_matrix("room_corner_truth.txt", R_true, t_true)
write_matrix("room_corner_init.txt", R_init, t_init)

rng = random.Random(20261213)
areas = [0.5 * norm(cross(sub(b, a), sub(c, a))) for a, b, c in triangles]
Rt = [[R_true[j][i] for j in range(3)] for i in range(3)]
with open("room_corner_scan.xyz", "w") as f:
    f.write("# 3000 noisy samples of room_corner.ply in the scan frame (make_room_corner.py)\n")
    for _ in range(3000):
        a, b, c = rng.choices(triangles, weights=areas)[0]
        u, v = rng.random(), rng.random()
        if u + v > 1: u, v = 1 - u, 1 - v
        p = [a[i] + u * (b[i] - a[i]) + v * (c[i] - a[i]) + rng.gauss(0, 0.002) for i in range(3)]
        q = apply(Rt, sub(p, t_true))
        f.write("%.6f %.6f %.6f\n" % tuple(q))
