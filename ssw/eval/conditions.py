"""Evaluation conditions: which perturbation an episode runs under (``ssw eval --perturb``).

A :class:`Condition` is a named perturbation of the robot's senses and actuation
(``ssw.envs.perturb.PerturbConfig``: range noise / bias, dropout, scan latency, odometry drift,
actuation noise / delay, robot radius; installed with ``NavEnv.set_perturb``, so it means the
same in the 2D sim and in PyBullet and acts on the raw frames before pooling, exactly as in
training) plus one scene-level edit that is not about the robot:

- ``ped_speed``: the pedestrians' preferred speeds are multiplied by this factor (the same
  scenes with a faster or slower crowd; 1 = unchanged).

Text (``parse_condition``): what ``ssw.envs.perturb.parse_perturb`` reads (preset names and
``key=value`` / ``key=lo:hi`` items, comma-separated, applied left to right) and
``ped_speed=FACTOR``; e.g. ``odom_drift``, ``real,cmd_delay_steps=0``, ``ped_speed=1.5``,
``none``. The condition's name is that text (items stripped). Several conditions
(``parse_conditions``) are separated by ``;`` (or given as separate strings); ``sweep``
prepends every preset of ``ssw.envs.perturb.PERTURBATIONS`` ("none" first).

Randomness: the perturbation's noise comes from the env's seeded per-episode generator (the
env is reset with the scene seed), so a perturbed episode is as reproducible as a clean one and
the same scene under two conditions shares the simulator's own noise.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable
from dataclasses import dataclass, field, fields
from typing import Any

from ssw.envs.perturb import PERTURBATIONS, PerturbConfig, parse_perturb
from ssw.scene import Scene

#: The scene-level keys a condition accepts besides PerturbConfig's fields.
SCENE_KEYS = ("ped_speed",)


@dataclass(frozen=True)
class Condition:
    """One evaluation condition: a named robot perturbation and scene edits."""

    name: str = "none"
    """Label in records, summaries and reports (the text it was parsed from)."""
    perturb: PerturbConfig = field(default_factory=PerturbConfig)
    """Perturbation of the robot's senses and actuation (ssw.envs.perturb)."""
    ped_speed: float = 1.0
    """Factor on every pedestrian's preferred speed (scene edit)."""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip() or ";" in self.name:
            raise ValueError(f"perturbation name must be non-empty text without ';': {self.name!r}")
        if not isinstance(self.perturb, PerturbConfig):
            raise ValueError(f"perturb must be a PerturbConfig, got {type(self.perturb).__name__}")
        v = self.ped_speed
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v < 0:
            raise ValueError(f"perturbation ped_speed must be a factor >= 0, got {v!r}")
        object.__setattr__(self, "ped_speed", float(v))

    @property
    def active(self) -> bool:
        """False for the unperturbed condition (whatever its name)."""
        return self.perturb.active or self.ped_speed != 1.0

    def describe(self) -> str:
        """``name`` and, when it is not spelled out in the name, what it sets."""
        parts = [self.perturb.label()] if self.perturb.active else []
        if self.ped_speed != 1.0:
            parts.append(f"ped_speed={self.ped_speed:g}")
        what = ",".join(parts) or "none"
        return self.name if what == self.name else f"{self.name} ({what})"

    def apply_to_scene(self, scene: Scene) -> Scene:
        """The scene with this condition's scene edits (the same object when there are none)."""
        return scale_ped_speed(scene, self.ped_speed)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "perturb": self.perturb.to_dict(), "ped_speed": self.ped_speed}

    @classmethod
    def from_dict(cls, d: dict[str, Any], source: str = "condition") -> Condition:
        """Strict: unknown or missing keys raise ValueError naming the key and ``source``."""
        want = {f.name for f in fields(cls)}
        if not isinstance(d, dict) or set(d) != want:
            got = set(d) if isinstance(d, dict) else set()
            bad = sorted(got - want) or sorted(want - got)
            raise ValueError(
                f"{source}: bad perturbation condition (key {bad[0] if bad else '?'!r}); "
                f"keys: {', '.join(sorted(want))}"
            )
        return cls(
            name=d["name"],
            perturb=PerturbConfig.from_dict(d["perturb"], source),
            ped_speed=d["ped_speed"],
        )


NONE = Condition()


def scale_ped_speed(scene: Scene, factor: float) -> Scene:
    """``scene`` with every pedestrian's preferred speed multiplied by ``factor`` (>= 0)."""
    if factor == 1.0:
        return scene
    if not (math.isfinite(factor) and factor >= 0):
        raise ValueError(f"ped_speed factor must be >= 0, got {factor!r}")
    peds = tuple(
        dataclasses.replace(p, pref_speed=p.pref_speed * factor) for p in scene.pedestrians
    )
    return scene.replace(pedestrians=peds)


def _valid_keys() -> str:
    return ", ".join([f.name for f in fields(PerturbConfig)] + list(SCENE_KEYS))


def parse_condition(text: str | None) -> Condition:
    """One condition from text (module doc); ValueError names a bad preset, key or value."""
    items = [p.strip() for p in (text or "").split(",") if p.strip()]
    if not items:
        return NONE
    keys = {f.name for f in fields(PerturbConfig)}
    ped_speed = 1.0
    rest: list[str] = []
    for item in items:
        key, sep, val = (s.strip() for s in item.partition("="))
        if not sep:
            if key not in PERTURBATIONS:
                raise ValueError(
                    f"bad perturbation {key!r}: not a preset ({', '.join(PERTURBATIONS)}) "
                    f"nor key=value (keys: {_valid_keys()})"
                )
            rest.append(key)
        elif key == "ped_speed":
            try:
                ped_speed = float(val)
            except ValueError:
                raise ValueError(f"perturbation ped_speed: not a number: {val!r}") from None
        elif key in keys:
            rest.append(f"{key}={val}")
        else:
            raise ValueError(f"bad perturbation key {key!r}; keys: {_valid_keys()}")
    return Condition(",".join(items), parse_perturb(",".join(rest)), ped_speed)


def sweep_conditions() -> list[Condition]:
    """Every preset of ``ssw.envs.perturb.PERTURBATIONS``, in its order ("none" first)."""
    return [Condition(name, cfg) for name, cfg in PERTURBATIONS.items()]


def parse_conditions(
    texts: str | Iterable[str] | None = None, sweep: bool = False
) -> tuple[Condition, ...]:
    """Conditions from ``;``-separated (or repeated) texts, after every preset if ``sweep``.

    Nothing given: the unperturbed condition alone. A name given twice is an error.
    """
    parts = [texts] if isinstance(texts, str) else list(texts or [])
    out = sweep_conditions() if sweep else []
    out += [parse_condition(t) for part in parts for t in part.split(";") if t.strip()]
    if not out:
        return (NONE,)
    check_unique(out)
    return tuple(out)


def check_unique(conditions: Iterable[Condition]) -> None:
    seen: set[str] = set()
    for c in conditions:
        if c.name in seen:
            raise ValueError(f"perturbation {c.name!r} is given twice")
        seen.add(c.name)
