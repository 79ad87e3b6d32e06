"""Checkpoints of a run in progress: the whole run state in one file, written atomically, loaded safely.

A checkpoint is one `.npz` archive: every array (network weights, optimizer moments, the replay's
frames, RNG states that are arrays) is a member, and a JSON document (`__meta__`) holds the structure,
the scalars, the config and the env step it was taken at. Nothing is pickled: it is read back with
`np.load(allow_pickle=False)`. It is written to a temporary name, fsynced and renamed, so a crash
mid-write leaves the previous checkpoint intact; a corrupt or truncated file is one clear error naming
it, and the one before it is used if it is still there. What each part of a run puts in it, and how big
it is per domain: docs/checkpoints.md.
"""

from __future__ import annotations

import json
import os
import warnings
import zipfile
from pathlib import Path

import numpy as np
import torch

from .errors import LsrlError

FORMAT = 1
PREFIX, SUFFIX = "ckpt-", ".npz"


class CheckpointError(LsrlError):
    """A checkpoint that cannot be used: corrupt, truncated, or made by another config."""


# --- nested state <-> (JSON tree, arrays) --------------------------------------------------------------
# Containers are tagged one-key objects ({"d": ...} dict, {"i": ...} dict with non-string keys, {"l": ...}
# list, {"t": ...} tuple, {"a": ...} numpy array, {"T": ...} tensor, {"b": ...} bytes); scalars stay bare.

def _encode(obj, arrays: dict):
    if isinstance(obj, torch.Tensor):
        arrays[f"x{len(arrays)}"] = obj.detach().cpu().numpy()
        return {"T": f"x{len(arrays) - 1}"}
    if isinstance(obj, np.ndarray):
        arrays[f"x{len(arrays)}"] = obj
        return {"a": f"x{len(arrays) - 1}"}
    if isinstance(obj, (bytes, bytearray)):
        arrays[f"x{len(arrays)}"] = np.frombuffer(bytes(obj), dtype=np.uint8)
        return {"b": f"x{len(arrays) - 1}"}
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, dict):
        if all(isinstance(k, str) for k in obj):
            return {"d": {k: _encode(v, arrays) for k, v in obj.items()}}
        return {"i": [[_encode(k, arrays), _encode(v, arrays)] for k, v in obj.items()]}
    if isinstance(obj, (list, tuple)):
        return {"l" if isinstance(obj, list) else "t": [_encode(v, arrays) for v in obj]}
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    raise TypeError(f"cannot checkpoint a {type(obj).__name__}; give its state as arrays, tensors and numbers")


def _decode(node, arrays):
    if not isinstance(node, dict):
        return node
    (tag, value), = node.items()
    if tag == "d":
        return {k: _decode(v, arrays) for k, v in value.items()}
    if tag == "i":
        return {_decode(k, arrays): _decode(v, arrays) for k, v in value}
    if tag == "l":
        return [_decode(v, arrays) for v in value]
    if tag == "t":
        return tuple(_decode(v, arrays) for v in value)
    if tag == "a":
        return arrays[value]
    if tag == "T":
        return torch.from_numpy(np.array(arrays[value]))
    if tag == "b":
        return arrays[value].tobytes()
    raise ValueError(f"unknown tag {tag!r}")


def save(path: Path, state: dict, meta: dict) -> int:
    """Write state (+ meta) to path atomically; returns the bytes written."""
    arrays: dict = {}
    tree = json.dumps({"format": FORMAT, **meta, "state": _encode(state, arrays)})
    partial = path.with_name(path.name + ".partial")
    with open(partial, "wb") as f:
        np.savez(f, __meta__=np.frombuffer(tree.encode(), dtype=np.uint8), **arrays)
        f.flush()
        os.fsync(f.fileno())
    os.replace(partial, path)
    _fsync_dir(path.parent)
    return path.stat().st_size


def load(path: Path) -> tuple[dict, dict]:
    """(state, meta) from a checkpoint file; CheckpointError naming the file if it is unreadable."""
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        meta = json.loads(arrays.pop("__meta__").tobytes().decode())
        if meta.get("format") != FORMAT:
            raise ValueError(f"format {meta.get('format')!r}, expected {FORMAT}")
        return _decode(meta.pop("state"), arrays), meta
    except (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile) as e:
        raise CheckpointError(f"checkpoint {path} is corrupt or truncated ({type(e).__name__}: {e}); "
                              f"delete it to start that run over") from None


def read_meta(path: Path) -> dict:
    """A checkpoint's step and config without reading its arrays."""
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(z["__meta__"].tobytes().decode())
    meta.pop("state")
    return meta


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _step_of(path: Path) -> int:
    return int(path.name[len(PREFIX):-len(SUFFIX)])


class Checkpoints:
    """The checkpoint folder of one run: `save` every `every` env steps, `latest` to resume, `clear` at the end.

    Args:
        folder: where this run's checkpoints live (one run per folder).
        every: env steps between checkpoints (0: never).
        config: the run's config as a dict; a checkpoint made from another config is refused.
        keep_final: also checkpoint the last env step (what `train(keep_checkpoint=True)` keeps).
        normalize: maps a checkpoint's stored config to the form of `config` before they are compared
            (runs.py: read back as a Config, so that a field added to the library since, at its default,
            does not refuse a checkpoint of the same settings, as run folders are read).
    """

    def __init__(self, folder: str | os.PathLike, every: int, config: dict, keep_final: bool = False,
                 normalize=None):
        self.folder, self.every, self.config, self.keep_final = Path(folder), int(every), config, keep_final
        self.normalize = normalize
        self.last_bytes = 0

    def due(self, step: int, total_steps: int) -> bool:
        """Whether to checkpoint after env step `step`: on the schedule, and at the end if kept."""
        if step == total_steps:
            return self.keep_final
        return self.every > 0 and step % self.every == 0

    def files(self) -> list[Path]:
        """Complete checkpoints, newest first."""
        if not self.folder.is_dir():
            return []
        found = [p for p in self.folder.glob(f"{PREFIX}*{SUFFIX}") if p.name[len(PREFIX):-len(SUFFIX)].isdigit()]
        return sorted(found, key=_step_of, reverse=True)

    def save(self, step: int, state: dict) -> Path:
        """Write the checkpoint of env step `step`; older ones are removed once it is complete."""
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / f"{PREFIX}{step:012d}{SUFFIX}"
        self.last_bytes = save(path, state, {"step": step, "config": self.config})
        for old in self.files():
            if old != path:
                old.unlink(missing_ok=True)
        return path

    def latest(self) -> tuple[int, dict] | None:
        """(step, state) of the newest usable checkpoint, None if there is none.

        A corrupt newest file is reported (a warning naming it) and the one before it is used; a
        checkpoint of another config is refused with one clear error.
        """
        errors = []
        for path in self.files():
            try:
                state, meta = load(path)
            except CheckpointError as e:
                errors.append(e)
                warnings.warn(str(e), RuntimeWarning, stacklevel=2)
                continue
            theirs = meta.get("config")
            if self.normalize is not None:
                try:
                    theirs = self.normalize(theirs)
                except Exception:  # noqa: BLE001  (a config this library cannot read is another config)
                    pass
            if theirs != self.config:
                raise CheckpointError(f"checkpoint {path} was made by another config than this run's; "
                                      f"resume with the same settings, or delete {self.folder} to start over")
            return int(meta["step"]), state
        if errors:
            raise errors[0]
        return None

    def clear(self, keep_last: bool = False) -> None:
        """Remove the run's checkpoints (all, or all but the newest) and the folder once it is empty."""
        for path in self.files()[1 if keep_last else 0:]:
            path.unlink(missing_ok=True)
        for partial in self.folder.glob(f"*{SUFFIX}.partial") if self.folder.is_dir() else []:
            partial.unlink(missing_ok=True)
        try:
            self.folder.rmdir()
        except OSError:
            pass

