"""A software z-buffer: filled triangles in pixel space -> an RGB image and its depth.

Pure numpy, so it runs the same on a machine with no display, no GPU and no GL library,
and gives the same bytes everywhere (a GL driver would not: the card's thumbnails are a
DVC output). Triangles are bucketed by the size of their pixel bounding box; each bucket
tests the pixel centres of its boxes at once, so a mesh of 20k small triangles costs a
few array operations, not a Python loop per triangle.
"""

from __future__ import annotations

import numpy as np

# fragments tested per vectorised step (bounds the memory of one step to ~100 MB)
_CANDIDATES_PER_STEP = 2_000_000


def rasterize(tris: np.ndarray, colours: np.ndarray, height: int, width: int,
              background: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> tuple[np.ndarray, np.ndarray]:
    """Draw triangles nearest-first: (image (H,W,3) float in [0,1], depth (H,W), inf where empty).

    ``tris`` (T,3,3): per corner the pixel column x, pixel row y (the centre of pixel
    (r, c) is (c + 0.5, r + 0.5)) and the view depth (> 0, larger is farther);
    ``colours`` in [0,1]: (T,3) one flat colour per triangle, or (T,3,3) one per corner,
    blended across the triangle (Gouraud). Depth and colour are interpolated through
    1/depth, which is affine in screen space (perspective-correct). Triangles with a corner
    at depth <= 0 (behind the eye) are dropped; both windings are drawn.
    """
    tris = np.asarray(tris, dtype=np.float64).reshape(-1, 3, 3)
    colours = np.asarray(colours, dtype=np.float64)
    if colours.ndim == 2:
        colours = np.repeat(colours[:, None], 3, axis=1)
    if colours.shape[1:] != (3, 3) or len(colours) != len(tris):
        raise ValueError(f"rasterize: {len(tris)} triangles but {len(colours)} colours")
    image = np.empty((height, width, 3))
    image[:] = background
    depth = np.full((height, width), np.inf)
    keep = (tris[:, :, 2] > 1e-6).all(axis=1) & np.isfinite(tris).all(axis=(1, 2))
    ids = np.flatnonzero(keep)
    if not ids.size:
        return image, depth
    xy = tris[ids, :, :2]
    lo = np.floor(xy.min(axis=1) - 0.5).astype(np.int64)
    hi = np.ceil(xy.max(axis=1) - 0.5).astype(np.int64)
    lo = np.maximum(lo, 0)
    hi = np.minimum(hi, [width - 1, height - 1])
    inside = (hi >= lo).all(axis=1)
    ids, lo, hi = ids[inside], lo[inside], hi[inside]
    span = hi - lo + 1
    bucket = np.ceil(np.log2(np.maximum(span, 1))).astype(np.int64)   # (n,2): box width, height
    pix_parts, z_parts, tri_parts, bary_parts = [], [], [], []
    for bx, by in np.unique(bucket, axis=0):
        sx, sy = 1 << int(bx), 1 << int(by)
        members = np.flatnonzero((bucket[:, 0] == bx) & (bucket[:, 1] == by))
        step = max(1, _CANDIDATES_PER_STEP // (sx * sy))
        for s in range(0, members.size, step):
            m = members[s:s + step]
            pix, z, which, bary = _fragments(tris[ids[m]], lo[m], hi[m], sx, sy, width)
            bary_parts.append(bary)
            pix_parts.append(pix)
            z_parts.append(z)
            tri_parts.append(ids[m][which])
    pix, z, tri, bary = (np.concatenate(p) for p in (pix_parts, z_parts, tri_parts, bary_parts))
    # one sort on pixel + depth scaled into [0, 1): nearest fragment first within each pixel
    order = np.argsort(pix + z / (z.max() * (1 + 1e-9) + 1e-300), kind="stable")
    pix, z = pix[order], z[order]
    first = np.r_[True, pix[1:] != pix[:-1]]
    win = order[first]
    flat_img, flat_depth = image.reshape(-1, 3), depth.reshape(-1)
    flat_img[pix[first]] = np.einsum("kc,kci->ki", bary[win], colours[tri[win]])
    flat_depth[pix[first]] = z[first]
    return image, depth


def _fragments(tris: np.ndarray, lo: np.ndarray, hi: np.ndarray, sx: int, sy: int,
               width: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Covered pixels of triangles (n,3,3) whose boxes [lo, hi] (n,2) fit in sx x sy pixels:
    (flat pixel index (K,), depth (K,), triangle index into ``tris`` (K,), perspective-correct
    barycentric weights (K,3))."""
    cx = lo[:, 0, None, None] + np.arange(sx)[None, None, :]   # (n,1,sx)
    cy = lo[:, 1, None, None] + np.arange(sy)[None, :, None]   # (n,sy,1)
    valid = (cx <= hi[:, 0, None, None]) & (cy <= hi[:, 1, None, None])
    px, py = cx + 0.5, cy + 0.5
    x, y, d = (tris[:, :, k] for k in range(3))
    area = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])
    flat = np.abs(area) < 1e-12
    area = np.where(flat, 1.0, area)

    def edge(i: int, j: int) -> np.ndarray:
        return ((x[:, j, None, None] - x[:, i, None, None]) * (py - y[:, i, None, None])
                - (y[:, j, None, None] - y[:, i, None, None]) * (px - x[:, i, None, None]))

    a = area[:, None, None]
    w0, w1, w2 = edge(1, 2) / a, edge(2, 0) / a, edge(0, 1) / a
    covered = valid & (w0 >= 0) & (w1 >= 0) & (w2 >= 0) & ~flat[:, None, None]
    inv = w0 / d[:, 0, None, None] + w1 / d[:, 1, None, None] + w2 / d[:, 2, None, None]
    which, r, c = np.nonzero(covered)
    rows = cy[which, r, 0]
    cols = cx[which, 0, c]
    depth = 1.0 / inv[which, r, c]
    bary = np.stack([w[which, r, c] for w in (w0, w1, w2)], axis=1) / d[which] * depth[:, None]
    return rows * width + cols, depth, which, bary


def shade(tris: np.ndarray, colour: np.ndarray, light: np.ndarray, ambient: float = 0.35) -> np.ndarray:
    """Flat two-sided Lambert shading: colours (T,3) of triangles (T,3,3) in world space.

    ``colour`` (3,) or (T,3) base colour, ``light`` (3,) direction towards the light.
    """
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-12
    light = np.asarray(light, dtype=np.float64)
    lit = ambient + (1.0 - ambient) * np.abs(n @ (light / np.linalg.norm(light)))
    return np.clip(lit[:, None] * np.broadcast_to(colour, (len(tris), 3)), 0.0, 1.0)


def shade_smooth(vertices: np.ndarray, faces: np.ndarray, colour: np.ndarray, light: np.ndarray,
                 ambient: float = 0.35) -> np.ndarray:
    """Two-sided Lambert shading at the vertices: corner colours (F,3,3) of a mesh.

    ``vertices`` (V,3) world, ``faces`` (F,3); vertex normals are the area-weighted sums of
    the normals of the faces around each vertex, so the rasteriser's blending hides facets.
    """
    vertices, faces = np.asarray(vertices, np.float64), np.asarray(faces)
    tris = vertices[faces]
    face_n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])   # length = 2 x area
    normals = np.zeros_like(vertices)
    for k in range(3):
        normals += np.stack([np.bincount(faces[:, k], face_n[:, i], len(vertices)) for i in range(3)], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True) + 1e-12
    light = np.asarray(light, dtype=np.float64)
    lit = ambient + (1.0 - ambient) * np.abs(normals @ (light / np.linalg.norm(light)))
    return np.clip(lit[faces][..., None] * np.asarray(colour, np.float64), 0.0, 1.0)


def downsample(image: np.ndarray, factor: int) -> np.ndarray:
    """Box-filter an (H*f, W*f, C) image to (H, W, C) (anti-aliasing after supersampling)."""
    if factor == 1:
        return image
    h, w = image.shape[0] // factor, image.shape[1] // factor
    return image[:h * factor, :w * factor].reshape(h, factor, w, factor, -1).mean(axis=(1, 3))
