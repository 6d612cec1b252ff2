"""floc's mono observation network: gravity-aligned RGB -> 40 column depth distributions.

F3Loc's mono design at CPU scale (see docs/training.md):
  * input: a 5-channel image (normalised R, G, B and the two camera-ray channels
    x_n = (u - cx) / fx, y_n = (v - cy) / fy of each input pixel's centre in the
    original camera, so one network serves every field of view), plus a 1-channel
    validity mask from gravity alignment (1 = the pixel saw the camera image);
  * trunk: a ResNet-family encoder (MonoTrunk), randomly initialised; it is the
    piece the 3D-prior pretraining (GCVI / VSAG) trains and the multi-view network
    shares, so it lives in its own module with stable parameter names;
  * head: column attention. Queries are the masked vertical means of the feature
    columns (upsampled to 40 columns) plus learned position codes; keys and values
    are every feature position plus a learned 2-D position code; one attention
    layer; 1x1 convs to 128 logits per column; softmax over the 128 depth
    hypotheses (F3Loc's spacing, 0.1-15 m uniform in d^-0.2).
The forward pass returns the probabilities, shape (B, 128, 1, 40); expected depth
and its spread are computed outside the graph (both in torch and in C++), which
keeps the exported graph within what OpenCV 4.6's ONNX importer computes right.

Every op here is chosen for that importer (toolchain notes): 4-D NCHW tensors,
1x1 convs for Q/K/V, BatchNorm (no LayerNorm), the query scaled before the q.k
product, masked means as sums over (f * m) divided by (sum m + eps), and the
exact masked softmax softmax(l) * m / (sum + eps).
"""
import math

import torch
import torch.nn as nn
import torch.nn.functional as F
import torchvision

NUM_COLUMNS = 40
NUM_DEPTHS = 128
D_MIN, D_MAX = 0.1, 15.0


def depth_hypotheses(n=NUM_DEPTHS, d_min=D_MIN, d_max=D_MAX):
    """F3Loc's depth planes: uniform in d^-0.2 from d_min to d_max (metres)."""
    return torch.linspace(d_min ** -0.2, d_max ** -0.2, n) ** -5.0


class MonoTrunk(nn.Module):
    """ResNet-18 family encoder with 5 input channels.

    depth: 'layer2' (stride 8, 128 ch), 'layer3' (stride 16, 256 ch) or
    'layer3d' (layer3 without its stride, so stride 8, 256 ch; torchvision's
    BasicBlock has no dilation). Parameter names follow
    torchvision's resnet18 (conv1, bn1, layer1, ...), so checkpoints of the
    pretraining UNet's encoder load with strict=True.
    """

    def __init__(self, depth="layer3d", in_channels=5, width=64):
        super().__init__()
        if depth not in ("layer2", "layer3", "layer3d"):
            raise ValueError(f"unknown trunk depth {depth!r}")
        r = torchvision.models.resnet18(weights=None)
        if depth == "layer3d":
            r.layer3[0].conv1.stride = (1, 1)
            r.layer3[0].downsample[0].stride = (1, 1)
        if width != 64:
            raise ValueError("only width 64 is implemented")
        self.depth = depth
        self.conv1 = nn.Conv2d(in_channels, 64, 7, 2, 3, bias=False)
        self.bn1, self.relu, self.maxpool = r.bn1, r.relu, r.maxpool
        self.layer1, self.layer2 = r.layer1, r.layer2
        self.layer3 = r.layer3 if depth != "layer2" else None
        self.out_channels = 128 if depth == "layer2" else 256
        self.stride = 16 if depth == "layer3" else 8

    def forward(self, x):
        x = self.maxpool(self.relu(self.bn1(self.conv1(x))))
        x = self.layer2(self.layer1(x))
        if self.layer3 is not None:
            x = self.layer3(x)
        return x

    def stages(self, x):
        """Features after the stem and each stage (for the pretraining UNet)."""
        s0 = self.relu(self.bn1(self.conv1(x)))        # stride 2
        s1 = self.layer1(self.maxpool(s0))             # stride 4
        s2 = self.layer2(s1)                           # stride 8
        out = [s0, s1, s2]
        if self.layer3 is not None:
            out.append(self.layer3(s2))                # stride 8 or 16
        return out


class ColumnAttentionHead(nn.Module):
    """Feature map + mask -> (B, 128, 1, 40) depth probabilities."""

    def __init__(self, in_channels, feat_h, feat_w, channels=128, columns=NUM_COLUMNS,
                 depths=NUM_DEPTHS):
        super().__init__()
        if columns % feat_w != 0:
            raise ValueError(f"{columns} columns are not a multiple of the feature width {feat_w}")
        up = columns // feat_w
        self.channels = channels
        self.reduce = nn.Sequential(nn.Conv2d(in_channels, channels, 3, 1, 1, bias=False),
                                    nn.BatchNorm2d(channels), nn.ReLU(inplace=True))
        # Learned upsampling of the columns (no Resize node; imports as Deconvolution).
        self.up = nn.ConvTranspose2d(channels, channels, (1, up), (1, up)) if up > 1 else None
        self.mask_pool = None  # set from the trunk stride in MonoNet
        self.query_pos = nn.Parameter(torch.randn(1, channels, 1, columns) * 0.1)
        self.key_pos = nn.Parameter(torch.randn(1, channels, feat_h, feat_w) * 0.1)
        self.q = nn.Conv2d(channels, channels, 1)
        self.k = nn.Conv2d(channels, channels, 1)
        self.v = nn.Conv2d(channels, channels, 1)
        self.norm = nn.BatchNorm2d(channels)
        self.mlp = nn.Sequential(nn.Conv2d(channels, channels, 1), nn.BatchNorm2d(channels),
                                 nn.ReLU(inplace=True), nn.Conv2d(channels, depths, 1))
        self.scale = 1.0 / math.sqrt(channels)
        self.feat_h, self.feat_w, self.columns = feat_h, feat_w, columns

    def forward(self, feat, mask):
        # feat: (B, C_in, h, w); mask: (B, 1, h, w) in [0, 1].
        f = self.reduce(feat)
        b, c, h, w = f.shape
        eps = 1e-4
        # Queries: masked vertical mean of each column, then upsampled to 40.
        col = (f * mask).sum(dim=2, keepdim=True) / (mask.sum(dim=2, keepdim=True) + eps)
        if self.up is not None:
            col = self.up(col)
        query = col + self.query_pos                                  # (B, C, 1, 40)
        kv = f + self.key_pos                                         # (B, C, h, w)
        q = self.q(query * self.scale).reshape(b, c, self.columns).transpose(1, 2)  # (B, 40, C)
        k = self.k(kv).reshape(b, c, h * w)                           # (B, C, N)
        v = self.v(kv).reshape(b, c, h * w).transpose(1, 2)           # (B, N, C)
        logits = torch.matmul(q, k)                                   # (B, 40, N)
        m = mask.reshape(b, 1, h * w)
        a = torch.softmax(logits, dim=2) * m
        a = a / (a.sum(dim=2, keepdim=True) + eps)
        out = torch.matmul(a, v)                                      # (B, 40, C)
        out = out.transpose(1, 2).reshape(b, c, 1, self.columns)
        x = self.norm(out + query)
        return torch.softmax(self.mlp(x), dim=1)                      # (B, 128, 1, 40)


class MonoNet(nn.Module):
    """The whole mono network. forward(image5, mask) -> probabilities (B, 128, 1, 40)."""

    def __init__(self, input_h=120, input_w=160, trunk="layer3d", head_channels=128):
        super().__init__()
        self.trunk = MonoTrunk(trunk)
        s = self.trunk.stride
        fh, fw = math.ceil(input_h / s), math.ceil(input_w / s)
        if input_h % s or input_w % s:
            raise ValueError(f"input {input_h}x{input_w} must be a multiple of the stride {s}")
        self.mask_pool = nn.AvgPool2d(s, s)
        self.head = ColumnAttentionHead(self.trunk.out_channels, fh, fw, head_channels)
        self.register_buffer("depths", depth_hypotheses())
        self.input_h, self.input_w = input_h, input_w

    def forward(self, image, mask):
        return self.head(self.trunk(image), self.mask_pool(mask))

    def expectation(self, prob):
        """(B, 128, 1, 40) probabilities -> (B, 40) expected depth and std, metres."""
        p = prob[:, :, 0, :]
        d = self.depths.view(1, -1, 1)
        mean = (p * d).sum(1)
        var = (p * (d - mean.unsqueeze(1)) ** 2).sum(1)
        return mean, var.clamp_min(0).sqrt()


def depth_loss(pred, target, shape_weight=20.0):
    """F3Loc's loss: L1 + w * (1 - cosine similarity) over the 40 columns."""
    l1 = (pred - target).abs().mean()
    cos = F.cosine_similarity(pred, target, dim=1).mean()
    return l1 + shape_weight * (1.0 - cos), l1
