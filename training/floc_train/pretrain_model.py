"""F_theta for the 3D-prior pretraining: the mono network's trunk inside a ResNet-UNet.

The encoder IS floc_train.model.MonoTrunk (same class, same parameter names), so
after pretraining its state_dict loads into MonoNet.trunk with strict=True; the
decoder and the projection heads are discarded. The decoder upsamples the
trunk's deepest stage back to stride 2 with skip connections (Pri3D's and the
paper's UNet-style backbone), giving a dense per-pixel feature map.

Losses (PointInfoNCE, Xie et al. 2020, temperature 0.07):
  * GCVI: pixel features of view i against those of view j at pixel
    correspondences; every other correspondence of the batch is a negative.
  * VSAG: pixel features (through a projection head) against PointNet++ point
    features (through one) at pixel-point correspondences.
"""
import torch
import torch.nn as nn
import torch.nn.functional as F

from .model import MonoTrunk
from .pointnet2 import PointNet2


def point_info_nce(a, b, tau=0.07):
    """PointInfoNCE over matched rows: a[i] <-> b[i] positive, b[k != i] negatives.
    a, b: (M, D), L2-normalised here. Returns the mean over i of
    -log(exp(a_i.b_i / tau) / sum_k exp(a_i.b_k / tau))."""
    a = F.normalize(a, dim=1)
    b = F.normalize(b, dim=1)
    logits = a @ b.t() / tau
    return F.cross_entropy(logits, torch.arange(len(a)))


def _block(c_in, c_out):
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, 1, 1, bias=False), nn.BatchNorm2d(c_out),
                         nn.ReLU(inplace=True), nn.Conv2d(c_out, c_out, 3, 1, 1, bias=False),
                         nn.BatchNorm2d(c_out), nn.ReLU(inplace=True))


class UNet(nn.Module):
    """MonoTrunk encoder + a skip-connected decoder -> (B, feat_dim, H/2, W/2)."""

    def __init__(self, trunk="layer3", feat_dim=64):
        super().__init__()
        self.trunk = MonoTrunk(trunk)
        deep = self.trunk.out_channels
        self.dec2 = _block(deep + 128, 128)   # -> stride 8
        self.dec1 = _block(128 + 64, 64)      # -> stride 4
        self.dec0 = _block(64 + 64, 64)       # -> stride 2
        self.out = nn.Conv2d(64, feat_dim, 1)
        self.feat_dim = feat_dim

    def forward(self, x):
        s = self.trunk.stages(x)
        s0, s1, s2 = s[0], s[1], s[2]
        y = _up(s[3], s2) if len(s) > 3 else s2
        y = self.dec2(torch.cat([y, s2], 1))
        y = self.dec1(torch.cat([_up(y, s1), s1], 1))
        y = self.dec0(torch.cat([_up(y, s0), s0], 1))
        return self.out(y)


def _up(x, like):
    return F.interpolate(x, size=like.shape[-2:], mode="bilinear", align_corners=False)


def sample_features(fmap, uv, image_hw):
    """Bilinear features at pixel centres uv (n, 2) (pixel c's centre at u = c) of
    one image of size image_hw, from its feature map (C, h, w) covering the same
    extent. Returns (n, C)."""
    h, w = image_hw
    g = torch.empty(1, 1, len(uv), 2)
    g[0, 0, :, 0] = (uv[:, 0] + 0.5) / w * 2 - 1
    g[0, 0, :, 1] = (uv[:, 1] + 0.5) / h * 2 - 1
    f = F.grid_sample(fmap.unsqueeze(0), g, mode="bilinear", align_corners=False)
    return f[0, :, 0, :].t()


def _head(c_in, c_out):
    return nn.Sequential(nn.Linear(c_in, c_in), nn.ReLU(inplace=True), nn.Linear(c_in, c_out))


class PretrainNet(nn.Module):
    """The UNet, PointNet++ and the VSAG projection heads."""

    def __init__(self, trunk="layer3", feat_dim=64, point_dim=64, proj_dim=64):
        super().__init__()
        self.unet = UNet(trunk, feat_dim)
        self.points = PointNet2(point_dim)
        self.pix_proj = _head(feat_dim, proj_dim)
        self.pt_proj = _head(point_dim, proj_dim)

    @property
    def trunk(self):
        return self.unet.trunk
