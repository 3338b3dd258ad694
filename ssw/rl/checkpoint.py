"""Checkpoint files: atomic save, strict load with one-line errors naming the file.

Two kinds, both ``torch.save`` dicts with ``format = "ssw-ddpg"`` and a ``version``:

- ``"train"``: everything a killed run needs to continue (networks, target networks,
  optimisers, noise state, RNG states, step counters, the resolved config); the replay buffer
  is not in it (it is a separate file in the run directory).
- ``"policy"``: what a shipped policy needs (actor and critic weights, the network config, the
  training config and a few facts for the model card); a few hundred kB.

Files are written to a temp file in the target folder and renamed over the target, so a kill
mid-write never leaves a truncated checkpoint. Loading uses ``weights_only=True`` (no pickled
code runs) and raises ``CheckpointError`` (a ``ValueError``) for a missing, unreadable,
foreign or wrong-kind file.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import torch

FORMAT = "ssw-ddpg"
VERSION = 1
KINDS = ("train", "policy")


def current_umask() -> int:
    """The process's umask (mkstemp creates 0600 files; written files get 0666 & ~umask)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


class CheckpointError(ValueError):
    """A checkpoint that cannot be used; one-line message naming the file."""


def save_checkpoint(path: str | os.PathLike[str], payload: dict[str, Any], kind: str) -> Path:
    """Write ``payload`` (+ format, version, kind) atomically to ``path``; returns the path."""
    if kind not in KINDS:
        raise ValueError(f"checkpoint kind must be one of {KINDS}, got {kind!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = {"format": FORMAT, "version": VERSION, "kind": kind, **payload}
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save(data, f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~current_umask())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def load_checkpoint(path: str | os.PathLike[str], kind: str | None = None) -> dict[str, Any]:
    """Read a checkpoint written by ``save_checkpoint``; ``kind`` ("train"/"policy") if given
    must match. Raises ``CheckpointError`` with a one-line message naming ``path``."""
    p = Path(path)
    if not p.is_file():
        what = "is a directory, not a file" if p.is_dir() else "no such file"
        raise CheckpointError(f"checkpoint {p}: {what}")
    try:
        data = torch.load(p, map_location="cpu", weights_only=True)
    except Exception as e:  # torch raises many types for a damaged file
        msg = str(e).splitlines()[0][:120] if str(e) else ""
        raise CheckpointError(
            f"checkpoint {p}: corrupt or not a torch checkpoint ({type(e).__name__}: {msg})"
        ) from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint {p}: not an ssw DDPG checkpoint (format != {FORMAT!r})")
    if data.get("version") != VERSION:
        raise CheckpointError(
            f"checkpoint {p}: version {data.get('version')!r} is not supported (need {VERSION})"
        )
    if kind is not None and data.get("kind") != kind:
        raise CheckpointError(f"checkpoint {p}: a {data.get('kind')!r} checkpoint, need {kind!r}")
    return data
