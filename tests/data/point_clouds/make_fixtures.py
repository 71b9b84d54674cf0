#!/usr/bin/env python3
"""Writes the small point-cloud fixtures of tests/point_cloud_io_test.cpp into this folder.

Independent of vkslam's writer on purpose: the readers are checked against bytes laid out here
by hand (struct), not against their own encoder. Every file holds the same 10-point reference
cloud, point i (0-based):
  x y z        0.25 i - 1,  0.5 i + 0.125,  -0.75 i        (exact in float32)
  normal       NORMALS[i % 4]
  colour       (25 i, 255 - 20 i, 7 i) as bytes, i.e. / 255 in [0, 1]
  intensity    10 i + 0.5
Run: python3 make_fixtures.py   (rewrites the files; the output is deterministic)
"""
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))
N = 10
NORMALS = [(1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, 1.0), (0.6, 0.8, 0.0)]


def point(i):
    return (0.25 * i - 1.0, 0.5 * i + 0.125, -0.75 * i)


def normal(i):
    return NORMALS[i % 4]


def colour(i):
    return (25 * i, 255 - 20 * i, 7 * i)


def intensity(i):
    return 10.0 * i + 0.5


def f32(v):
    return struct.unpack('<f', struct.pack('<f', v))[0]


def text(v):
    """Shortest decimal that reads back to the same float32 (as the writer under test would)."""
    v = f32(v)
    for digits in range(1, 10):
        s = '%.*g' % (digits, v)
        if f32(float(s)) == v:
            return s
    return repr(v)


def write(name, data):
    with open(os.path.join(HERE, name), 'wb') as f:
        f.write(data)


def ply_ascii():
    lines = ['ply', 'format ascii 1.0', 'comment vkslam reader fixture: 10 points',
             'obj_info made_by make_fixtures.py', 'element vertex %d' % N,
             'property float x', 'property float y', 'property float z',
             'property float confidence',  # skipped
             'property float nx', 'property float ny', 'property float nz',
             'property uchar red', 'property uchar green', 'property uchar blue',
             'property float intensity', 'element face 2',
             'property list uchar int vertex_indices', 'end_header']
    for i in range(N):
        values = [text(c) for c in point(i)] + ['0.5']
        values += [text(c) for c in normal(i)] + [str(c) for c in colour(i)]
        values.append(text(intensity(i)))
        lines.append(' '.join(values))
    lines += ['3 0 1 2', '4 3 4 5 6']
    write('cloud_ascii.ply', ('\n'.join(lines) + '\n').encode())


def ply_binary_le():
    header = '\n'.join([
        'ply', 'format binary_little_endian 1.0', 'comment element before vertex with a list',
        'element camera 2', 'property float focal', 'property list uchar float distortion',
        'element vertex %d' % N,
        'property float x', 'property float y', 'property float z',
        'property uchar red', 'property uchar green', 'property uchar blue',
        'property ushort flags',  # skipped
        'property float nx', 'property float ny', 'property float nz',
        'property float scalar_intensity',
        'element face 1', 'property list uchar int vertex_indices', 'end_header']) + '\n'
    body = b''
    body += struct.pack('<fB', 500.0, 2) + struct.pack('<2f', 0.1, -0.2)
    body += struct.pack('<fB', 525.0, 0)
    for i in range(N):
        body += struct.pack('<3f', *point(i)) + struct.pack('<3B', *colour(i))
        body += struct.pack('<H', 1000 + i) + struct.pack('<3f', *normal(i))
        body += struct.pack('<f', intensity(i))
    body += struct.pack('<B3i', 3, 0, 1, 2)
    write('cloud_binary_le.ply', header.encode() + body)


def ply_binary_be():
    header = '\n'.join([
        'ply', 'format binary_big_endian 1.0', 'element vertex %d' % N,
        'property double x', 'property double y', 'property double z',
        'property list uchar int vertex_indices',  # a list inside the vertex element
        'property double nx', 'property double ny', 'property double nz',
        'property uchar red', 'property uchar green', 'property uchar blue',
        'property float intensity', 'end_header']) + '\n'
    body = b''
    for i in range(N):
        body += struct.pack('>3d', *point(i))
        body += struct.pack('>B', i % 3) + struct.pack('>%di' % (i % 3), *range(i % 3))
        body += struct.pack('>3d', *normal(i)) + struct.pack('>3B', *colour(i))
        body += struct.pack('>f', intensity(i))
    write('cloud_binary_be.ply', header.encode() + body)


def packed(i):
    r, g, b = colour(i)
    return (r << 16) | (g << 8) | b


def pcd_ascii():
    lines = ['# .PCD v0.7 - Point Cloud Data file format', 'VERSION 0.7',
             'FIELDS x y z normal_x normal_y normal_z rgb intensity _',
             'SIZE 4 4 4 4 4 4 4 4 1', 'TYPE F F F F F F F F U', 'COUNT 1 1 1 1 1 1 1 1 3',
             'WIDTH %d' % N, 'HEIGHT 1', 'VIEWPOINT 0 0 0 1 0 0 0', 'POINTS %d' % N,
             'DATA ascii']
    for i in range(N):
        rgb_as_float = struct.unpack('<f', struct.pack('<I', packed(i)))[0]
        values = [text(c) for c in point(i)] + [text(c) for c in normal(i)]
        values += ['%.9g' % rgb_as_float, text(intensity(i)), '0', '0', '0']
        lines.append(' '.join(values))
    write('cloud_ascii.pcd', ('\n'.join(lines) + '\n').encode())


def pcd_binary():
    header = '\n'.join([
        '# .PCD v0.7 - Point Cloud Data file format', 'VERSION 0.7',
        'FIELDS x y z _ rgba label intensity curvature',
        'SIZE 4 4 4 1 4 2 4 8', 'TYPE F F F U U U F F', 'COUNT 1 1 1 3 1 1 1 1',
        'WIDTH %d' % N, 'HEIGHT 1', 'VIEWPOINT 0 0 0 1 0 0 0', 'POINTS %d' % N,
        'DATA binary']) + '\n'
    body = b''
    for i in range(N):
        body += struct.pack('<3f', *point(i)) + b'\0\0\0'
        body += struct.pack('<I', 0xff000000 | packed(i)) + struct.pack('<H', 7)
        body += struct.pack('<f', intensity(i)) + struct.pack('<d', 0.01 * i)
    write('cloud_binary.pcd', header.encode() + body)


def pcd_organized():
    """4 x 3 organized, binary, x y z rgb (F); points 2, 5 and 11 are NaN (missing)."""
    width, height = 4, 3
    header = '\n'.join([
        '# .PCD v0.7 - Point Cloud Data file format', 'VERSION 0.7', 'FIELDS x y z rgb',
        'SIZE 4 4 4 4', 'TYPE F F F F', 'COUNT 1 1 1 1', 'WIDTH %d' % width,
        'HEIGHT %d' % height, 'VIEWPOINT 0 0 0 1 0 0 0', 'POINTS %d' % (width * height),
        'DATA binary']) + '\n'
    body = b''
    nan = float('nan')
    for k in range(width * height):
        u, v = k % width, k // width
        p = (nan, nan, nan) if k in (2, 5, 11) else (0.5 * u, 0.25 * v, 2.0)
        body += struct.pack('<3f', *p) + struct.pack('<I', packed(k % N))
    write('organized_nan.pcd', header.encode() + body)


def kitti():
    body = b''
    for i in range(N):
        body += struct.pack('<4f', *point(i), intensity(i))
    write('cloud.bin', body)


def xyz():
    lines = ['# x y z (3 columns)', '']
    lines += [' '.join(text(c) for c in point(i)) for i in range(N)]
    write('cloud3.xyz', ('\n'.join(lines) + '\n').encode())
    lines = ['# x y z nx ny nz', '']
    for i in range(N):
        lines.append('\t'.join(text(c) for c in point(i) + normal(i)))
    write('cloud6.txt', ('\r\n'.join(lines) + '\r\n').encode())
    lines = ['%d' % N]  # Leica PTS: point count, then x y z intensity r g b
    for i in range(N):
        lines.append(' '.join([text(c) for c in point(i)] + ['-1500'] +
                              [str(c) for c in colour(i)]))
    write('cloud7.pts', ('\n'.join(lines) + '\n').encode())


if __name__ == '__main__':
    ply_ascii()
    ply_binary_le()
    ply_binary_be()
    pcd_ascii()
    pcd_binary()
    pcd_organized()
    kitti()
    xyz()
