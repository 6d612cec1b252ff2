"""floc's multi-frame observation model (the paper's Ours_m) and the learned fusion (Ours_f).

F3Loc's multi-view design at CPU scale (docs/training.md, "Multi-frame model"):
  * FrameFeatureNet: per frame, the mono network's trunk (MonoTrunk; its stem,
    layer1 and layer2, so a mono or pretrained trunk's weights load into it)
    with a small top-down path to stride 2, then attention within each image
    column (a masked softmax over rows) -> one feature vector per column,
    upsampled to 160 columns: (B, C, 1, 160).
  * plane_sweep: the reference frame's column k at depth hypothesis d is the
    upright-camera point (x, z) = (d * x_n(k), d); each source frame's relative
    planar pose moves it into that camera, where it projects to a continuous
    column position; the source's column features are sampled there by 1-D
    linear interpolation. Cost = per-channel variance across the views that see
    the point (the reference always does), plus one channel with the fraction of
    source views that do: (B, C + 1, 128, 160).
  * CostNet: a small 2-D U-Net over (depth, column) -> one logit per cell;
    softmax over depth -> (B, 1, 128, 160) probabilities, which in memory is the
    mono network's (B, 128, 1, 160) layout.
  * SelectionNet (F3Loc's "comp"): the 3 source frames' relative poses (9
    numbers) plus the mean mono and mean multi-view depth -> two weights; the
    fused distribution is w_mv * P_mv + w_mono * P_mono(resized to 160 columns).

Runtime split (OpenCV 4.6 dnn has no grid_sample): FrameFeatureNet and CostNet
are exported as ONNX graphs; plane_sweep runs in C++ (core/plane_sweep.h)
between them and SelectionNet (a tiny MLP, BatchNorm folded) runs in C++ from
JSON weights. Every function here that C++ mirrors says so.

Frames and units: camera z-depths in metres; poses are planar (x forward,
y left, yaw CCW, metres / radians) as core::Pose2 in the body frame of the
upright camera, whose x_n = (u - cx) / fx axis points right (so body y = -x).
"""

import torch
import torch.nn as nn
import torch.nn.functional as F

from .model import NUM_DEPTHS, MonoTrunk, depth_hypotheses

MV_COLUMNS = 160
NUM_SOURCES = 3


def column_xn(cams, columns=MV_COLUMNS):
    """(B, 6) cameras (fx fy cx cy width height of the original image) -> (B, columns)
    x_n of each column centre, u = (k + 0.5) * width / columns (core ColumnBearings)."""
    k = torch.arange(columns, dtype=torch.float64, device=cams.device) + 0.5
    c = cams.to(torch.float64)
    u = k[None] * c[:, 4:5] / columns
    return ((u - c[:, 2:3]) / c[:, 0:1]).to(torch.float32)


def sweep_coordinates(xn, rel_poses, depths, columns=MV_COLUMNS):
    """Where the reference's columns land in each source frame.

    xn: (B, W) reference column x_n; rel_poses: (B, S, 3) each source's pose in the
    reference's body frame (x, y, yaw); depths: (D,) metres.
    Returns (pos, valid): (B, S, D, W) continuous source column index (column k's
    centre at k) and a 0/1 float mask, 1 where the point is in front of the source
    camera (z > 1 cm) and within [0, columns - 1]. Mirrors core::SweepCoordinates.
    The source cameras share the reference's intrinsics, so x_n maps to a column as
    k = (x_n * fx + cx) * columns / width - 0.5, i.e. k = a * x_n + b with the
    reference's own x_n(k) line inverted.
    """
    b, w = xn.shape
    d = depths.view(1, 1, -1, 1)                                  # (1, 1, D, 1)
    px = d * torch.ones_like(xn).view(b, 1, 1, w)                 # body x = z
    py = -d * xn.view(b, 1, 1, w)                                 # body y = -x
    tx = rel_poses[..., 0].view(b, -1, 1, 1)
    ty = rel_poses[..., 1].view(b, -1, 1, 1)
    c = torch.cos(rel_poses[..., 2]).view(b, -1, 1, 1)
    s = torch.sin(rel_poses[..., 2]).view(b, -1, 1, 1)
    # Source body coordinates: R(yaw)^T (p - t).
    qx = c * (px - tx) + s * (py - ty)
    qy = -s * (px - tx) + c * (py - ty)
    z = qx
    front = z > 0.01
    xs = -qy / torch.where(front, z, torch.ones_like(z))
    # x_n is affine in the column index: x_n(k) = x0 + k * dx.
    x0 = xn[:, 0].view(b, 1, 1, 1)
    dx = ((xn[:, -1] - xn[:, 0]) / (w - 1)).view(b, 1, 1, 1)
    pos = (xs - x0) / dx
    valid = front & (pos >= 0) & (pos <= columns - 1)
    return torch.where(valid, pos, torch.zeros_like(pos)), valid.to(xn.dtype)


def sample_columns(feat, pos, valid):
    """1-D linear interpolation of feat (B, C, W) at pos (B, D, W) -> (B, C, D, W),
    zero where valid is 0. Mirrors core::SampleColumns."""
    b, c, w = feat.shape
    _, dn, wn = pos.shape
    lo = pos.floor().clamp(0, w - 1)
    frac = (pos - lo).unsqueeze(1)
    lo_i = lo.long()
    hi_i = (lo_i + 1).clamp(max=w - 1)
    idx_lo = lo_i.view(b, 1, dn * wn).expand(b, c, dn * wn)
    idx_hi = hi_i.view(b, 1, dn * wn).expand(b, c, dn * wn)
    f_lo = feat.gather(2, idx_lo).view(b, c, dn, wn)
    f_hi = feat.gather(2, idx_hi).view(b, c, dn, wn)
    return (f_lo * (1 - frac) + f_hi * frac) * valid.unsqueeze(1)


def plane_sweep(ref_feat, src_feats, xn, rel_poses, depths):
    """Variance cost volume. ref_feat (B, C, 1, W); src_feats (B, S, C, 1, W);
    returns (B, C + 1, D, W): channels 0..C-1 the variance across the views that see
    each (depth, column) cell, channel C the fraction of source views that do.
    Mirrors core::PlaneSweepCost."""
    b, c, _, w = ref_feat.shape
    s = src_feats.shape[1]
    dn = depths.numel()
    pos, valid = sweep_coordinates(xn, rel_poses, depths, w)      # (B, S, D, W)
    ref = ref_feat[:, :, 0, :].unsqueeze(2)                       # (B, C, 1, W)
    total = ref.expand(b, c, dn, w).clone()
    total_sq = (ref * ref).expand(b, c, dn, w).clone()
    count = torch.ones(b, 1, dn, w, dtype=ref_feat.dtype)
    for i in range(s):
        f = sample_columns(src_feats[:, i, :, 0, :], pos[:, i], valid[:, i])
        total = total + f
        total_sq = total_sq + f * f
        count = count + valid[:, i].unsqueeze(1)
    mean = total / count
    var = (total_sq / count - mean * mean).clamp_min(0)
    return torch.cat([var, (count - 1) / s], dim=1)


class FrameFeatureNet(nn.Module):
    """Gravity-aligned 5-channel image + mask -> (B, C, 1, 160) column features."""

    def __init__(self, input_h=128, input_w=160, channels=32, columns=MV_COLUMNS):
        super().__init__()
        if input_h % 8 or input_w % 8:
            raise ValueError(f"input {input_h}x{input_w} must be a multiple of 8")
        if columns % (input_w // 2):
            raise ValueError(f"{columns} columns are not a multiple of the stride-2 width {input_w // 2}")
        self.trunk = MonoTrunk("layer2")
        self.lat2 = nn.Conv2d(128, 64, 1)
        self.up2 = nn.ConvTranspose2d(64, 64, 2, 2)              # stride 8 -> 4
        self.lat1 = nn.Conv2d(64, 64, 1)
        self.up1 = nn.ConvTranspose2d(64, 64, 2, 2)              # stride 4 -> 2
        self.lat0 = nn.Conv2d(64, 64, 1)
        self.fuse = nn.Sequential(nn.Conv2d(64, channels, 3, 1, 1, bias=False),
                                  nn.BatchNorm2d(channels), nn.ReLU(inplace=True))
        self.score = nn.Conv2d(channels, 1, 1)
        self.mask_pool = nn.AvgPool2d(2, 2)
        up = columns // (input_w // 2)
        self.col_up = nn.ConvTranspose2d(channels, channels, (1, up), (1, up)) if up > 1 else None
        self.out = nn.Conv2d(channels, channels, 1)
        self.input_h, self.input_w, self.channels, self.columns = input_h, input_w, channels, columns

    def freeze_trunk(self):
        """Keeps the trunk as loaded: no gradients, BatchNorm statistics fixed (eval mode
        whatever train() says). What a trunk shared with the mono network needs."""
        for p in self.trunk.parameters():
            p.requires_grad_(False)
        self.trunk_frozen = True
        self.trunk.eval()
        return self

    def train(self, mode=True):
        super().train(mode)
        if getattr(self, "trunk_frozen", False):
            self.trunk.eval()
        return self

    def forward(self, image, mask):
        s0, s1, s2 = self.trunk.stages(image)
        return self.columns_from_stages(s0, s1, s2, mask)

    def columns_from_stages(self, s0, s1, s2, mask):
        """The head above the trunk: the trunk's stride-2, -4 and -8 features -> columns."""
        x = self.up2(self.lat2(s2)) + self.lat1(s1)
        x = self.up1(x) + self.lat0(s0)
        f = self.fuse(x)                                          # (B, C, H/2, W/2)
        m = self.mask_pool(mask)
        a = torch.softmax(self.score(f), dim=2) * m               # attention down each column
        a = a / (a.sum(dim=2, keepdim=True) + 1e-4)
        col = (f * a).sum(dim=2, keepdim=True)                    # (B, C, 1, W/2)
        if self.col_up is not None:
            col = self.col_up(col)
        return self.out(col)                                      # (B, C, 1, 160)


def trunk_prefix_mismatch(deep_trunk, trunk):
    """Names of 'trunk''s parameters and buffers that differ from the same-named ones of
    'deep_trunk' (a mono trunk that may have layer3 on top); [] when 'trunk' is exactly
    'deep_trunk''s stem, layer1 and layer2, i.e. the two compute the same stages."""
    deep = deep_trunk.state_dict()
    return [k for k, v in trunk.state_dict().items()
            if k not in deep or deep[k].shape != v.shape or not torch.equal(deep[k], v)]


class SharedFrameGraph(nn.Module):
    """One pass of the mono network's trunk serving both networks: (image, mask) ->
    (the mono network's (1, 128, 1, 40) probabilities, the multi-view (1, C, 1, 160)
    column features). Valid only when the multi-view network's trunk is the mono trunk's
    prefix (trained with it frozen: config model.shared_trunk); raises ValueError
    otherwise. Exported as frame.onnx of a shared-trunk fused model, whose manifest then
    names the mono output (multiview.frame_mono_output)."""

    def __init__(self, mono, frame):
        super().__init__()
        bad = trunk_prefix_mismatch(mono.trunk, frame.trunk)
        if bad:
            raise ValueError(f"the multi-view trunk is not the mono trunk: {len(bad)} tensors "
                             f"differ (first {bad[:3]})")
        if mono.trunk.layer3 is None:
            raise ValueError("the mono trunk must be deeper than layer2 to share it")
        self.mono, self.frame = mono, frame

    def forward(self, image, mask):
        s0, s1, s2, s3 = self.mono.trunk.stages(image)
        prob = self.mono.head(s3, self.mono.mask_pool(mask))
        return prob, self.frame.columns_from_stages(s0, s1, s2, mask)


def _block(cin, cout, stride=1):
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.BatchNorm2d(cout),
                         nn.ReLU(inplace=True))


class CostNet(nn.Module):
    """(B, C + 1, D, W) cost volume -> (B, 1, D, W) probabilities over depth.
    A 3-level U-Net with additive skips (no Concat: one less importer risk)."""

    def __init__(self, in_channels, width=16):
        super().__init__()
        self.inc = _block(in_channels, width)
        self.down1 = nn.Sequential(_block(width, 2 * width, 2), _block(2 * width, 2 * width))
        self.down2 = nn.Sequential(_block(2 * width, 2 * width, 2), _block(2 * width, 2 * width))
        self.up2 = nn.ConvTranspose2d(2 * width, 2 * width, 2, 2)
        self.dec1 = _block(2 * width, 2 * width)
        self.up1 = nn.ConvTranspose2d(2 * width, width, 2, 2)
        self.dec0 = _block(width, width)
        self.head = nn.Conv2d(width, 1, 3, 1, 1)

    def forward(self, cost):
        x0 = self.inc(cost)
        x1 = self.down1(x0)
        x2 = self.down2(x1)
        y1 = self.dec1(self.up2(x2) + x1)
        y0 = self.dec0(self.up1(y1) + x0)
        return torch.softmax(self.head(y0), dim=2)


class MultiViewNet(nn.Module):
    """The whole multi-view network: 4 frames (the reference last) -> (B, 1, 128, 160)."""

    def __init__(self, input_h=128, input_w=160, channels=32, cost_width=16):
        super().__init__()
        self.frame = FrameFeatureNet(input_h, input_w, channels)
        self.cost = CostNet(channels + 1, cost_width)
        self.register_buffer("depths", depth_hypotheses())
        self.input_h, self.input_w = input_h, input_w

    def forward(self, images, masks, cams, rel_poses):
        """images (B, 4, 5, H, W), masks (B, 4, 1, H, W), cams (B, 6) (one camera per
        chunk), rel_poses (B, 3, 3): frames 0..2 in frame 3's body frame."""
        b, n = images.shape[:2]
        feats = self.frame(images.flatten(0, 1), masks.flatten(0, 1))
        feats = feats.view(b, n, *feats.shape[1:])
        xn = column_xn(cams, feats.shape[-1])
        cost = plane_sweep(feats[:, -1], feats[:, :-1], xn, rel_poses, self.depths)
        return self.cost(cost)

    def expectation(self, prob):
        """(B, 1, D, W) or (B, D, 1, W) -> (B, W) expected depth and std, metres."""
        p = prob.reshape(prob.shape[0], NUM_DEPTHS, -1)
        d = self.depths.view(1, -1, 1)
        mean = (p * d).sum(1)
        var = (p * (d - mean.unsqueeze(1)) ** 2).sum(1)
        return mean, var.clamp_min(0).sqrt()


def resize_columns(prob, columns=MV_COLUMNS):
    """(B, D, 1, C) -> (B, D, 1, columns): linear interpolation between column centres
    (column k of 'columns' at source index (k + 0.5) * C / columns - 0.5, clamped to
    [0, C - 1]). Mirrors core::ResizeColumns."""
    c = prob.shape[-1]
    pos = ((torch.arange(columns, dtype=torch.float64) + 0.5) * c / columns - 0.5).clamp(0, c - 1)
    lo = pos.floor().long().clamp(max=c - 1)
    hi = (lo + 1).clamp(max=c - 1)
    frac = (pos - lo.to(torch.float64)).to(prob.dtype)
    return prob[..., lo] * (1 - frac) + prob[..., hi] * frac


def selection_features(rel_poses, mono_mean, mv_mean):
    """F3Loc's comp-net input: 9 relative-pose numbers (x, y, yaw of each source in the
    reference frame) + mean mono depth + mean multi-view depth -> (B, 11)."""
    return torch.cat([rel_poses.flatten(1), mono_mean.mean(1, keepdim=True),
                      mv_mean.mean(1, keepdim=True)], dim=1)


class SelectionNet(nn.Module):
    """MLP 11-64-64-2 with BatchNorm and ReLU; softmax -> (w_mono, w_mv)."""

    def __init__(self, hidden=64):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(11, hidden), nn.BatchNorm1d(hidden), nn.ReLU(),
                                 nn.Linear(hidden, hidden), nn.BatchNorm1d(hidden), nn.ReLU(),
                                 nn.Linear(hidden, 2))

    def forward(self, x):
        return torch.softmax(self.net(x), dim=1)

    def folded(self):
        """Eval-mode weights with each BatchNorm folded into the Linear before it:
        [(W, b), (W, b), (W, b)] as nested lists (what C++ runs, core::SelectionMlp)."""
        layers = []
        mods = list(self.net)
        i = 0
        while i < len(mods):
            lin = mods[i]
            w = lin.weight.detach().double()
            bias = lin.bias.detach().double()
            if i + 1 < len(mods) and isinstance(mods[i + 1], nn.BatchNorm1d):
                bn = mods[i + 1]
                g = bn.weight.detach().double() / torch.sqrt(bn.running_var.double() + bn.eps)
                w = w * g[:, None]
                bias = (bias - bn.running_mean.double()) * g + bn.bias.detach().double()
                i += 3
            else:
                i += 1
            layers.append({"weight": w.tolist(), "bias": bias.tolist()})
        return layers


def fuse(w, p_mono160, p_mv):
    """w (B, 2) = (w_mono, w_mv); both distributions (B, D, 1, 160) -> fused (B, D, 1, 160)."""
    return w[:, 0].view(-1, 1, 1, 1) * p_mono160 + w[:, 1].view(-1, 1, 1, 1) * p_mv


def hard_rule_uses_mono(positions):
    """F3Loc's eval rule: mono when the variance of the 4 frames' (x, y) positions sums
    below 0.005 m^2. positions (B, 4, 2) in any common frame -> (B,) bool."""
    return positions.var(dim=1, unbiased=False).sum(dim=1) < 0.005


def mv_loss(pred, target, shape_weight=20.0):
    """The mono loss (L1 + w * (1 - cosine)) over the 160 columns."""
    l1 = (pred - target).abs().mean()
    cos = F.cosine_similarity(pred, target, dim=1).mean()
    return l1 + shape_weight * (1.0 - cos), l1
