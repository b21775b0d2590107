"""The built-in grounder's vocabulary: colours, categories and height words.

An instruction is read as a bag of attribute words ("Push the box to the tall blue box" is not a
phrase it parses: give one noun phrase, e.g. "Tall blue box"). Filler words ("the", "a", "push",
...) are ignored, plurals and "gray" are normalised; any other word is an error that lists the
vocabulary, so a typo never silently changes the target.
"""

from __future__ import annotations

import re

from colf_mb.perception.objects import CATEGORIES, HEIGHT_CLASSES, PALETTE

COLORS = tuple(PALETTE)
VOCABULARY: tuple[str, ...] = (*COLORS, *CATEGORIES, *HEIGHT_CLASSES)
"""Words the built-in grounder knows, in the order of its text encoding."""
FILLER = frozenset({"the", "a", "an", "to", "push", "move", "find", "go", "towards", "toward", "object", "one", "that", "is"})
SYNONYMS = {"gray": "grey", "cases": "case", "boxes": "box", "chairs": "chair", "cylinders": "cylinder", "fridges": "fridge",
            "refrigerator": "fridge", "suitcase": "case", "high": "tall", "low": "short"}


def tokenize(text: str) -> list[str]:
    """Attribute words of ``text`` (lower case, in order). Raises ``ValueError`` for an empty
    instruction, one without any known word, or one with an unknown word."""
    if not isinstance(text, str) or not text.strip():
        raise ValueError("the instruction is empty; give a noun phrase such as 'Red box' or 'Green cylinder'")
    words = [SYNONYMS.get(w, w) for w in re.findall(r"[a-z]+", text.lower())]
    unknown = sorted({w for w in words if w not in VOCABULARY and w not in FILLER})
    if unknown:
        raise ValueError(f"unknown words {unknown} in {text!r}; the built-in grounder knows: {', '.join(VOCABULARY)}")
    known = [w for w in words if w in VOCABULARY]
    if not known:
        raise ValueError(f"no attribute word in {text!r}; the built-in grounder knows: {', '.join(VOCABULARY)}")
    return known
