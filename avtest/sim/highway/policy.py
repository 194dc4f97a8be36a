"""Policies as systems under test in highway-env, and the animation of a run.

A policy is a callable ``obs -> action``: it gets highway-env's Kinematics observation (absolute
``presence, x, y, vx, vy`` rows, the ego first, unnormalized) and returns an action of the
environment's discrete action space (an int, or a numpy scalar or one-element array of one, as
a stable-baselines3 agent's ``predict`` gives). ``--policy package.module:callable`` names a
user's (:func:`load_policy`); ``rule`` (the default) is the case's built-in rule-based policy
(:class:`LaneChangeRule`, :class:`LeftTurnRule`), which the case's grounding hands to the
adapter. :class:`PolicySUT` makes a policy a :class:`~avtest.sim.sut.SystemUnderTest`: it reads
the step's :class:`~avtest.sim.views.KinematicsView`, checks the action (:class:`PolicyError`
outside the action space) and logs the policy as component ``policy`` (its observation and
action).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from avtest.errors import SpecError
from avtest.sim.highway.env import DT
from avtest.sim.sut import Command, Observation
from avtest.sim.views import KinematicsView

__all__ = [
    "Policy",
    "PolicyError",
    "PolicySUT",
    "LaneChangeRule",
    "LeftTurnRule",
    "load_policy",
    "write_gif",
]

Policy = Callable[[np.ndarray], Any]


class PolicyError(SpecError):
    """A user policy does not import, or returned an action outside the action space."""


def load_policy(spec: str | None) -> tuple[str, Policy | None]:
    """``None``/``"rule"``: the built-in rule-based policy (returned as None); otherwise
    ``package.module:callable`` imported (PolicyError on any failure). Returns (name, policy)."""
    if spec is None or spec == "rule":
        return "rule", None
    module, sep, attr = spec.partition(":")
    if not sep or not module or not attr:
        raise PolicyError(f"policy {spec!r} is not of the form package.module:callable")
    try:
        mod = importlib.import_module(module)
    except Exception as e:  # noqa: BLE001 - any import failure is the user's
        raise PolicyError(
            f"policy {spec!r}: cannot import {module!r} ({type(e).__name__}: {e})"
        ) from None
    obj: Any = mod
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise PolicyError(f"policy {spec!r}: {module!r} has no attribute {attr!r}")
        obj = getattr(obj, part)
    if not callable(obj):
        raise PolicyError(f"policy {spec!r}: {attr!r} is not callable")
    return spec, obj


def _checked_action(name: str, action: Any, space: Any, k: int) -> int:
    """The policy's action as an int of the Discrete space, or PolicyError."""
    if isinstance(action, np.ndarray) and action.size == 1:
        action = action.reshape(()).item()
    if isinstance(action, np.integer):
        action = int(action)
    if isinstance(action, bool) or not isinstance(action, int) or not space.contains(action):
        raise PolicyError(
            f"policy {name!r} returned {action!r} at step {k}, outside the action space "
            f"{space} (an int 0…{space.n - 1})"
        )
    return action


class PolicySUT:
    """A policy ``obs -> action`` as a system under test of highway-env: each step it gets the
    view's observation (a copy), its action is checked and commanded (``Command.action``)."""

    def __init__(self, name: str, policy: Policy | None = None):
        self.name = name
        self.policy = policy  # None: the case's built-in rule
        self.rule: Policy | None = None
        self._io: dict[str, dict[str, Any]] = {}

    @classmethod
    def load(cls, spec: str | None) -> PolicySUT:
        """The adapter of a policy spec (:func:`load_policy`; None/"rule": the case's rule)."""
        return cls(*load_policy(spec))

    def use_rule(self, rule: Policy | None) -> None:
        """The case's built-in policy, driven when the spec was ``rule`` (its grounding calls
        this before the run)."""
        self.rule = rule

    def act(self, obs: Observation) -> Command:
        view = obs.view
        if not isinstance(view, KinematicsView):
            raise PolicyError(f"policy {self.name!r} needs highway-env's Kinematics observation")
        policy = self.policy if self.policy is not None else self.rule
        if policy is None:
            raise PolicyError(f"policy {self.name!r}: this case has no built-in rule")
        raw = policy(np.array(view.observation, copy=True))
        action = _checked_action(self.name, raw, view.action_space, obs.k)
        self._io = {
            "policy": {
                "inputs": {"observation": np.round(view.observation, 4).tolist()},
                "outputs": {"action": action, "meaning": view.actions.get(action, str(action))},
            }
        }
        return Command(None, action=action)

    def components(self) -> dict[str, dict[str, Any]]:
        return self._io


# --- the built-in rule-based policies ----------------------------------------------------------


def _others(obs: np.ndarray) -> list[tuple[float, float]]:
    return [(float(r[1]), float(r[2])) for r in obs[1:] if r[0] > 0.5]


@dataclass(frozen=True)
class LaneChangeRule:
    """The built-in lane-change policy, the system of Example 3.3: in the top lane, merge
    (LANE_RIGHT) as soon as the bottom-lane cell diagonally ahead is free, otherwise keep one
    cell per step (IDLE); once in the bottom lane, keep the pace. ``cell``: metres per cell;
    ``top_y``, ``bottom_y``: the lanes' lateral positions."""

    cell: float
    top_y: float
    bottom_y: float

    def __call__(self, obs: np.ndarray) -> int:
        x, y = float(obs[0][1]), float(obs[0][2])
        middle = (self.top_y + self.bottom_y) / 2
        if y > middle:
            return 1  # IDLE
        target = x + self.cell
        free = all(abs(ox - target) >= self.cell / 2 or oy < middle for ox, oy in _others(obs))
        return 2 if free else 1  # LANE_RIGHT or IDLE


@dataclass(frozen=True)
class LeftTurnRule:
    """The built-in left-turn policy, a correct system of Example 3.4: stop at the line while
    the oncoming car has not passed the junction or the pedestrian has not crossed the exit
    lane (SLOWER), otherwise go (FASTER). Actions: 0 SLOWER, 1 IDLE, 2 FASTER.

    ``stop_y``: the ego's stop line (it drives towards -y); ``car_x``: the oncoming car's lane
    (4 m wide); ``cross_x``: where the pedestrian crosses the exit lane; ``brake``: metres
    before the line within which it stops."""

    stop_y: float
    car_x: float
    cross_x: float
    brake: float

    def __call__(self, obs: np.ndarray) -> int:
        y = float(obs[0][2])
        others = _others(obs)
        lane = (self.car_x - 2.0, self.car_x + 2.0)
        car = any(lane[0] < ox < lane[1] and oy < self.stop_y for ox, oy in others)
        ped = any(abs(ox - self.cross_x) < 2.0 and oy < 0.5 for ox, oy in others)
        before_line = y > self.stop_y
        if before_line and (car or ped) and y - self.stop_y < self.brake:
            return 0
        return 2


# --- the animation -------------------------------------------------------------------------------


def write_gif(
    frames: list[np.ndarray], path: str | Path, seconds_per_frame: float = DT / 2
) -> Path:
    """The frames as an animated GIF (Pillow), twice real time by default."""
    from PIL import Image

    if not frames:
        raise SpecError("nothing to render: the run produced no frames")
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    images[0].save(
        p, save_all=True, append_images=images[1:], duration=int(seconds_per_frame * 1000), loop=0
    )
    return p
