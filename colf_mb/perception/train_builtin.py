"""Train the built-in grounder on the simulator's own renders and measure its mask IoU.

    python -m colf_mb.perception.train_builtin [--images 4000] [--steps 1500] [--out colf_mb/assets/grounder_builtin.pt]

About 7 minutes on one shared CPU core (2026-12-12); the shipped weights are its output with the
defaults (seed 0).

Data: :class:`~colf_mb.perception.studio.Studio` renders (96 x 56 px, the onboard camera's
intrinsics and height). Training is dense: per pixel, the category, colour and height class of the
object the renderer's shape index puts there (:mod:`builtin_net`). Evaluation is by text queries on
held-out renders from another seed: a visible object's description ("yellow chair", "chair",
"tall box", "tall blue box", "green", ...), whose target is the union of every object it
describes, or a random description (often of nothing: empty target); IoU is measured through the
public 224 x 224 similarity map at threshold 0.5.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
import torch
from torch.nn import functional as F
from tqdm import tqdm

from colf_mb.perception.grounding import BUILTIN_WEIGHTS, MAP_SIZE, BuiltinGrounder
from colf_mb.perception.objects import CATEGORIES
from colf_mb.perception.vocabulary import COLORS, VOCABULARY

FORMS = (("color", "category"), ("category",), ("color",), ("height", "category"), ("color", "height", "category"))
FORM_WEIGHTS = (0.45, 0.15, 0.1, 0.15, 0.15)


def render_dataset(images: int, seed: int, views: int = 32, progress: bool = True) -> dict:
    """``images`` studio renders: rgb uint8 [M, H, W, 3], objects int8 [M, H, W], colour [M, P]."""
    from colf_mb.perception.studio import Studio

    studio = Studio(views=views, seed=seed)
    chunks = []
    for _ in tqdm(range(math.ceil(images / views)), desc="render", disable=not progress):
        chunks.append(studio.sample())
    data = {k: torch.cat([c[k] for c in chunks])[:images] for k in chunks[0]}
    data["objects"] = data["objects"].to(torch.int8)
    data["category"] = studio.category
    data["height_class"] = studio.height_class
    return data


class QuerySampler:
    """Descriptions of a dataset's images and their target masks (see module docstring)."""

    def __init__(self, data: dict, seed: int):
        self.data, self.rng = data, np.random.default_rng(seed)
        self.category = np.array(data["category"])
        self.height = np.array([h or "" for h in data["height_class"]])
        self.nameable = np.isin(self.category, CATEGORIES)

    def matches(self, words: dict, image: int) -> np.ndarray:
        """Pool objects [P] (bool) that the description ``words`` fits in ``image``."""
        colour = self.data["colour"][image].numpy()
        ok = self.nameable.copy()
        if "color" in words:
            ok &= colour == COLORS.index(words["color"])
        if "category" in words:
            ok &= self.category == words["category"]
        if "height" in words:
            ok &= self.height == words["height"]
        return ok

    def describe(self, image: int, obj: int) -> dict:
        has_height = self.height[obj] != ""
        weights = np.array([w if ("height" not in f or has_height) else 0.0 for f, w in zip(FORMS, FORM_WEIGHTS)])
        form = FORMS[self.rng.choice(len(FORMS), p=weights / weights.sum())]
        values = {"color": COLORS[int(self.data["colour"][image, obj])], "category": self.category[obj], "height": self.height[obj]}
        return {k: values[k] for k in form}

    def random_words(self) -> dict:
        words = {}
        if self.rng.random() < 0.75:
            words["color"] = COLORS[self.rng.integers(len(COLORS))]
        if self.rng.random() < 0.8 or not words:
            words["category"] = CATEGORIES[self.rng.integers(len(CATEGORIES))]
        if words.get("category") == "box" and self.rng.random() < 0.3:
            words["height"] = ("tall", "short")[self.rng.integers(2)]
        return words

    def sample(self, image: int, positive: bool) -> tuple[str, torch.Tensor]:
        """One (text, target mask [H, W] bool) for ``image``."""
        objects = self.data["objects"][image].long()
        counts = torch.bincount(objects.flatten() + 1, minlength=len(self.category) + 1)[1:].numpy()
        visible = np.flatnonzero((counts >= 3) & self.nameable)
        if positive and len(visible):
            words = self.describe(image, int(self.rng.choice(visible)))
        else:
            words = self.random_words()
        target = torch.as_tensor(np.flatnonzero(self.matches(words, image)))
        mask = torch.isin(objects, target)
        order = ("height", "color", "category")
        return " ".join(words[k] for k in order if k in words), mask


def attribute_labels(data: dict, images: torch.Tensor) -> dict[str, torch.Tensor]:
    """Per-pixel targets [B, H, W] of the three heads (see :mod:`builtin_net`); -100: ignored
    (colour and height are defined on nameable objects only)."""
    from colf_mb.perception.builtin_net import CATEGORY_CLASSES, HEIGHT_LABELS

    objects = data["objects"][images].long()
    pool_cat = torch.tensor([CATEGORY_CLASSES.index(c) for c in data["category"]])
    pool_height = torch.tensor([HEIGHT_LABELS.index(h or "none") for h in data["height_class"]])
    nameable = torch.tensor([c in CATEGORIES for c in data["category"]])
    hit = objects >= 0
    obj = objects.clamp(min=0)
    category = torch.where(hit, pool_cat[obj], 0)
    named = hit & nameable[obj]
    colour = torch.where(named, torch.gather(data["colour"][images], 1, obj.flatten(1)).view_as(obj), -100)
    height = torch.where(named, pool_height[obj], -100)
    return {"category": category, "colour": colour, "height": height}


def category_weights(data: dict, power: float = 0.5) -> torch.Tensor:
    """Median-frequency balancing of the category head, (median f / f_c) ** power: a chair's thin
    parts cover 4x fewer pixels than a box, the floor and sky 40x more."""
    from colf_mb.perception.builtin_net import HEADS

    counts = torch.zeros(HEADS["category"])
    for start in range(0, data["rgb"].shape[0], 256):
        cat = attribute_labels(data, torch.arange(start, min(start + 256, data["rgb"].shape[0])))["category"]
        counts += torch.bincount(cat.flatten(), minlength=HEADS["category"]).float()
    freq = counts / counts.sum()
    return ((freq.median() / freq.clamp(min=1e-6)) ** power).clamp(0.1, 10.0)


def attribute_loss(logits: dict[str, torch.Tensor], labels: dict[str, torch.Tensor], weight: torch.Tensor) -> torch.Tensor:
    """Cross-entropy of the three heads (category weighted by ``weight``)."""
    loss = F.cross_entropy(logits["category"], labels["category"], weight=weight)
    for head in ("colour", "height"):
        if (labels[head] >= 0).any():
            loss = loss + F.cross_entropy(logits[head], labels[head], ignore_index=-100)
    return loss


def train(data: dict, steps: int, batch_images: int = 16, lr: float = 6e-3, seed: int = 0,
          progress: bool = True) -> torch.nn.Module:
    """Dense per-pixel training of the attribute heads (random horizontal flips)."""
    from colf_mb.perception.builtin_net import GroundingNet

    torch.manual_seed(seed)
    net = GroundingNet()
    opt = torch.optim.AdamW(net.parameters(), lr=lr, weight_decay=1e-4)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=lr, total_steps=steps, pct_start=0.15)
    m = data["rgb"].shape[0]
    gen = torch.Generator().manual_seed(seed)
    weight = category_weights(data)
    bar = tqdm(range(steps), desc="train", disable=not progress)
    net.train()
    for _ in bar:
        images = torch.randint(0, m, (batch_images,), generator=gen)
        x = net.preprocess(data["rgb"][images])
        labels = attribute_labels(data, images)
        if torch.rand(1, generator=gen) < 0.5:
            x = x.flip(-1)
            labels = {k: v.flip(-1) for k, v in labels.items()}
        loss = attribute_loss(net(x), labels, weight)
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        bar.set_postfix(loss=f"{loss.item():.3f}")
    return net.eval()


@torch.no_grad()
def mask_iou(grounder, data: dict, queries_per_image: int = 4, seed: int = 123, batch: int = 64) -> dict:
    """Mask IoU of the 224 x 224 map at 0.5 against the renderer's masks (nearest-resized to 224).

    Returns ``iou_mean`` / ``iou_median`` over queries with a non-empty target, ``empty_false_positive``
    (fraction of empty-target queries where some pixel passes 0.5) and the counts."""
    sampler = QuerySampler(data, seed)
    items = [(i, *sampler.sample(i, positive=q < queries_per_image - 1)) for i in range(data["rgb"].shape[0]) for q in range(queries_per_image)]
    ious, empty_fp = [], []
    for start in range(0, len(items), batch):
        chunk = items[start:start + batch]
        rgb = data["rgb"][[c[0] for c in chunk]]
        maps = grounder.similarity(rgb, [c[1] for c in chunk]) > 0.5
        target = F.interpolate(torch.stack([c[2] for c in chunk]).float()[:, None], size=(MAP_SIZE, MAP_SIZE), mode="nearest")[:, 0] > 0.5
        for pred, tgt in zip(maps, target):
            if tgt.any():
                ious.append(float((pred & tgt).sum() / (pred | tgt).sum()))
            else:
                empty_fp.append(bool(pred.any()))
    ious_t = torch.tensor(ious)
    return {
        "iou_mean": float(ious_t.mean()), "iou_median": float(ious_t.median()), "positive_queries": len(ious),
        "empty_false_positive": float(np.mean(empty_fp)) if empty_fp else float("nan"), "empty_queries": len(empty_fp),
    }


def save(net, path: Path, metadata: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.half() if v.is_floating_point() else v for k, v in net.state_dict().items()}
    torch.save({"config": net.config, "vocabulary": VOCABULARY, "state_dict": state, "metadata": metadata}, path)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--images", type=int, default=4000, help="training renders")
    ap.add_argument("--heldout", type=int, default=512, help="held-out renders (another seed)")
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--batch-images", type=int, default=16)
    ap.add_argument("--lr", type=float, default=6e-3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", type=Path, default=BUILTIN_WEIGHTS)
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    start = time.perf_counter()
    data = render_dataset(args.images, seed=args.seed)
    heldout = render_dataset(args.heldout, seed=10_000 + args.seed)
    net = train(data, args.steps, args.batch_images, lr=args.lr, seed=args.seed)
    metrics = mask_iou(BuiltinGrounder(net=net), heldout)
    metadata = {
        "images": args.images, "heldout_images": args.heldout, "steps": args.steps, "batch_images": args.batch_images,
        "lr": args.lr, "seed": args.seed, "wall_s": round(time.perf_counter() - start, 1), "heldout": metrics,
        "date": time.strftime("%Y-%m-%d"),
    }
    save(net, args.out, metadata)
    print({"out": str(args.out), **metadata})
    return metadata


if __name__ == "__main__":
    main()
