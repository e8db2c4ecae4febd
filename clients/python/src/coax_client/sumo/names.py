"""Comma-separated lists of names on the command line (``--models``, ``--estimate``)."""

from __future__ import annotations

import argparse
from typing import Iterable, List


def parse_names(text: str, known: Iterable[str], kind: str, example: str) -> List[str]:
    """Distinct names out of ``known``, comma-separated (an argparse ``type``): an empty
    item, an unknown name or one listed twice is a usage error that names it."""
    choices = list(known)
    names = [n.strip() for n in text.split(",")]
    if any(not n for n in names):
        raise argparse.ArgumentTypeError(f"expected comma-separated {kind}s, e.g. {example}; got {text!r}")
    for i, n in enumerate(names):
        if n not in choices:
            raise argparse.ArgumentTypeError(f"unknown {kind} {n!r} in {text!r}: choose from {', '.join(choices)}")
        if n in names[:i]:
            raise argparse.ArgumentTypeError(f"{n!r} is listed twice in {text!r}")
    return names
