"""The designator protocol and the registry of designators.

A *designator* is the paper's ``DesignateWaypoint()`` (Kawabata 2016, Algorithm 1): given the
observation at a decision time it returns the next action of a ``TrajExt/*`` environment, i.e. the
designated waypoint in the environment's robot-frame action mapping (and, in the stop-capable
variant, a stop component). Search designators may also use the environment's what-if query
(``env.unwrapped.check_waypoint(s)``), which the paper's retry loop is allowed to do; a learned
policy sees the observation only.

Every designator built here follows :class:`Designator`; :data:`REGISTRY` maps a name to a factory
``factory(env, seed=..., **kwargs) -> Designator`` so scripts pick designators by name
(``make_designator("pursuit", env)``) without if/elif chains.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

__all__ = [
    "REGISTRY",
    "BaseDesignator",
    "Designator",
    "DesignatorFactory",
    "make_designator",
    "register",
    "validate_action",
]


@runtime_checkable
class Designator(Protocol):
    """Anything that designates the next waypoint action from an observation.

    Attributes:
        name: short identifier used in tables and JSON (e.g. ``"pursuit"``).
        uses_env: True when :meth:`act` needs the environment's what-if query (``env`` must then
            be passed); False when the observation alone suffices.
    """

    name: str
    uses_env: bool

    def reset(self, seed: int | None = None) -> None:
        """Forget per-episode state; reseed the designator's own generator when ``seed`` given."""
        ...

    def act(self, obs: NDArray[np.floating], env: gym.Env | None = None) -> NDArray[np.float32]:
        """Return the next action (float32, inside the env's action space) for ``obs``."""
        ...

    def __call__(
        self, obs: NDArray[np.floating], env: gym.Env | None = None
    ) -> NDArray[np.float32]:
        """Same as :meth:`act`."""
        ...


class BaseDesignator:
    """Shared plumbing: ``__call__`` delegates to :meth:`act`; ``reset`` is a no-op by default.

    Args:
        action_space: the environment's ``Box`` action space (shape ``(2,)`` or ``(3,)`` with a
            stop component); every returned action is checked against it.
    """

    name: str = "base"
    uses_env: bool = False
    #: True when the last action was a deliberate brake: a waypoint designated to be rejected
    #: (Algorithm 1's STOP), such as a grid policy's BRAKE index; ``evaluate.py`` counts those
    #: rejections apart (``brakes_per_episode``)
    last_brake: bool = False

    def __init__(self, action_space: gym.spaces.Space[Any]) -> None:
        if not isinstance(action_space, gym.spaces.Box) or len(action_space.shape) != 1:
            raise ValueError(f"designators need a 1-D Box action space, got {action_space!r}")
        self.action_space: gym.spaces.Box = action_space

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode (nothing to forget in the base class)."""

    def act(self, obs: NDArray[np.floating], env: gym.Env | None = None) -> NDArray[np.float32]:
        """Return the next action; subclasses implement this."""
        raise NotImplementedError

    def __call__(
        self, obs: NDArray[np.floating], env: gym.Env | None = None
    ) -> NDArray[np.float32]:
        return self.act(obs, env)

    def _require_env(self, env: gym.Env | None) -> gym.Env:
        if env is None:
            raise ValueError(f"designator {self.name!r} needs env= for the what-if query")
        return env


def validate_action(action: NDArray[np.floating], space: gym.spaces.Box) -> NDArray[np.float32]:
    """Return ``action`` as float32 of the space's shape, or raise ``ValueError`` saying why.

    Raises:
        ValueError: wrong shape, non-finite entry, or a value outside ``[low, high]``.
    """
    a = np.asarray(action, dtype=np.float32)
    if a.shape != space.shape:
        raise ValueError(f"action shape {a.shape} != action space shape {space.shape}")
    if not ((a >= space.low) & (a <= space.high)).all():  # (NaN and ±inf fail it too)
        if not np.all(np.isfinite(a)):
            raise ValueError(f"non-finite action {a}")
        raise ValueError(f"action {a} outside the action space [{space.low}, {space.high}]")
    return a


def validate_actions(actions: NDArray[np.floating], space: gym.spaces.Box) -> NDArray[np.float32]:
    """:func:`validate_action` for a batch ``(N, *space.shape)``: float32, or ``ValueError``
    naming the first bad row."""
    a = np.asarray(actions, dtype=np.float32)
    if a.ndim != len(space.shape) + 1 or a.shape[1:] != space.shape:
        raise ValueError(f"actions shape {a.shape} != (N, *{space.shape})")
    if ((a >= space.low) & (a <= space.high)).all():  # (NaN and ±inf fail it too)
        return a
    axes = tuple(range(1, a.ndim))
    bad = ~np.all(np.isfinite(a), axis=axes)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(f"non-finite action {a[i]} in row {i}")
    i = int(np.flatnonzero(np.any((a < space.low) | (a > space.high), axis=axes))[0])
    raise ValueError(
        f"action {a[i]} in row {i} outside the action space [{space.low}, {space.high}]"
    )


DesignatorFactory = Callable[..., Designator]
"""``factory(env, *, seed=None, **kwargs) -> Designator``."""

REGISTRY: dict[str, DesignatorFactory] = {}
"""Designator name → factory. Filled by :func:`register` (heuristic and learned modules)."""


def register(name: str) -> Callable[[DesignatorFactory], DesignatorFactory]:
    """Decorator adding a factory to :data:`REGISTRY` under ``name`` (duplicates are an error)."""

    def deco(factory: DesignatorFactory) -> DesignatorFactory:
        if name in REGISTRY:
            raise ValueError(f"designator {name!r} is already registered")
        REGISTRY[name] = factory
        return factory

    return deco


def make_designator(name: str, env: gym.Env, **kwargs: Any) -> Designator:
    """Build the designator registered as ``name`` for ``env``.

    Args:
        name: a key of :data:`REGISTRY` (``random``, ``pursuit``, ``feasible_search``, ...).
        env: the environment it will act in (its spaces and documented helpers are read).
        **kwargs: forwarded to the factory (e.g. ``seed=``).

    Raises:
        ValueError: unknown name (the message lists the known ones).
    """
    try:
        factory = REGISTRY[name]
    except KeyError:
        raise ValueError(
            f"unknown designator {name!r}; known: {', '.join(sorted(REGISTRY))}"
        ) from None
    return factory(env, **kwargs)
