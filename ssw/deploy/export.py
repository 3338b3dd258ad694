"""Export the DDPG actor to TorchScript or ONNX, and run an exported actor as a Policy.

The exported graph is the actor exactly as trained: inputs ``scan`` (B, n_frames, n_beams)
float32 [m] and ``goal`` (B, 4) float32 (distance [m], bearing [rad], v [m/s], omega [rad/s]),
output ``action`` (B, 2) float32 = the paper's a = [a_x, a_y] in [-1.5, 1.5]^2 (the normalisation
of ``ssw.rl.networks`` is inside the graph). The batch size is dynamic in both formats. A JSON
metadata record travels inside the file (TorchScript: the extra file ``ssw_actor.json``; ONNX:
the model's ``metadata_props`` key ``ssw_actor``): the ``NetConfig``, the action mode and the
source, so a robot needs neither the checkpoint nor the training code (``ExportedPolicy``).

torch >= 2.10 marks ``torch.jit`` deprecated in favour of ``torch.export``; TorchScript is
still what libtorch (C++) and torch's own runtime load, so those warnings are silenced here.
ONNX export uses torch's TorchScript-based exporter (``dynamo=False``, opset 17), which needs
no extra package beyond ``onnx`` for the metadata; running an ONNX file needs ``onnxruntime``
(``pip install ssw[onnx]``). Files are written atomically (temp file + rename).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from ssw.rl.networks import Actor, NetConfig
from ssw.robot import RobotModel, jackal
from ssw.task.action import ACTION_MODES, action_to_cmd

log = logging.getLogger(__name__)

EXPORT_FORMATS = ("torchscript", "onnx")
#: Name of the metadata record (TorchScript extra file / ONNX metadata key).
META_FILE = "ssw_actor.json"
META_KEY = "ssw_actor"
META_VERSION = 1
ONNX_OPSET = 17


class ExportError(ValueError):
    """An export that cannot be done or an exported file that cannot be used."""


def actor_of(policy: Any) -> Actor:
    """The ``ssw.rl.networks.Actor`` of a DDPG policy: an Actor, anything with an ``actor``
    attribute holding one (``DDPGPolicy``, ``ssw.rl.ddpg.DDPG``), or a policy name / checkpoint
    path (loaded with ``ssw.policies.make_policy``)."""
    if isinstance(policy, str | os.PathLike):
        from ssw.policies import make_policy

        return actor_of(make_policy(str(policy)))
    if isinstance(policy, Actor):
        return policy
    inner = getattr(policy, "actor", None)
    if isinstance(inner, Actor):
        return inner
    name = getattr(policy, "name", type(policy).__name__)
    raise ExportError(f"policy {name!r} has no DDPG actor to export (only DDPG policies export)")


class _ActorGraph(nn.Module):
    """The actor with a plain (scan, goal) -> action signature for tracing."""

    def __init__(self, actor: Actor) -> None:
        super().__init__()
        self.actor = actor

    def forward(self, scan: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return self.actor(scan, goal)


def _meta(actor: Actor, fmt: str, source: str) -> str:
    return json.dumps(
        {
            "format": fmt,
            "version": META_VERSION,
            "net": dataclasses.asdict(actor.cfg),
            "action_mode": actor.cfg.action_mode,
            "inputs": {
                "scan": ["B", actor.cfg.n_frames, actor.cfg.n_beams],
                "goal": ["B", 4],
            },
            "output": {"action": ["B", 2]},
            "source": source,
        },
        sort_keys=True,
    )


def _example(cfg: NetConfig, batch: int = 1) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(0)
    scan = cfg.range_max_m * torch.rand(batch, cfg.n_frames, cfg.n_beams, generator=g)
    goal = torch.tensor([[3.0, 0.3, 0.5, 0.2]]).repeat(batch, 1)
    return scan, goal


def _atomic(path: str | os.PathLike[str], write: Callable[[str], None]) -> Path:
    """Run write(tmp_path) on a temp file beside ``path``, then rename it onto ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)  # mkstemp makes it 0600; an exported model is meant to be shared
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def export_torchscript(actor: Actor, path: str | os.PathLike[str], source: str = "") -> Path:
    """Trace ``actor`` to a TorchScript file at ``path``; returns the path."""
    graph = _ActorGraph(actor).eval()
    meta = _meta(actor, "torchscript", source)

    def write(tmp: str) -> None:
        with warnings.catch_warnings(), torch.no_grad():
            warnings.simplefilter("ignore", DeprecationWarning)  # see the module doc
            traced = torch.jit.trace(
                graph, _example(actor.cfg), check_inputs=[_example(actor.cfg, 3)]
            )
            torch.jit.save(traced, tmp, _extra_files={META_FILE: meta})

    return _atomic(path, write)


def export_onnx(
    actor: Actor, path: str | os.PathLike[str], source: str = "", opset: int = ONNX_OPSET
) -> Path:
    """Export ``actor`` to an ONNX file at ``path`` (dynamic batch); returns the path."""
    try:
        import onnx
    except ImportError as e:
        raise ExportError(f"ONNX export needs the onnx package (pip install ssw[onnx]): {e}") from e
    graph = _ActorGraph(actor).eval()

    def write(tmp: str) -> None:
        with warnings.catch_warnings():
            # torch >= 2.9 warns that this TorchScript-based exporter is the legacy one.
            warnings.simplefilter("ignore", DeprecationWarning)
            with torch.no_grad():
                torch.onnx.export(
                    graph,
                    _example(actor.cfg),
                    tmp,
                    input_names=["scan", "goal"],
                    output_names=["action"],
                    dynamic_axes={
                        "scan": {0: "batch"},
                        "goal": {0: "batch"},
                        "action": {0: "batch"},
                    },
                    opset_version=opset,
                    dynamo=False,
                )
        model = onnx.load(tmp)
        entry = model.metadata_props.add()
        entry.key, entry.value = META_KEY, _meta(actor, "onnx", source)
        onnx.checker.check_model(model)
        onnx.save(model, tmp)

    return _atomic(path, write)


def export_actor(
    policy: Any, path: str | os.PathLike[str], fmt: str = "torchscript", source: str = ""
) -> Path:
    """Export the actor of ``policy`` (see ``actor_of``) in format ``fmt``."""
    if fmt not in EXPORT_FORMATS:
        raise ExportError(f"unknown export format {fmt!r}; valid: {', '.join(EXPORT_FORMATS)}")
    actor = actor_of(policy)
    if fmt == "torchscript":
        return export_torchscript(actor, path, source)
    return export_onnx(actor, path, source)


def format_of(path: str | os.PathLike[str]) -> str:
    """'onnx' for a .onnx file, else 'torchscript'."""
    return "onnx" if Path(path).suffix.lower() == ".onnx" else "torchscript"


class ExportedActor:
    """An exported actor, loaded: ``act(scan, goal)`` -> a (2,) float64 for one observation,
    ``batch(scan, goal)`` -> (B, 2) float32. ``meta`` is the file's metadata record.

    ``num_threads`` sets onnxruntime's intra-op threads (1: one core, the deploy target);
    TorchScript runs on torch's own thread setting.
    """

    def __init__(self, path: str | os.PathLike[str], num_threads: int = 1) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise ExportError(f"{self.path}: no such exported actor")
        self.fmt = format_of(self.path)
        if self.fmt == "onnx":
            try:
                import onnxruntime as ort
            except ImportError as e:
                raise ExportError(
                    f"{self.path}: running an ONNX actor needs onnxruntime (pip install ssw[onnx])"
                ) from e
            opts = ort.SessionOptions()
            opts.intra_op_num_threads = int(num_threads)
            opts.inter_op_num_threads = 1
            try:
                self._sess = ort.InferenceSession(
                    str(self.path), opts, providers=["CPUExecutionProvider"]
                )
            except Exception as e:  # onnxruntime raises its own exception types
                raise ExportError(f"{self.path}: not a loadable ONNX model: {e}") from e
            raw = self._sess.get_modelmeta().custom_metadata_map.get(META_KEY)
        else:
            extra = {META_FILE: ""}
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", DeprecationWarning)  # see the module doc
                    self._module = torch.jit.load(
                        str(self.path), map_location="cpu", _extra_files=extra
                    )
            except Exception as e:  # torch raises RuntimeError / its own types
                raise ExportError(f"{self.path}: not a loadable TorchScript file: {e}") from e
            self._module.eval()
            raw = extra[META_FILE] or None
        if not raw:
            raise ExportError(f"{self.path}: no {META_KEY} metadata (not exported by ssw export)")
        self.meta: dict[str, Any] = json.loads(raw)
        self.net = NetConfig(
            **{k: tuple(v) if isinstance(v, list) else v for k, v in self.meta["net"].items()}
        )

    def batch(self, scan: np.ndarray, goal: np.ndarray) -> np.ndarray:
        scan = np.ascontiguousarray(scan, dtype=np.float32)
        goal = np.ascontiguousarray(goal, dtype=np.float32)
        if self.fmt == "onnx":
            return self._sess.run(None, {"scan": scan, "goal": goal})[0]
        with torch.inference_mode():
            return self._module(torch.from_numpy(scan), torch.from_numpy(goal)).numpy()

    def act(self, scan: np.ndarray, goal: np.ndarray) -> np.ndarray:
        return self.batch(np.asarray(scan)[None], np.asarray(goal)[None])[0].astype(np.float64)


class ExportedPolicy:
    """A ``Policy`` from an exported actor file: (v, omega) = its action mapped by the file's
    ``action_mode`` (the paper's mapping, or "vw": the action itself).

    Equals ``DDPGPolicy`` on the same weights (to float32 rounding of the runtime).
    """

    privileged = False

    def __init__(
        self, path: str | os.PathLike[str], robot: RobotModel | None = None, num_threads: int = 1
    ) -> None:
        self.actor = ExportedActor(path, num_threads)
        self.robot = robot or jackal()
        self.name = f"exported:{Path(path).name}"
        self.action_mode = self.actor.meta.get("action_mode")
        if self.action_mode not in ACTION_MODES:
            raise ExportError(f"{path}: action mode {self.action_mode!r} is not supported")

    def reset(self, scene_info: dict[str, Any]) -> None:
        self.robot = scene_info.get("robot") or self.robot

    def act(self, obs: dict[str, Any]) -> np.ndarray:
        a = self.actor.act(obs["scan"], obs["goal"])
        return action_to_cmd(a, self.action_mode, self.robot)
