"""Encoder/decoder networks for the Regularized AutoEncoder (``rae.py``).

Two architectures (VOILA, Karnan et al. 2022, Sec. IV-A; RAE, Ghosh et al. 2019):
- ``small_conv``: 4 stride-2 convs (CPU profiles, 64 px, latent ~50).
- ``resnet18``: a ResNet-18 encoder (He et al. 2016, BasicBlock x [2, 2, 2, 2]) and a mirrored
  upsampling decoder (the paper's profile: 256 px, latent 512). Written here because torchvision is
  not a dependency.
Images enter as float32 ``[B, 3, R, R]`` in [0, 1]; decoders return the same shape via a sigmoid.
"""

from __future__ import annotations

import torch
from torch import nn


def _conv_out_side(resolution_px: int, n_halvings: int, arch: str) -> int:
    factor = 2**n_halvings
    if resolution_px % factor:
        raise ValueError(f"rae arch {arch!r} needs resolution_px divisible by {factor}, got {resolution_px}")
    return resolution_px // factor


# --------------------------------------------------------------------------------------------- small conv
class SmallConvEncoder(nn.Module):
    """[B, 3, R, R] -> [B, latent_dim]; R divisible by 16."""

    def __init__(self, resolution_px: int, latent_dim: int, channels: tuple[int, ...] = (32, 64, 128, 256)):
        super().__init__()
        layers: list[nn.Module] = []
        c_in = 3
        for c_out in channels:
            layers += [nn.Conv2d(c_in, c_out, 4, stride=2, padding=1), nn.ReLU(inplace=True)]
            c_in = c_out
        self.convs = nn.Sequential(*layers)
        side = _conv_out_side(resolution_px, len(channels), "small_conv")
        self.fc = nn.Linear(c_in * side * side, latent_dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.fc(self.convs(x).flatten(1))


class SmallConvDecoder(nn.Module):
    """[B, latent_dim] -> [B, 3, R, R] in [0, 1]; mirror of :class:`SmallConvEncoder`."""

    def __init__(self, resolution_px: int, latent_dim: int, channels: tuple[int, ...] = (256, 128, 64, 32)):
        super().__init__()
        self.side = _conv_out_side(resolution_px, len(channels), "small_conv")
        self.c0 = channels[0]
        self.fc = nn.Linear(latent_dim, self.c0 * self.side * self.side)
        layers: list[nn.Module] = []
        for c_in, c_out in zip(channels, channels[1:] + (3,), strict=True):
            layers += [nn.ConvTranspose2d(c_in, c_out, 4, stride=2, padding=1), nn.ReLU(inplace=True)]
        layers[-1] = nn.Sigmoid()  # last layer: image in [0, 1], no ReLU
        self.deconvs = nn.Sequential(*layers)

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        h = torch.relu(self.fc(z)).view(-1, self.c0, self.side, self.side)
        return self.deconvs(h)


# ------------------------------------------------------------------------------------------------ resnet18
class BasicBlock(nn.Module):
    """ResNet BasicBlock: two 3x3 convs with batch norm and an identity / 1x1 projection shortcut."""

    def __init__(self, c_in: int, c_out: int, stride: int = 1):
        super().__init__()
        self.conv1 = nn.Conv2d(c_in, c_out, 3, stride=stride, padding=1, bias=False)
        self.bn1 = nn.BatchNorm2d(c_out)
        self.conv2 = nn.Conv2d(c_out, c_out, 3, padding=1, bias=False)
        self.bn2 = nn.BatchNorm2d(c_out)
        self.shortcut: nn.Module = nn.Identity()
        if stride != 1 or c_in != c_out:
            self.shortcut = nn.Sequential(nn.Conv2d(c_in, c_out, 1, stride=stride, bias=False), nn.BatchNorm2d(c_out))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = torch.relu(self.bn1(self.conv1(x)))
        return torch.relu(self.bn2(self.conv2(h)) + self.shortcut(x))


class ResNet18Encoder(nn.Module):
    """ResNet-18 trunk + global average pool + linear: [B, 3, R, R] -> [B, latent_dim]; R divisible by 32."""

    def __init__(self, resolution_px: int, latent_dim: int):
        super().__init__()
        _conv_out_side(resolution_px, 5, "resnet18")
        self.stem = nn.Sequential(
            nn.Conv2d(3, 64, 7, stride=2, padding=3, bias=False),
            nn.BatchNorm2d(64),
            nn.ReLU(inplace=True),
            nn.MaxPool2d(3, stride=2, padding=1),
        )
        stages = []
        c_in = 64
        for c_out, stride in ((64, 1), (128, 2), (256, 2), (512, 2)):
            stages += [BasicBlock(c_in, c_out, stride), BasicBlock(c_out, c_out)]
            c_in = c_out
        self.stages = nn.Sequential(*stages)
        self.fc = nn.Linear(512, latent_dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = self.stages(self.stem(x))
        return self.fc(h.mean(dim=(2, 3)))


class ResNet18Decoder(nn.Module):
    """[B, latent_dim] -> [B, 3, R, R]: linear to 512 x R/32 x R/32, then 5 x (upsample 2x + BasicBlock)."""

    def __init__(self, resolution_px: int, latent_dim: int):
        super().__init__()
        self.side = _conv_out_side(resolution_px, 5, "resnet18")
        self.fc = nn.Linear(latent_dim, 512 * self.side * self.side)
        blocks: list[nn.Module] = []
        c_in = 512
        for c_out in (256, 128, 64, 64, 32):
            blocks += [nn.Upsample(scale_factor=2, mode="nearest"), BasicBlock(c_in, c_out)]
            c_in = c_out
        self.blocks = nn.Sequential(*blocks)
        self.out = nn.Conv2d(c_in, 3, 3, padding=1)

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        h = torch.relu(self.fc(z)).view(-1, 512, self.side, self.side)
        return torch.sigmoid(self.out(self.blocks(h)))


ARCHS = {
    "small_conv": (SmallConvEncoder, SmallConvDecoder),
    "resnet18": (ResNet18Encoder, ResNet18Decoder),
}


def build(arch: str, resolution_px: int, latent_dim: int) -> tuple[nn.Module, nn.Module]:
    """(encoder, decoder) for ``arch``; unknown arch -> ValueError listing the valid ones."""
    if arch not in ARCHS:
        raise ValueError(f"unknown rae arch {arch!r}; choose one of {sorted(ARCHS)}")
    enc_cls, dec_cls = ARCHS[arch]
    return enc_cls(resolution_px, latent_dim), dec_cls(resolution_px, latent_dim)
