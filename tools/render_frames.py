"""render_frames.py — a picture of a synthetic dataset (handshape synth).

    blender -b --factory-startup --python-exit-code 1 --python tools/render_frames.py -- DATASET OUT.png

Runs in Blender's Python for its numpy (no bpy needed; plain python3 with
numpy works too). Top rows: for four frames, the depth image colour-mapped
(near = yellow, far = blue, no data = black) and the back-projected points
seen from the side (points within 0.9 m; ground-truth keypoints in red).
Bottom row: the neutral true surfaces of up to six subjects, palm down, at
one scale (shaded by normal), to see how the subjects differ.
"""
import json
import os
import struct
import sys
import zlib

import numpy as np


def read_png16(path):
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    pos, idat, w = 8, b"", 0
    while pos < len(data):
        n, typ = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if typ == b"IHDR":
            w, h, depth, ctype = struct.unpack(">IIBB", body[:10])
            assert depth == 16 and ctype == 0, "need 16-bit grey"
        elif typ == b"IDAT":
            idat += body
        pos += 12 + n
    raw = np.frombuffer(zlib.decompress(idat), np.uint8)
    stride = 2 * w
    rows = raw.reshape(h, stride + 1)
    out = np.zeros((h, stride), np.int32)
    prev = np.zeros(stride, np.int32)
    for y in range(h):
        f, line = rows[y, 0], rows[y, 1:].astype(np.int32)
        if f == 0:
            cur = line
        elif f == 2:
            cur = (line + prev) & 255
        else:  # 1 (sub), 3 (average), 4 (paeth): sequential in x
            cur = np.zeros(stride, np.int32)
            for x in range(stride):
                a = cur[x - 2] if x >= 2 else 0
                b = prev[x]
                c = prev[x - 2] if x >= 2 else 0
                if f == 1:
                    p = a
                elif f == 3:
                    p = (a + b) >> 1
                else:
                    pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                    p = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                cur[x] = (line[x] + p) & 255
        out[y] = cur
        prev = cur
    return (out[:, 0::2] << 8 | out[:, 1::2]).astype(np.uint16)


def read_ply_mesh(path):
    data = open(path, "rb").read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode().split("\n")
    nv = nf = 0
    for line in header:
        if line.startswith("element vertex"):
            nv = int(line.split()[2])
        if line.startswith("element face"):
            nf = int(line.split()[2])
    v = np.frombuffer(data[end:end + 12 * nv], "<f4").reshape(nv, 3).astype(np.float64)
    fb = np.frombuffer(data[end + 12 * nv:end + 12 * nv + 13 * nf], np.uint8).reshape(nf, 13)
    f = fb[:, 1:].copy().view("<i4").reshape(nf, 3)
    return v, f


def write_png_rgb(path, img):
    h, w, _ = img.shape
    raw = b"".join(b"\x00" + img[y].astype(np.uint8).tobytes() for y in range(h))

    def chunk(t, b):
        return struct.pack(">I", len(b)) + t + b + struct.pack(">I", zlib.crc32(t + b) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b"")
    open(path, "wb").write(png)


def colormap(t):
    """t in [0, 1] -> RGB (yellow -> red -> purple -> blue), uint8."""
    stops = np.array([[253, 231, 37], [240, 90, 40], [160, 30, 120], [50, 40, 150], [20, 20, 80]], float)
    t = np.clip(t, 0, 1) * (len(stops) - 1)
    i = np.minimum(t.astype(int), len(stops) - 2)
    f = (t - i)[..., None]
    return (stops[i] * (1 - f) + stops[i + 1] * f).astype(np.uint8)


def depth_panel(depth, W, H):
    h, w = depth.shape
    ys = (np.arange(H) * h // H)
    xs = (np.arange(W) * w // W)
    d = depth[ys][:, xs].astype(float) / 1000.0
    img = np.zeros((H, W, 3), np.uint8)
    valid = d > 0
    img[valid] = colormap((d[valid] - 0.25) / 1.3)
    return img


def splat(img, zbuf, px, py, z, col, r=1):
    H, W = zbuf.shape
    for dy in range(-r + 1, r):
        for dx in range(-r + 1, r):
            x, y = px + dx, py + dy
            ok = (x >= 0) & (x < W) & (y >= 0) & (y < H)
            x, y, zz, cc = x[ok], y[ok], z[ok], col[ok]
            order = np.argsort(-zz)  # far first, near overwrites
            x, y, zz, cc = x[order], y[order], zz[order], cc[order]
            nearer = zz < zbuf[y, x]
            zbuf[y[nearer], x[nearer]] = zz[nearer]
            img[y[nearer], x[nearer]] = cc[nearer]


def points_panel(depth, meta, W, H):
    intr = meta["intrinsics"]
    v, u = np.nonzero((depth > 0) & (depth < 900))
    z = depth[v, u] / 1000.0
    X = np.stack([(u - intr["cx"]) * z / intr["fx"], (v - intr["cy"]) * z / intr["fy"], z], 1)
    kp = np.array(list(meta["ground_truth"]["keypoints"].values()))
    img = np.full((H, W, 3), 255, np.uint8)
    if len(X) == 0:
        return img
    c = kp.mean(0)
    a = np.radians(70)  # seen from the side: rotate about the camera's y axis
    R = np.array([[np.cos(a), 0, -np.sin(a)], [0, 1, 0], [np.sin(a), 0, np.cos(a)]])
    P = (X - c) @ R.T
    K = (kp - c) @ R.T
    s = 0.8 * H / 0.25
    zb = np.full((H, W), np.inf)
    col = colormap((z - 0.25) / 1.3)
    splat(img, zb, (P[:, 0] * s + W / 2).astype(int), (P[:, 1] * s + H / 2).astype(int), P[:, 2], col, 2)
    zb[:] = -np.inf
    kx, ky = (K[:, 0] * s + W / 2).astype(int), (K[:, 1] * s + H / 2).astype(int)
    for dx in range(-2, 3):
        for dy in range(-2, 3):
            ok = (kx + dx >= 0) & (kx + dx < W) & (ky + dy >= 0) & (ky + dy < H)
            img[ky[ok] + dy, kx[ok] + dx] = (220, 0, 0)
    return img


def surface_panel(v, f, W, H, scale):
    # vertex normals
    n = np.zeros_like(v)
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    for k in range(3):
        np.add.at(n, f[:, k], fn)
    n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-12
    img = np.full((H, W, 3), 255, np.uint8)
    zb = np.full((H, W), np.inf)
    light = np.array([0.3, 0.3, 0.9])
    light /= np.linalg.norm(light)
    shade = np.clip(n @ light, 0, 1) * 0.8 + 0.2
    col = (np.array([230, 190, 160])[None, :] * shade[:, None]).astype(np.uint8)
    px = (v[:, 0] * scale + W / 2).astype(int)
    py = (H - 8 - (v[:, 1] + 0.02) * scale).astype(int)
    splat(img, zb, px, py, -v[:, 2], col, 2)
    return img


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    if len(argv) != 2:
        print("usage: ... -- DATASET OUT.png")
        sys.exit(2)
    ds, out = argv
    subjects = sorted(d for d in os.listdir(ds) if d.startswith("subject_"))
    frames = []
    for s in subjects:
        for fn in sorted(os.listdir(os.path.join(ds, s))):
            if fn.endswith(".json"):
                frames.append(os.path.join(ds, s, fn))
    pick = frames[:: max(1, len(frames) // 4)][:4]
    W, H = 320, 240
    rows = []
    for i in range(0, len(pick), 2):
        row = []
        for p in pick[i:i + 2]:
            meta = json.load(open(p))
            depth = read_png16(os.path.join(os.path.dirname(p), meta.get("depth", os.path.basename(p)[:-5] + ".png")))
            row += [depth_panel(depth, W, H), points_panel(depth, meta, W, H)]
        while len(row) < 4:
            row.append(np.full((H, W, 3), 255, np.uint8))
        rows.append(np.concatenate(row, 1))
    SW = 4 * W // 6
    surf = []
    for s in subjects[:6]:
        v, f = read_ply_mesh(os.path.join(ds, s, "neutral_true.ply"))
        surf.append(surface_panel(v, f, SW, 300, 300 / 0.25))
    while len(surf) < 6:
        surf.append(np.full((300, SW, 3), 255, np.uint8))
    srow = np.concatenate(surf, 1)
    srow = np.concatenate([srow, np.full((300, 4 * W - srow.shape[1], 3), 255, np.uint8)], 1)
    rows.append(srow)
    img = np.concatenate(rows, 0)
    img[:, W * 2 - 1: W * 2 + 1] = 0
    write_png_rgb(out, img)
    print("wrote", out, img.shape)


main()
