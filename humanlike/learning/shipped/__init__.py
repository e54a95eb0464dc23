"""Swivel models that ship inside the package, loaded by name: ``humanlike.load_swivel("human")``.

``human``: a DCNN ensemble trained on the ue_adl recordings (12 adults x 4 daily activities x
both arms, Vicon; MIT licence, notice in ``LICENSE-ue_adl`` beside the model). Its model card
``human.md`` says how it was made (the command), on what, and how well the same recipe does on
people it did not see. Nothing here reads ``../shared/data`` at run time.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["SHIPPED", "shipped_path"]

_HERE = Path(__file__).resolve().parent

SHIPPED: dict[str, str] = {"human": "human.safetensors"}
"""Name -> file (in this folder) of every shipped model."""


def shipped_path(name: str) -> Path | None:
    """The file of the shipped model ``name``, or None if no model ships under that name."""
    f = SHIPPED.get(name)
    return None if f is None else _HERE / f
