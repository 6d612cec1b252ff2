"""Multi-view geometry for the 3D-prior pretraining (GCVI and VSAG correspondences).

Frames and units: metres. Cameras are OpenCV (x right, y down, z forward);
poses are 4x4 camera-to-world (ScanNet's pose/<i>.txt; world x right, y up,
z up, floor at z = 0). Pixel coordinates follow ScanNet's intrinsics: the
centre of pixel (row r, column c) is at (u, v) = (c, r); K holds
(fx, fy, cx, cy) in that convention. Depth is z-depth in metres, 0 = none.

All functions are numpy, vectorised, and deterministic.
"""
import numpy as np

AGREE_M = 0.02  # two observations of one surface point agree within 2 cm (the paper's bound)


def pixel_grid(h, w):
    """(h*w, 2) pixel-centre coordinates (u, v), row-major."""
    v, u = np.mgrid[0:h, 0:w]
    return np.stack([u.ravel(), v.ravel()], axis=1).astype(np.float64)


def backproject(uv, z, k):
    """Pixels (n, 2) at z-depths (n,) -> camera points (n, 3)."""
    fx, fy, cx, cy = k
    return np.stack([(uv[:, 0] - cx) / fx * z, (uv[:, 1] - cy) / fy * z, z], axis=1)


def project(p_cam, k):
    """Camera points (n, 3) -> pixels (n, 2) and z (n,); z <= 0 gives non-finite pixels."""
    fx, fy, cx, cy = k
    z = p_cam[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = np.stack([fx * p_cam[:, 0] / z + cx, fy * p_cam[:, 1] / z + cy], axis=1)
    uv[~(z > 0)] = np.nan
    return uv, z


def transform(t, p):
    """4x4 rigid transform applied to points (n, 3)."""
    return p @ t[:3, :3].T + t[:3, 3]


def sample_depth(depth, uv, max_spread_m=0.1, max_spread_rel=0.1):
    """Bilinear depth at continuous pixels (n, 2); NaN outside the image, where a
    neighbour has no depth, or across a depth edge (the four neighbours spread
    more than max_spread_m + max_spread_rel * their nearest depth: a floor seen
    at a grazing angle changes depth fast from row to row without being an
    edge), so a sample never mixes two surfaces."""
    h, w = depth.shape
    out = np.full(len(uv), np.nan)
    u, v = uv[:, 0], uv[:, 1]
    ok = np.isfinite(u) & np.isfinite(v) & (u >= 0) & (v >= 0) & (u <= w - 1) & (v <= h - 1)
    if not ok.any():
        return out
    u, v = u[ok], v[ok]
    u0 = np.minimum(np.floor(u).astype(np.int64), w - 2 if w > 1 else 0)
    v0 = np.minimum(np.floor(v).astype(np.int64), h - 2 if h > 1 else 0)
    u1, v1 = np.minimum(u0 + 1, w - 1), np.minimum(v0 + 1, h - 1)
    a, b = u - u0, v - v0
    d00, d01, d10, d11 = depth[v0, u0], depth[v0, u1], depth[v1, u0], depth[v1, u1]
    stack = np.stack([d00, d01, d10, d11])
    near = stack.min(axis=0)
    good = (near > 0) & (stack.max(axis=0) - near <= max_spread_m + max_spread_rel * near)
    val = (d00 * (1 - a) * (1 - b) + d01 * a * (1 - b) + d10 * (1 - a) * b + d11 * a * b)
    val[~good] = np.nan
    out[ok] = val
    return out


def pixel_correspondences(depth_i, k_i, pose_i, depth_j, k_j, pose_j, stride=1, agree_m=AGREE_M):
    """GCVI: pixels of view i that view j sees at the same 3D point.

    Every stride-th pixel centre of i with depth is back-projected, moved into
    j's camera, projected; it is kept when it lands inside j and j's depth there
    (bilinear, never across an edge) agrees with its z within agree_m.
    Returns (uv_i (n, 2), uv_j (n, 2)) in each view's pixel coordinates."""
    h, w = depth_i.shape
    v, u = np.mgrid[0:h:stride, 0:w:stride]
    uv = np.stack([u.ravel(), v.ravel()], axis=1).astype(np.float64)
    z = depth_i[uv[:, 1].astype(np.int64), uv[:, 0].astype(np.int64)].astype(np.float64)
    uv, z = uv[z > 0], z[z > 0]
    p_i = backproject(uv, z, k_i)
    p_j = transform(np.linalg.inv(pose_j) @ pose_i, p_i)
    uv_j, z_j = project(p_j, k_j)
    d_j = sample_depth(depth_j, uv_j)
    keep = np.isfinite(d_j) & (np.abs(d_j - z_j) <= agree_m)
    return uv[keep], uv_j[keep]


def overlap(depth_i, k_i, pose_i, depth_j, k_j, pose_j, stride=4):
    """Fraction of i's valid (depth > 0) pixels, on a stride grid, that j sees (GCVI's
    pair criterion)."""
    h, w = depth_i.shape
    v, u = np.mgrid[0:h:stride, 0:w:stride]
    valid = depth_i[v, u] > 0
    if not valid.any():
        return 0.0
    uv_i, _ = pixel_correspondences(depth_i, k_i, pose_i, depth_j, k_j, pose_j, stride=stride)
    return len(uv_i) / float(valid.sum())


def frustum_box(depth, k, pose, margin_m=0.05):
    """The world-axis-aligned box around the frame's back-projected depth (the
    paper's view-frustum chunk), grown by margin_m. Returns (lo (3,), hi (3,)) or
    None when the frame has no depth."""
    h, w = depth.shape
    uv = pixel_grid(h, w)
    z = depth.ravel().astype(np.float64)
    uv, z = uv[z > 0], z[z > 0]
    if len(z) == 0:
        return None
    p = transform(pose, backproject(uv, z, k))
    return p.min(axis=0) - margin_m, p.max(axis=0) + margin_m


def voxel_downsample(points, voxel_m):
    """One point per occupied voxel (the first in input order), order preserved."""
    if len(points) == 0:
        return points
    key = np.floor(points / voxel_m).astype(np.int64)
    key -= key.min(axis=0)
    dims = key.max(axis=0) + 1
    flat = (key[:, 0] * dims[1] + key[:, 1]) * dims[2] + key[:, 2]
    _, first = np.unique(flat, return_index=True)
    return points[np.sort(first)]


def point_pixel_correspondences(points_cam, depth, k, agree_m=AGREE_M):
    """VSAG: which cloud points (camera frame) the frame sees, and where.

    A point is visible when it projects inside the image and the depth there
    (bilinear, never across an edge) agrees with its z within agree_m, i.e. it
    is not occluded. Returns (point indices (n,), pixels (n, 2))."""
    uv, z = project(points_cam.astype(np.float64), k)
    d = sample_depth(depth, uv)
    keep = np.isfinite(d) & (np.abs(d - z) <= agree_m)
    idx = np.nonzero(keep)[0]
    return idx, uv[idx]
