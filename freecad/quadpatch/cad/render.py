"""render_png(): a headless picture of the decomposition, drawn by a small numpy rasteriser.

Why not OpenCASCADE's tessellator or FreeCAD's renderer: BRepMesh needs minutes
on thousands of many-span B-spline faces, and the 3D view needs a display.
The faces' own control nets are sampled instead (every cell of our surfaces is
a Bezier piece), leftover triangles are drawn as they are, and a z-buffer with
Lambert shading writes an RGB PNG with zlib.

Two styles: ``patches`` (each patch its own colour, leftovers in theirs: what
the decomposition did) and ``zebra`` (neutral grey, lit, with the stripes of a
striped environment reflected in the surface: what a CAD user inspects for
smoothness -- stripes run on smoothly across a tangent-continuous seam and
break at a crease or a kink).
"""
from __future__ import annotations

import struct
import zlib

import numpy as np

from .. import colours

LEFTOVER = np.array(colours.LEFTOVER)
BACKGROUND = np.array([1.0, 1.0, 1.0])


def _bezier_cells(face, samples):
    """Sample a Bezier-stitched B-spline face into triangles; None if it is not one."""
    s = face.Surface
    if s.TypeId != "Part::GeomBSplineSurface":
        return None
    pu, pv = s.UDegree, s.VDegree
    um, vm = s.getUMultiplicities(), s.getVMultiplicities()
    if s.isURational() or s.isVRational() or pu != pv or pu not in (1, 3):
        return None
    # multiplicity below the degree = a removed knot, put back by bezier_poles
    for mults, knots, periodic in ((um, s.getUKnots(), s.isUPeriodic()), (vm, s.getVKnots(), s.isVPeriodic())):
        steps = np.diff(knots)
        if any(not (1 <= m <= pu) for m in mults[1:-1]) or np.ptp(steps) > 1e-12 * max(1.0, steps.max()):
            return None
        if periodic and mults[0] != pu:
            return None
    from .patchsurface import SurfaceNet, bezier_poles
    poles = np.array([[(p.x, p.y, p.z) for p in row] for row in s.getPoles()])
    net = SurfaceNet(pu, poles, list(um), list(vm), list(s.getUKnots()), list(s.getVKnots()),
                     s.isUPeriodic(), s.isVPeriodic())
    P = bezier_poles(net)
    m = (P.shape[0] - 1) // pu
    n = (P.shape[1] - 1) // pv
    t = np.linspace(0.0, 1.0, samples + 1)
    from math import comb
    Bu = np.array([comb(pu, k) * t ** k * (1 - t) ** (pu - k) for k in range(pu + 1)])
    Bv = np.array([comb(pv, k) * t ** k * (1 - t) ** (pv - k) for k in range(pv + 1)])
    iu = np.arange(m)[:, None] * pu + np.arange(pu + 1)[None, :]
    iv = np.arange(n)[:, None] * pv + np.arange(pv + 1)[None, :]
    C = P[iu[:, None, :, None], iv[None, :, None, :]]          # (m, n, pu+1, pv+1, 3)
    S = np.einsum("aq,br,mnabk->mnqrk", Bu, Bv, C)             # (m, n, s+1, s+1, 3)
    a = S[:, :, :-1, :-1].reshape(-1, 3)
    b = S[:, :, 1:, :-1].reshape(-1, 3)
    c = S[:, :, 1:, 1:].reshape(-1, 3)
    d = S[:, :, :-1, 1:].reshape(-1, 3)
    return np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])


def _face_triangles(face, samples):
    tris = _bezier_cells(face, samples)
    if tris is not None:
        return tris
    if face.Surface.TypeId == "Part::GeomPlane" and len(face.Vertexes) == 3 and len(face.Edges) == 3:
        return np.array([[(v.X, v.Y, v.Z) for v in face.Vertexes]])
    pts, tri = face.tessellate(max(face.BoundBox.DiagonalLength / 20.0, 1e-9))
    if not tri:
        return np.zeros((0, 3, 3))
    P = np.array([(p.x, p.y, p.z) for p in pts])
    return P[np.asarray(tri)]


def _camera(view, up):
    """Unit view direction d (towards the viewer), and right and up vectors (3,) float of the picture."""
    d = np.asarray(view, dtype=float)
    d /= np.linalg.norm(d)
    up = np.asarray(up, dtype=float) / np.linalg.norm(up)
    if abs(np.dot(up, d)) > 0.95:
        up = np.array([0.0, 1.0, 0.0])
    right = np.cross(up, d)
    right /= np.linalg.norm(right)
    return d, right, np.cross(d, right)


def _project(tris, w, h, d, right, up2):
    """Pixel coordinates px, py and depth pz, each (K, 3) float, of triangles (K, 3, 3) fitted to w x h.

    Larger pz is nearer the viewer; the picture is centred with a margin.
    """
    pts = tris.reshape(-1, 3)
    lo, hi = pts.min(0), pts.max(0)
    rel = pts - (lo + hi) / 2
    x = rel @ right
    y = rel @ up2
    z = rel @ d
    x = x - (x.max() + x.min()) / 2
    y = y - (y.max() + y.min()) / 2
    span = max(x.max() - x.min(), (y.max() - y.min()) * w / h, 1e-300)
    scale = 0.92 * w / span
    return (x * scale + w / 2).reshape(-1, 3), (h / 2 - y * scale).reshape(-1, 3), z.reshape(-1, 3)


def _shaded(tris, rgb, d, right, up2):
    """(K, 3) float colours rgb (K, 3) shaded by a light near the viewer, lit the same on both sides."""
    nrm = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    nl = np.linalg.norm(nrm, axis=1)
    nrm = np.divide(nrm, nl[:, None], out=np.zeros_like(nrm), where=nl[:, None] > 0)
    light = d + 0.6 * up2 + 0.3 * right
    light /= np.linalg.norm(light)
    shade = 0.28 + 0.72 * np.abs(nrm @ light)
    return np.clip(rgb * shade[:, None], 0, 1)


def _zebra(tris, d, right, up2, stripes=14):
    """(K, 3) float colours: grey, lit as _shaded, darkened where the reflected view ray meets a dark stripe.

    The environment is a sphere of horizontal bands (in the picture's up
    direction); each triangle shows the band its mirror direction points at.
    """
    nrm = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    nl = np.linalg.norm(nrm, axis=1)
    nrm = np.divide(nrm, nl[:, None], out=np.zeros_like(nrm), where=nl[:, None] > 0)
    nrm *= np.where(nrm @ d < 0, -1.0, 1.0)[:, None]           # facing the viewer
    mirror = 2.0 * (nrm @ d)[:, None] * nrm - d
    band = np.floor(stripes * (np.arcsin(np.clip(mirror @ up2, -1, 1)) / np.pi + 0.5)).astype(np.int64)
    grey = np.where(band % 2 == 0, 0.92, 0.18)
    return _shaded(tris, np.repeat(grey[:, None], 3, axis=1), d, right, up2)


def _covered(ids, px, py, pz, x0, y0, bw, area, w):
    """The pixels (q,) int that triangles ids cover (of their bounding boxes), depth (q,) float and triangle (q,) int.

    Only the nearest triangle per pixel is kept.
    """
    a = area[ids]
    rep = np.repeat(ids, a)
    off = np.arange(len(rep)) - np.repeat(np.cumsum(a) - a, a)
    qx = x0[rep] + off % bw[rep]
    qy = y0[rep] + off // bw[rep]
    cx, cy = qx + 0.5, qy + 0.5
    ax, ay = px[rep, 0], py[rep, 0]
    bx, by = px[rep, 1], py[rep, 1]
    ex, ey = px[rep, 2], py[rep, 2]
    den = (by - ey) * (ax - ex) + (ex - bx) * (ay - ey)
    ok = np.abs(den) > 1e-12
    den = np.where(ok, den, 1.0)
    l1 = ((by - ey) * (cx - ex) + (ex - bx) * (cy - ey)) / den
    l2 = ((ey - ay) * (cx - ex) + (ax - ex) * (cy - ey)) / den
    l3 = 1 - l1 - l2
    eps = -1e-6
    inside = ok & (l1 >= eps) & (l2 >= eps) & (l3 >= eps)
    zz = l1 * pz[rep, 0] + l2 * pz[rep, 1] + l3 * pz[rep, 2]
    pix = (qy * w + qx)[inside]
    zz = zz[inside]
    tri_id = rep[inside]
    order = np.lexsort((-zz, pix))
    pix, zz, tri_id = pix[order], zz[order], tri_id[order]
    first = np.ones(len(pix), bool)
    first[1:] = pix[1:] != pix[:-1]
    return pix[first], zz[first], tri_id[first]


def _zbuffer(px, py, pz, w, h):
    """(w h,) int: the nearest triangle at each pixel (row-major), -1 for none.

    Triangles whose bounding box covers a quarter of the picture or more are
    left out; the rest are drawn in chunks of bounded pixel count (memory).
    """
    x0 = np.clip(np.floor(px.min(1)).astype(np.int64), 0, w - 1)
    x1 = np.clip(np.ceil(px.max(1)).astype(np.int64), 0, w - 1)
    y0 = np.clip(np.floor(py.min(1)).astype(np.int64), 0, h - 1)
    y1 = np.clip(np.ceil(py.max(1)).astype(np.int64), 0, h - 1)
    bw = x1 - x0 + 1
    area = bw * (y1 - y0 + 1)
    keep = (area > 0) & (area < w * h // 4)
    best = np.full(w * h, -np.inf)
    owner = np.full(w * h, -1, np.int64)
    idx_all = np.flatnonzero(keep)
    chunk_pixels = 4_000_000
    start = 0
    cum = np.cumsum(area[idx_all])
    while start < len(idx_all):
        base = cum[start - 1] if start else 0
        stop = max(int(np.searchsorted(cum, base + chunk_pixels, side="right")), start + 1)
        pix, zz, tri_id = _covered(idx_all[start:stop], px, py, pz, x0, y0, bw, area, w)
        better = zz > best[pix]
        best[pix[better]] = zz[better]
        owner[pix[better]] = tri_id[better]
        start = stop
    return owner


def rasterise(tris, colours, size=(960, 720), view=(1.0, -1.6, 0.9), up=(0.0, 0.0, 1.0), style="patches"):
    """RGB image (h, w, 3) float of triangles (K, 3, 3) with per-triangle colours (K, 3) (or zebra stripes)."""
    w, h = size
    img = np.tile(BACKGROUND, (h, w, 1))
    if len(tris) == 0:
        return img
    d, right, up2 = _camera(view, up)
    px, py, pz = _project(tris, w, h, d, right, up2)
    col = _zebra(tris, d, right, up2) if style == "zebra" else _shaded(tris, colours, d, right, up2)
    owner = _zbuffer(px, py, pz, w, h)
    hit = owner >= 0
    flat = img.reshape(-1, 3)
    flat[hit] = col[owner[hit]]
    return img


def write_png(path, img):
    """Minimal RGB PNG writer (zlib), so no imaging library is needed."""
    a = (np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)
    h, w, _ = a.shape
    raw = b"".join(b"\x00" + a[r].tobytes() for r in range(h))

    def chunk(kind, data):
        c = struct.pack(">I", len(data)) + kind + data
        return c + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b"")
    with open(path, "wb") as fh:
        fh.write(png)


STYLES = ("patches", "zebra")


def render_png(shape, face_patch, path, size=(960, 720), samples=None, view=(1.0, -1.6, 0.9), up=(0.0, 0.0, 1.0),
               style="patches", colour_of_patch=None):
    """Draw ``shape``: each patch face in its own colour and leftover-triangle faces in theirs, or in zebra style.

    face_patch: one entry per ``shape.Faces`` (patch index, or -1 for a
    triangle), as returned by build_shape.  style: one of STYLES.
    colour_of_patch: palette index per patch (colours.colour_indices, as the
    3D view colours them), or None for colours.patch_colour.  The picture is
    written atomically.
    """
    if style not in STYLES:
        raise ValueError(f"style must be one of {', '.join(STYLES)}, got {style!r}")
    from ..atomic import atomic_write
    faces = shape.Faces
    if len(face_patch) != len(faces):
        raise ValueError(f"face_patch has {len(face_patch)} entries but the shape has {len(faces)} faces")
    if samples is None:
        # about half a million triangles at most: finer than the pixels of a big mesh anyway
        cells = 0
        for f, p in zip(faces, face_patch):
            if p >= 0 and f.Surface.TypeId == "Part::GeomBSplineSurface":
                cells += max(1, len(f.Surface.getUKnots()) - 1) * max(1, len(f.Surface.getVKnots()) - 1)
        finest, budget = (8, 1_000_000) if style == "zebra" else (3, 250_000)   # stripes need fine normals
        samples = int(max(1, min(finest, (budget / max(1, cells)) ** 0.5)))
    all_tris, all_cols = [], []
    for f, p in zip(faces, face_patch):
        t = _face_triangles(f, samples)
        if len(t) == 0:
            continue
        all_tris.append(t)
        all_cols.append(np.tile(colours.face_rgb([p], colour_of_patch)[0], (len(t), 1)))
    tris = np.concatenate(all_tris) if all_tris else np.zeros((0, 3, 3))
    cols = np.concatenate(all_cols) if all_cols else np.zeros((0, 3))
    img = rasterise(tris, cols, size=size, view=view, up=up, style=style)
    atomic_write(path, lambda p: write_png(p, img), ".png", empty_message=f"nothing was written to {path}")
    return path
