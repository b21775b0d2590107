"""The built-in grounding network: a small U-Net with per-pixel attribute heads, read out by the text.

Input: RGB images resized to ``NET_INPUT`` = 56 x 96 px (H x W) plus a row-coordinate channel (it
lets the network relate an object's image extent to its ground-contact row, i.e. judge tall versus
short). Output per pixel: logits of three attribute groups of the vocabulary,

- category: background (floor, sky), robot, box, cylinder, chair, fridge, case;
- colour of a nameable object: the palette's colours;
- height class of a nameable object: none, tall, short.

The text conditions the similarity at the read-out (a product of experts over the instruction's
words): sim(x) = P(category = k | x) * P(colour = c | x, object) * P(height = h | x, object) for the
words present (k, c, h); a phrase without a category word uses P(any nameable object | x). Every
word of the vocabulary is thus grounded by dense per-pixel supervision, which trains far faster on
a CPU than a FiLM-conditioned decoder fed with sampled queries (that variant reached a held-out
mask IoU of 0.24 after 150 steps; see the README of the perception module).
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

from colf_mb.perception.objects import CATEGORIES, HEIGHT_CLASSES
from colf_mb.perception.vocabulary import COLORS, tokenize

NET_INPUT = (56, 96)
"""(H, W) [px] of the network's input; divisible by 8 (three stride-2 levels)."""
WIDTHS = (16, 24, 32, 48)
CATEGORY_CLASSES = ("background", "robot", *CATEGORIES)
HEIGHT_LABELS = ("none", *HEIGHT_CLASSES)
HEADS = {"category": len(CATEGORY_CLASSES), "colour": len(COLORS), "height": len(HEIGHT_LABELS)}


def _conv(cin: int, cout: int, stride: int = 1, dilation: int = 1) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, cout, 3, stride=stride, padding=dilation, dilation=dilation, bias=False),
        nn.BatchNorm2d(cout),
        nn.ReLU(inplace=True),
    )


class GroundingNet(nn.Module):
    def __init__(self, widths: tuple[int, ...] = WIDTHS):
        super().__init__()
        w1, w2, w3, w4 = widths
        self.config = {"widths": tuple(widths)}
        self.enc = nn.ModuleList([
            nn.Sequential(_conv(4, w1), _conv(w1, w1)),
            nn.Sequential(_conv(w1, w2, stride=2), _conv(w2, w2)),
            nn.Sequential(_conv(w2, w3, stride=2), _conv(w3, w3, dilation=2)),
            nn.Sequential(_conv(w3, w4, stride=2), _conv(w4, w4, dilation=2), _conv(w4, w4, dilation=3)),
        ])
        self.dec = nn.ModuleList([_conv(w4, w3), _conv(2 * w3, w2), _conv(2 * w2, w1), _conv(2 * w1, w1)])
        self.head = nn.Conv2d(w1, sum(HEADS.values()), 1)

    @staticmethod
    def preprocess(rgb: torch.Tensor) -> torch.Tensor:
        """uint8 images [B, H, W, 3] -> network input [B, 4, 56, 96] (RGB in [0, 1], row coordinate in [-1, 1])."""
        x = rgb.permute(0, 3, 1, 2).float() / 255.0
        if tuple(x.shape[-2:]) != NET_INPUT:
            x = F.interpolate(x, size=NET_INPUT, mode="bilinear", align_corners=False, antialias=True)
        rows = torch.linspace(-1.0, 1.0, NET_INPUT[0], device=x.device).view(1, 1, -1, 1).expand(x.shape[0], 1, *NET_INPUT)
        return torch.cat([x, rows], 1)

    def forward(self, x: torch.Tensor) -> dict[str, torch.Tensor]:
        """Attribute logits per head, each [B, classes, 56, 96]."""
        feats = []
        for stage in self.enc:
            x = stage(x)
            feats.append(x)
        y = self.dec[0](feats[3])
        for level, dec in zip((2, 1, 0), self.dec[1:]):
            y = F.interpolate(y, size=feats[level].shape[-2:], mode="bilinear", align_corners=False)
            y = dec(torch.cat([y, feats[level]], 1))
        out = self.head(y)
        return dict(zip(HEADS, out.split(list(HEADS.values()), 1)))


def parse(text: str) -> dict[str, int]:
    """Attribute indices named by ``text``: keys ``category`` (into CATEGORY_CLASSES), ``colour``
    (into COLORS), ``height`` (into HEIGHT_LABELS). At most one word per group."""
    groups = {"category": CATEGORY_CLASSES, "colour": COLORS, "height": HEIGHT_LABELS}
    out: dict[str, int] = {}
    for word in tokenize(text):
        group = next(g for g, names in groups.items() if word in names)
        if group in out and groups[group][out[group]] != word:
            raise ValueError(f"{text!r} names two {group} words ({groups[group][out[group]]}, {word}); give one")
        out[group] = groups[group].index(word)
    return out


def similarity(probs: dict[str, torch.Tensor], queries: list[dict[str, int]], image_index: torch.Tensor) -> torch.Tensor:
    """Similarities [Q, h, w] of parsed queries (:func:`parse`) on images ``image_index`` [Q], from
    the per-head probabilities [B, classes, h, w] (softmax of :meth:`GroundingNet.forward`)."""
    first_nameable = CATEGORY_CLASSES.index(CATEGORIES[0])
    out = []
    for query, b in zip(queries, image_index.tolist()):
        cat = probs["category"][b]
        sim = cat[query["category"]] if "category" in query else cat[first_nameable:].sum(0)
        if "colour" in query:
            sim = sim * probs["colour"][b, query["colour"]]
        if "height" in query:
            sim = sim * probs["height"][b, query["height"]]
        out.append(sim)
    return torch.stack(out)
