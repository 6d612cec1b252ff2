"""PointNet++ (Qi et al. 2017) in pure PyTorch, CPU-sized: the VSAG point encoder F_phi.

Set abstraction: farthest-point sampling picks centres, a ball query groups up
to K neighbours within a radius (the first K in index order, padded with the
first found, as the reference implementation does), a shared MLP on
(relative xyz, features) and a max-pool. Feature propagation: inverse-distance
weighting of the 3 nearest coarse points, concatenated with the skip features,
then a shared MLP, back to every input point.
Units: metres (xyz in the camera frame of the frame the chunk belongs to).
Shapes: xyz (B, N, 3), features (B, C, N).
"""
import torch
import torch.nn as nn


@torch.no_grad()
def farthest_point_sample(xyz, m):
    """(B, N, 3) -> (B, m) indices; starts at point 0, deterministic."""
    b, n, _ = xyz.shape
    idx = torch.zeros(b, m, dtype=torch.long)
    dist = torch.full((b, n), float("inf"))
    far = torch.zeros(b, dtype=torch.long)
    ar = torch.arange(b)
    for i in range(m):
        idx[:, i] = far
        c = xyz[ar, far].unsqueeze(1)                       # (B, 1, 3)
        dist = torch.minimum(dist, ((xyz - c) ** 2).sum(-1))
        far = dist.argmax(-1)
    return idx


@torch.no_grad()
def ball_query(xyz, centres, radius, k):
    """Indices (B, M, k) of the first k points (in index order) within 'radius' of
    each centre; slots beyond the count repeat the first found. A centre taken
    from xyz always finds itself."""
    n = xyz.shape[1]
    d = torch.cdist(centres, xyz)                             # (B, M, N)
    # Index for points inside, n for the rest; the k smallest keys are the first
    # k inside (topk, not a full sort or a cumsum: on a CPU this is the hot spot
    # of the whole network).
    order = torch.arange(n, dtype=torch.int32).view(1, 1, n)
    key = torch.where(d <= radius, order, torch.tensor(n, dtype=torch.int32))
    first = key.topk(min(k, n), dim=-1, largest=False, sorted=True)[0].long()
    if first.shape[-1] < k:
        first = torch.cat([first, first[..., :1].expand(*first.shape[:-1], k - first.shape[-1])], -1)
    pad = first[..., :1].expand_as(first)
    return torch.where(first == n, pad, first)


def gather(x, idx):
    """x (B, N, C), idx (B, ...) -> (B, ..., C)."""
    b = x.shape[0]
    flat = idx.reshape(b, -1)
    out = torch.gather(x, 1, flat.unsqueeze(-1).expand(-1, -1, x.shape[-1]))
    return out.reshape(*idx.shape, x.shape[-1])


def three_nn_interpolate(xyz, coarse_xyz, coarse_feat):
    """Features at xyz (B, N, 3) from coarse points (B, M, 3) / (B, C, M): inverse
    squared-distance weights of the 3 nearest (fewer when M < 3). Returns (B, C, N)."""
    k = min(3, coarse_xyz.shape[1])
    d2 = torch.cdist(xyz, coarse_xyz) ** 2                   # (B, N, M)
    d2, idx = d2.topk(k, dim=-1, largest=False)
    w = 1.0 / (d2 + 1e-8)
    w = w / w.sum(-1, keepdim=True)
    f = gather(coarse_feat.transpose(1, 2), idx)             # (B, N, k, C)
    return (f * w.unsqueeze(-1)).sum(2).transpose(1, 2)


def _mlp(channels, dims):
    layers = []
    for c_in, c_out in zip([channels] + dims[:-1], dims):
        layers += [nn.Conv2d(c_in, c_out, 1, bias=False), nn.BatchNorm2d(c_out), nn.ReLU(inplace=True)]
    return nn.Sequential(*layers)


class SetAbstraction(nn.Module):
    def __init__(self, centres, radius, k, in_channels, dims):
        super().__init__()
        self.centres, self.radius, self.k = centres, radius, k
        self.mlp = _mlp(in_channels + 3, dims)

    def forward(self, xyz, feat):
        idx = farthest_point_sample(xyz, min(self.centres, xyz.shape[1]))
        c = gather(xyz, idx)                                  # (B, M, 3)
        nb = ball_query(xyz, c, self.radius, self.k)          # (B, M, k)
        rel = (gather(xyz, nb) - c.unsqueeze(2)) / self.radius  # (B, M, k, 3)
        g = rel if feat is None else torch.cat([rel, gather(feat.transpose(1, 2), nb)], -1)
        g = self.mlp(g.permute(0, 3, 1, 2))                   # (B, C, M, k)
        return c, g.max(-1)[0]


class FeaturePropagation(nn.Module):
    def __init__(self, in_channels, dims):
        super().__init__()
        self.mlp = _mlp(in_channels, dims)

    def forward(self, xyz, skip, coarse_xyz, coarse_feat):
        f = three_nn_interpolate(xyz, coarse_xyz, coarse_feat)
        if skip is not None:
            f = torch.cat([f, skip], 1)
        return self.mlp(f.unsqueeze(-1)).squeeze(-1)


class PointNet2(nn.Module):
    """Three set-abstraction levels and three propagation levels -> (B, out, N)."""

    def __init__(self, out_channels=64, radii=(0.25, 0.6, 1.5), centres=(256, 64, 16), k=24):
        super().__init__()
        self.sa1 = SetAbstraction(centres[0], radii[0], k, 0, [32, 32, 64])
        self.sa2 = SetAbstraction(centres[1], radii[1], k, 64, [64, 64, 128])
        self.sa3 = SetAbstraction(centres[2], radii[2], k, 128, [128, 128, 256])
        self.fp3 = FeaturePropagation(256 + 128, [256, 128])
        self.fp2 = FeaturePropagation(128 + 64, [128, 64])
        self.fp1 = FeaturePropagation(64 + 3, [64, out_channels])

    def forward(self, xyz):
        # Centre each chunk so the network sees shapes, not where the camera was.
        xyz = xyz - xyz.mean(1, keepdim=True)
        l1, f1 = self.sa1(xyz, None)
        l2, f2 = self.sa2(l1, f1)
        l3, f3 = self.sa3(l2, f2)
        f2 = self.fp3(l2, f2, l3, f3)
        f1 = self.fp2(l1, f1, l2, f2)
        return self.fp1(xyz, xyz.transpose(1, 2), l1, f1)
