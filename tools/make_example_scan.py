#!/usr/bin/env python3
"""Writes samples/scan_example/: two tiny valid scan frames (design.md §5).

frame_0001: a 96x72 16-bit depth PNG of a crude right hand (palm ellipse +
four fingers + thumb as capsules) at ~0.45 m in front of a wall at 1.2 m,
with init keypoints; frame_0002: the same as a left hand with an 8-bit
mask. Python 3 standard library only (zlib + struct); deterministic.

    python3 tools/make_example_scan.py [out_dir]
"""
import json, math, os, struct, sys, zlib

W, H = 96, 72
FX = FY = 90.0
CX, CY = 47.5, 35.5
SCALE = 0.001  # metres per unit


def png(path, w, h, bit_depth, rows):
    """Greyscale PNG; rows are lists of ints."""
    raw = bytearray()
    for r in rows:
        raw.append(0)  # filter: none
        for v in r:
            raw += struct.pack(">H", v) if bit_depth == 16 else struct.pack("B", v)

    def chunk(t, d):
        c = struct.pack(">I", len(d)) + t + d
        return c + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)

    data = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, bit_depth, 0, 0, 0, 0))
    data += chunk(b"IDAT", zlib.compress(bytes(raw), 9)) + chunk(b"IEND", b"")
    with open(path, "wb") as f:
        f.write(data)


def seg_dist(p, a, b):
    ab = [b[i] - a[i] for i in range(2)]
    ap = [p[i] - a[i] for i in range(2)]
    t = max(0.0, min(1.0, (ap[0] * ab[0] + ap[1] * ab[1]) / (ab[0] ** 2 + ab[1] ** 2)))
    return math.hypot(ap[0] - t * ab[0], ap[1] - t * ab[1])


def hand_depth(mirror):
    """Metric hand shape in camera x, y at depth z0; returns depth rows, mask rows, keypoints."""
    z0 = 0.45
    s = -1.0 if mirror else 1.0
    wrist = (0.0, 0.06)
    fingers = {  # base, tip (metres, camera x right / y down); thumb on -x for the right hand
        "index-finger": ((-0.025, -0.01), (-0.032, -0.085)),
        "middle-finger": ((-0.005, -0.015), (-0.006, -0.095)),
        "ring-finger": ((0.015, -0.012), (0.02, -0.085)),
        "pinky-finger": ((0.032, -0.005), (0.042, -0.065)),
        "thumb": ((-0.035, 0.03), (-0.075, -0.01)),
    }
    depth, mask = [], []
    for v in range(H):
        drow, mrow = [], []
        for u in range(W):
            x = (u - CX) * z0 / FX * s
            y = (v - CY) * z0 / FY
            inside = ((x / 0.045) ** 2 + ((y - 0.02) / 0.05) ** 2) <= 1.0
            for base, tip in fingers.values():
                if seg_dist((x, y), base, tip) < 0.009:
                    inside = True
            if inside:
                bulge = 0.012 * math.sqrt(max(0.0, 1 - (x / 0.06) ** 2 - ((y - 0.02) / 0.1) ** 2))
                drow.append(int(round((z0 - bulge) / SCALE)))
                mrow.append(255)
            else:
                drow.append(1200)
                mrow.append(0)
        depth.append(drow)
        mask.append(mrow)
    kp = {"wrist": [s * wrist[0], wrist[1], z0]}
    for name, (base, tip) in fingers.items():
        kp[name + "-tip"] = [s * tip[0], tip[1], z0]
        kp[name + "-metacarpal"] = [s * base[0], base[1], z0]
    return depth, mask, kp


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "samples", "scan_example")
    os.makedirs(out, exist_ok=True)
    for idx, left in ((1, False), (2, True)):
        name = "frame_%04d" % idx
        depth, mask, kp = hand_depth(left)
        png(os.path.join(out, name + ".png"), W, H, 16, depth)
        meta = {
            "format": "handshape.scan/1",
            "intrinsics": {"width": W, "height": H, "fx": FX, "fy": FY, "cx": CX, "cy": CY},
            "depth_scale": SCALE,
            "hand": "left" if left else "right",
            "subject": "example",
            "init": {"keypoints": kp},
        }
        if left:
            png(os.path.join(out, name + "_mask.png"), W, H, 8, mask)
        with open(os.path.join(out, name + ".json"), "w") as f:
            json.dump(meta, f, indent=1, sort_keys=True)
            f.write("\n")
    print("wrote", out)


if __name__ == "__main__":
    main()
