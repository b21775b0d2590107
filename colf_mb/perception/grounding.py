"""Text-image grounding: a similarity map at 224 x 224 from (RGB image, text).

Contract of every :class:`Grounder`: ``similarity(rgb, texts)`` takes uint8 images [B, H, W, 3]
(any H, W >= 8; a single [H, W, 3] image is accepted as B = 1) and one text per image (or one
text for all) and returns similarities in [0, 1], shape [B, 224, 224], where map pixel (i, j)
covers image coordinates u = (j + 0.5) W / 224, v = (i + 0.5) H / 224 (the image stretched to the
square). ``similarity_multi(rgb, texts_per_image)`` scores several texts per image at once.

Implementations:

- :class:`BuiltinGrounder` (default, no download): a small U-Net with per-pixel attribute heads
  read out by the instruction's words (:mod:`builtin_net`), trained on this simulator's own renders
  (:mod:`train_builtin`); weights in ``colf_mb/assets/grounder_builtin.pt``.
- :class:`ClipSegGrounder`: CLIPSeg (``CIDAS/clipseg-rd64-refined``) through ``transformers``,
  loaded from a local directory or the local Hugging Face cache only.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Protocol, Sequence

import torch
from torch.nn import functional as F

MAP_SIZE = 224
"""Side [px] of the similarity map."""
ASSETS = Path(__file__).resolve().parent.parent / "assets"
BUILTIN_WEIGHTS = ASSETS / "grounder_builtin.pt"
CLIPSEG_MODEL_ID = "CIDAS/clipseg-rd64-refined"
CLIPSEG_ENV = "COLF_MB_CLIPSEG_DIR"
GROUNDERS = ("builtin", "clipseg")


class Grounder(Protocol):
    name: str

    def similarity(self, rgb: torch.Tensor, texts: str | Sequence[str]) -> torch.Tensor: ...

    def similarity_multi(self, rgb: torch.Tensor, texts: Sequence[Sequence[str]]) -> torch.Tensor: ...


def check_images(rgb) -> torch.Tensor:
    """Validate images: uint8 [B, H, W, 3] (or [H, W, 3]) -> uint8 [B, H, W, 3]. Raises ``ValueError``."""
    rgb = torch.as_tensor(rgb)
    if rgb.dim() == 3:
        rgb = rgb[None]
    if rgb.dim() != 4 or rgb.shape[-1] != 3 or rgb.shape[1] < 8 or rgb.shape[2] < 8:
        raise ValueError(
            f"images must have shape [B, H, W, 3] or [H, W, 3] (RGB, H and W >= 8), got {list(rgb.shape)}"
        )
    if rgb.dtype != torch.uint8:
        raise ValueError(f"images must be uint8 RGB in 0-255, got dtype {rgb.dtype}")
    return rgb


def check_texts(texts: str | Sequence[str], batch: int) -> list[str]:
    """One non-empty text per image (a single string is repeated). Raises ``ValueError``."""
    texts = [texts] * batch if isinstance(texts, str) else list(texts)
    if len(texts) != batch:
        raise ValueError(f"got {len(texts)} texts for {batch} images; give one text per image or a single text")
    for t in texts:
        if not isinstance(t, str) or not t.strip():
            raise ValueError("the instruction is empty; give a noun phrase such as 'Red box' or 'Green cylinder'")
    return texts


def resize_map(sim: torch.Tensor) -> torch.Tensor:
    """Similarities [Q, h, w] in [0, 1] -> [Q, 224, 224] (bilinear)."""
    return F.interpolate(sim[:, None], size=(MAP_SIZE, MAP_SIZE), mode="bilinear", align_corners=False)[:, 0].clamp(0.0, 1.0)


def to_map(logits: torch.Tensor) -> torch.Tensor:
    """Logits [Q, h, w] -> similarity map [Q, 224, 224] in [0, 1] (bilinear on the logits)."""
    up = F.interpolate(logits[:, None], size=(MAP_SIZE, MAP_SIZE), mode="bilinear", align_corners=False)
    return torch.sigmoid(up[:, 0])


def _texts_per_image(texts: Sequence[Sequence[str]], batch: int) -> int:
    """Number of texts per image of ``texts`` (one list per image, all of the same length)."""
    if isinstance(texts, str) or len(texts) != batch:
        raise ValueError(f"give one list of texts per image ({batch} lists), got {texts!r}")
    k = len(texts[0])
    if k == 0 or any(isinstance(t, str) or len(t) != k for t in texts):
        raise ValueError("give the same, non-zero number of texts for every image")
    return k


class _MultiFromSingle:
    def similarity_multi(self, rgb, texts):
        rgb = check_images(rgb)
        k = _texts_per_image(texts, rgb.shape[0])
        flat = [t for per_image in texts for t in per_image]
        maps = self.similarity(rgb.repeat_interleave(k, 0), flat)
        return maps.view(rgb.shape[0], k, MAP_SIZE, MAP_SIZE)


class BuiltinGrounder(_MultiFromSingle):
    """The shipped network (:mod:`builtin_net`); ``weights``: a checkpoint written by :mod:`train_builtin`."""

    name = "builtin"

    def __init__(self, weights: str | Path | None = None, device: str = "cpu", net=None):
        from colf_mb.perception.builtin_net import GroundingNet
        from colf_mb.perception.vocabulary import VOCABULARY

        self.device = device
        self.metadata: dict = {}
        if net is None:
            path = Path(weights) if weights is not None else BUILTIN_WEIGHTS
            if not path.is_file():
                raise FileNotFoundError(
                    f"built-in grounder weights not found at {path}; they ship with the package "
                    f"(colf_mb/assets/grounder_builtin.pt) and are rebuilt by "
                    f"'python -m colf_mb.perception.train_builtin --out {path}'"
                )
            ckpt = torch.load(path, map_location=device, weights_only=False)
            if tuple(ckpt["vocabulary"]) != VOCABULARY:
                raise ValueError(f"{path} was trained with another vocabulary ({ckpt['vocabulary']}); retrain it")
            net = GroundingNet(**ckpt["config"])
            net.load_state_dict(ckpt["state_dict"])
            self.metadata = ckpt.get("metadata", {})
        self.net = net.to(device).eval()

    @torch.no_grad()
    def probabilities(self, rgb: torch.Tensor) -> dict[str, torch.Tensor]:
        """Per-pixel attribute probabilities per head, [B, classes, 56, 96]."""
        logits = self.net(self.net.preprocess(check_images(rgb).to(self.device)))
        return {k: v.softmax(1) for k, v in logits.items()}

    @torch.no_grad()
    def similarity_multi(self, rgb, texts):
        from colf_mb.perception.builtin_net import parse, similarity

        rgb = check_images(rgb)
        b = rgb.shape[0]
        k = _texts_per_image(texts, b)
        flat = [t for per_image in texts for t in check_texts(list(per_image), k)]
        parsed = {t: parse(t) for t in set(flat)}
        index = torch.arange(b).repeat_interleave(k)
        sim = similarity(self.probabilities(rgb), [parsed[t] for t in flat], index)
        return resize_map(sim).view(b, k, MAP_SIZE, MAP_SIZE)

    def similarity(self, rgb, texts):
        rgb = check_images(rgb)
        texts = check_texts(texts, rgb.shape[0])
        return self.similarity_multi(rgb, [[t] for t in texts])[:, 0]


def clipseg_source(model_dir: str | Path | None = None) -> str:
    """Where CLIPSeg's weights are: ``model_dir``, else ``$COLF_MB_CLIPSEG_DIR``, else the model id
    (resolved in the local Hugging Face cache only)."""
    if model_dir is not None:
        return str(model_dir)
    return os.environ.get(CLIPSEG_ENV, CLIPSEG_MODEL_ID)


def _clipseg_help(source: str) -> str:
    return (
        f"CLIPSeg weights are not available locally (looked for {source!r}; no download at run time). "
        f"Provide them once, on a machine with network access: pip install transformers, then "
        f"python -c \"from transformers import CLIPSegProcessor, CLIPSegForImageSegmentation as M; "
        f"[c.from_pretrained('{CLIPSEG_MODEL_ID}').save_pretrained('DIR') for c in (CLIPSegProcessor, M)]\" "
        f"and pass the directory (--clipseg-dir DIR or ${CLIPSEG_ENV}=DIR), or copy the Hugging Face cache "
        f"(~/.cache/huggingface) that holds {CLIPSEG_MODEL_ID}."
    )


class ClipSegGrounder(_MultiFromSingle):
    """CLIPSeg through ``transformers``, from local files only (``local_files_only=True``)."""

    name = "clipseg"

    def __init__(self, model_dir: str | Path | None = None, device: str = "cpu"):
        source = clipseg_source(model_dir)
        try:
            from transformers import CLIPSegForImageSegmentation, CLIPSegProcessor
        except ImportError as err:
            raise RuntimeError("the CLIPSeg grounder needs the 'transformers' package (pip install transformers). "
                               + _clipseg_help(source)) from err
        if model_dir is not None and not Path(model_dir).is_dir():
            raise FileNotFoundError(f"CLIPSeg directory {model_dir} does not exist. " + _clipseg_help(source))
        try:
            self.processor = CLIPSegProcessor.from_pretrained(source, local_files_only=True)
            self.model = CLIPSegForImageSegmentation.from_pretrained(source, local_files_only=True).to(device).eval()
        except OSError as err:
            raise FileNotFoundError(_clipseg_help(source)) from err
        self.device = device

    @torch.no_grad()
    def similarity(self, rgb, texts):
        rgb = check_images(rgb)
        texts = check_texts(texts, rgb.shape[0])
        images = [img.numpy() for img in rgb]
        inputs = self.processor(text=texts, images=images, padding=True, return_tensors="pt").to(self.device)
        logits = self.model(**inputs).logits
        if logits.dim() == 2:  # batch of one
            logits = logits[None]
        return to_map(logits.float())


def make_grounder(name: str = "builtin", device: str = "cpu", weights: str | Path | None = None,
                  clipseg_dir: str | Path | None = None) -> Grounder:
    """Build a grounder by name: ``builtin`` or ``clipseg``."""
    if name == "builtin":
        return BuiltinGrounder(weights, device)
    if name == "clipseg":
        return ClipSegGrounder(clipseg_dir, device)
    raise ValueError(f"unknown grounder {name!r}; valid choices: {', '.join(GROUNDERS)}")
