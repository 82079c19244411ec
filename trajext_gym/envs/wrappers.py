"""Wrappers of the TrajExt environments; each class docstring is its documentation.

* :class:`DiscreteWaypoints`: a masked polar grid of waypoints (MaskablePPO), optionally with a
  BRAKE index of its own;
* :class:`PolarWaypoints`: a continuous BRAKE-or-GO action whose GO the env accepts (PPO, SAC);
* :class:`SafetyGymnasiumAPI`: Safety-Gymnasium's step API with the step's cost.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike, NDArray

from trajext_gym._portable import unit_vectors

__all__ = ["DiscreteWaypoints"]


def _check_grid_args(
    n_directions: Any, radii: Any, include_none: Any, brake: Any
) -> NDArray[np.float64]:
    """The grid arguments of :class:`DiscreteWaypoints` checked; returns the radii array."""
    if isinstance(n_directions, bool) or not isinstance(n_directions, (int, np.integer)):
        raise ValueError(f"n_directions must be an int >= 1, got {n_directions!r}")
    if n_directions < 1:
        raise ValueError(f"n_directions must be an int >= 1, got {n_directions!r}")
    try:
        r = np.asarray(radii, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"radii must be a sequence of numbers, got {radii!r}") from None
    if r.ndim != 1 or r.size == 0:
        raise ValueError(f"radii must be a non-empty 1-D sequence, got {radii!r}")
    if not np.all(np.isfinite(r)) or np.any(r <= 0.0) or np.any(r > 1.0):
        raise ValueError(f"radii must all be in (0, 1], got {r.tolist()}")
    if np.unique(r).size != r.size:
        raise ValueError(f"radii must be distinct, got {r.tolist()}")
    if not isinstance(include_none, (bool, np.bool_)):
        raise ValueError(f"include_none must be a bool, got {include_none!r}")
    if not isinstance(brake, (bool, np.bool_)):
        raise ValueError(f"brake must be a bool, got {brake!r}")
    return r


def _check_trajext_env(env: gym.Env[Any, Any]) -> Any:
    """``env.unwrapped`` of a TrajExt env with its Box action space and no action wrapper in
    between (the mask checks the grid actions on ``env.unwrapped``)."""
    base = env.unwrapped
    if not callable(getattr(base, "check_waypoints", None)) or not hasattr(base, "config"):
        raise ValueError(
            f"env must be a TrajExt environment (with check_waypoints), got {type(base).__name__}"
        )
    box = env.action_space
    if not isinstance(box, spaces.Box) or box.shape != (base.config.action_dim,):
        raise ValueError(f"env must have the TrajExt Box action space, got {box!r}")
    inner: Any = env
    while isinstance(inner, gym.Wrapper):
        if isinstance(inner, gym.ActionWrapper):
            raise ValueError(
                f"env must not contain an action wrapper ({type(inner).__name__}): the mask "
                "checks the grid actions on env.unwrapped"
            )
        inner = inner.env
    return base


def _grid_actions(
    r: NDArray[np.float64],
    n_directions: int,
    include_none: bool,
    stop_action: bool,
    env: gym.Env[Any, Any],
) -> NDArray[np.float64]:
    """The env action of every grid index: NONE first (if any), then the rings, ring-major."""
    box = env.action_space
    theta = 2.0 * np.pi * np.arange(n_directions) / n_directions
    dirs = unit_vectors(theta)
    rings = (r[:, None, None] * dirs[None, :, :]).reshape(-1, 2)  # ring-major
    xy = np.clip(rings, box.low[:2], box.high[:2])  # type: ignore[attr-defined]
    if include_none:
        xy = np.concatenate((np.zeros((1, 2)), xy), axis=0)
    if not stop_action:
        return xy
    go = np.full((xy.shape[0], 1), -1.0)
    if include_none:
        go[0, 0] = 1.0
    return np.concatenate((xy, go), axis=1)


class DiscreteWaypoints(
    gym.ActionWrapper[NDArray[np.float32], np.int64, NDArray[np.float32]],
    gym.utils.RecordConstructorArgs,
):
    r"""Designate the waypoint from a fixed polar grid, with an action mask of the feasible ones.

    The paper's retry loop (DesignateWaypoint → CheckRestrictions → next candidate, Kawabata
    2016, Algorithm 1) turned into an action mask: the continuous ``Box`` action of a
    ``TrajExt/*`` environment becomes ``Discrete(n)``, and :meth:`action_masks` says which of the
    ``n`` candidates the environment would accept now (one batched what-if query,
    ``env.unwrapped.check_waypoints``). It works with sb3-contrib's ``MaskablePPO`` as is.

    ## Action Space

    ``Discrete(K + 1)`` with ``K = n_directions · len(radii)`` (``Discrete(K)`` with
    ``include_none=False``, the grid then starting at index 0; one more with ``brake=True``,
    BRAKE being the last index):

    * index 0 = NONE. With ``stop_action=True`` in the env config it is the voluntary stop
      (``(0, 0, +1)``: come to rest at the end of the current segment, no penalty, always
      accepted). Otherwise it is the zero action ``(0, 0)``, "come to rest at the anchor": a
      waypoint like the others, which the restrictions may reject (it is then masked like any
      other candidate).
    * indices ``1 + i·n_directions + j`` (ring ``i``, direction ``j``): the env action
      ``radii[i] · (cos θ_j, sin θ_j)`` with ``θ_j = 2πj / n_directions``, in the env's action
      units (robot frame at the decision time, relative to the anchor; a radius of 1 is
      ``action_scale`` metres, 0.8 m by default), clipped to the box; with ``stop_action=True``
      the third component is -1 (go).
    * with ``brake=True`` (2-D action only), the last index = BRAKE: designate a waypoint the
      environment rejects — the first masked-out index, in index order — i.e. Algorithm 1's
      STOP (the rejection penalty applies; the robot drives to its stop point and restarts from
      rest, where every direction is reachable). With the 2-D action this is the only way to
      brake, and hand-written designators rely on it (pursuit designates the leader's position
      and lets the check reject it). BRAKE is masked in exactly when some candidate is rejected.

    :attr:`grid_actions` holds the ``(n, action_dim)`` env action of every index;
    :meth:`to_discrete` maps a continuous env action to the nearest index (behaviour cloning of
    continuous designators). The observation space, rewards and ``info`` are the env's.

    ## Action mask

    :meth:`action_masks` returns a ``(n,)`` bool array: True where ``check_waypoints`` accepts
    the candidate now (restrictions and collision sweep — the very test ``step`` applies, so a
    masked-in action is never rejected, BRAKE apart). It is computed by ONE batched ``check_waypoints`` call
    on the current state, on the first call after a ``reset``/``step``, and cached until the next
    one. If no candidate is accepted, NONE alone is unmasked (all indices with
    ``include_none=False``, BRAKE alone with ``brake=True``): the env then applies its usual handling — with ``stop_action`` the
    voluntary stop; otherwise the zero action is rejected (penalty, Algorithm 1's STOP) and the
    robot restarts from rest later; while coasting (STOP, m > 2, not yet at rest) the action is
    ignored. Choosing a masked-out index is allowed: the env rejects it as it would the
    continuous action. The mask is read through wrappers and VecEnvs by
    ``sb3_contrib.common.maskable.utils.get_action_masks`` (``env_method("action_masks")``,
    which uses gymnasium's ``get_wrapper_attr``), e.g. under ``Monitor`` or ``make_vec_env``.

    ## Example

    ::

        import gymnasium as gym
        import trajext_gym
        from sb3_contrib import MaskablePPO
        from sb3_contrib.common.maskable.utils import get_action_masks
        from stable_baselines3.common.env_util import make_vec_env
        from trajext_gym.envs import DiscreteWaypoints

        venv = make_vec_env("TrajExt/LeaderFollow-v0", n_envs=4, wrapper_class=DiscreteWaypoints)
        model = MaskablePPO("MlpPolicy", venv, seed=0).learn(100_000)
        obs = venv.reset()
        actions, _ = model.predict(obs, action_masks=get_action_masks(venv), deterministic=True)

    Args:
        env: a ``TrajExt/*`` environment (``gymnasium.make`` result or the raw env). No
            action-transforming wrapper may sit between it and the raw env (the mask checks the
            grid actions on ``env.unwrapped``).
        n_directions: directions per ring (int >= 1).
        radii: ring radii in action units, each in (0, 1], distinct.
        include_none: add the NONE index 0 (default True).
        brake: add the BRAKE index (last): the first rejected candidate (default False; needs
            ``stop_action=False``, where NONE is the voluntary stop).

    Raises:
        ValueError: a bad argument (the message names it), or ``env`` is not a TrajExt
            environment with a ``Box`` action space.
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        n_directions: int = 16,
        radii: Sequence[float] = (0.3, 0.6, 1.0),
        include_none: bool = True,
        brake: bool = False,
    ) -> None:
        gym.utils.RecordConstructorArgs.__init__(
            self, n_directions=n_directions, radii=radii, include_none=include_none, brake=brake
        )
        gym.ActionWrapper.__init__(self, env)
        r = _check_grid_args(n_directions, radii, include_none, brake)
        base = _check_trajext_env(env)
        self.n_directions = int(n_directions)
        self.radii: tuple[float, ...] = tuple(float(x) for x in r)
        self.include_none = bool(include_none)
        self.stop_action = bool(base.config.stop_action)
        if brake and self.stop_action:
            raise ValueError("brake needs stop_action=False (with stop_action, NONE is the stop)")
        self.brake = bool(brake)
        grid = _grid_actions(r, self.n_directions, self.include_none, self.stop_action, env)
        self._grid: NDArray[np.float32] = grid.astype(np.float32)
        self._grid.setflags(write=False)
        self._grid64 = self._grid.astype(np.float64)
        self.action_space = spaces.Discrete(self._grid.shape[0] + int(self.brake))
        self._mask: NDArray[np.bool_] | None = None
        self._mask_key: tuple[Any, float] | None = None

    # ------------------------------------------------------------------------------------------
    @property
    def grid_actions(self) -> NDArray[np.float32]:
        """``(n, action_dim)`` float32 env action of every index but BRAKE (read-only)."""
        return self._grid

    @property
    def brake_index(self) -> int | None:
        """Index of BRAKE (the last), or None without ``brake``."""
        return self._grid.shape[0] if self.brake else None

    @property
    def none_index(self) -> int | None:
        """Index of NONE (0), or None with ``include_none=False``."""
        return 0 if self.include_none else None

    def observe(self, obs: NDArray[np.floating]) -> None:
        """Set the grid for the decision at observation ``obs``: nothing to do for this fixed
        grid (subclasses whose candidates depend on the observation override it)."""

    def action(self, action: Any) -> NDArray[np.float32]:
        """The env action of discrete index ``action`` (an int, or an integer 0-d/size-1 array).

        Raises:
            ValueError: not an integer in ``[0, n)``.
        """
        i = self._index(action)
        if i == self.brake_index:
            return self.action_for(i, self.action_masks())
        return self._grid[i].copy()

    def action_for(self, action: Any, mask: ArrayLike) -> NDArray[np.float32]:
        """The env action of index ``action`` given the decision's ``mask`` (which BRAKE
        needs: the first masked-out index; the first candidate when none is masked out)."""
        i = self._index(action)
        if i != self.brake_index:
            return self._grid[i].copy()
        return self._brake_action(mask)

    def _brake_action(self, mask: ArrayLike) -> NDArray[np.float32]:
        """BRAKE's env action: the first candidate ``mask`` rejects, else the first one."""
        rejected = np.flatnonzero(~np.asarray(mask, dtype=bool)[: self._grid.shape[0]])
        return self._grid[int(rejected[0]) if rejected.size else 0].copy()

    def _index(self, action: Any) -> int:
        a = np.asarray(action)
        if a.size != 1 or a.ndim > 1 or not np.issubdtype(a.dtype, np.integer):
            raise ValueError(f"action must be an integer index, got {action!r}")
        i = int(a.reshape(()))
        n = self._grid.shape[0] + int(self.brake)
        if not 0 <= i < n:
            raise ValueError(f"action must be in [0, {n}), got {i}")
        return i

    def step(
        self, action: Any
    ) -> tuple[NDArray[np.float32], SupportsFloat, bool, bool, dict[str, Any]]:
        inner: Any = self.env  # (gymnasium types Wrapper.env with the wrapper's action type)
        result = inner.step(self.action(action))
        self._mask = None
        self.observe(result[0])
        return result

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        self._mask = None
        obs, info = self.env.reset(seed=seed, options=options)
        self.observe(obs)
        return obs, info

    def action_masks(self) -> NDArray[np.bool_]:
        """``(n,)`` bool: True where the candidate would be accepted now (see the class docstring).

        Cached per decision (one batched ``check_waypoints`` call after each reset/step); if no
        candidate is accepted, NONE alone is True (every index with ``include_none=False``).
        Returns a fresh copy.
        """
        base: Any = self.env.unwrapped
        ext = base.extender  # raises ResetNeeded before the first reset
        t = float(ext.t)
        cached = self._mask_key
        if self._mask is None or cached is None or cached[0] is not ext or cached[1] != t:
            self._mask = self._compute_mask(base)
            self._mask_key = (ext, t)
        return self._mask.copy()

    def masks_for(self, env: gym.Env[Any, Any]) -> NDArray[np.bool_]:
        """:meth:`action_masks` of this grid for another env's current state (same rules).

        For a policy that acts on an env this wrapper does not step (e.g. an evaluation env);
        ``env`` must have the same action space as the wrapped one. Cached like
        :meth:`action_masks` when ``env`` is the wrapped env.
        """
        base: Any = env.unwrapped
        if base is self.env.unwrapped:
            return self.action_masks()
        if getattr(base, "action_space", None) != self.env.unwrapped.action_space:
            raise ValueError(f"env has another action space: {getattr(base, 'action_space', None)}")
        return self._compute_mask(base)

    def _compute_mask(self, base: Any) -> NDArray[np.bool_]:
        ok = np.array(base.check_waypoints(self._grid64).ok, dtype=bool)
        if self.brake:
            return np.append(ok, not ok.all())
        if not ok.any():
            if self.include_none:
                ok[0] = True
            else:
                ok[:] = True
        return ok

    def label(self, action: ArrayLike) -> int:
        """The index that does now what the continuous env ``action`` does (behaviour cloning
        of a designator into a grid with BRAKE): BRAKE when the environment would reject
        ``action`` (Algorithm 1's STOP, which BRAKE is), else the accepted index nearest to it.

        Raises:
            ValueError: the grid has no BRAKE, or a bad action (as :meth:`to_discrete`).
        """
        if not self.brake:
            raise ValueError("label needs a grid with brake=True (else use to_discrete)")
        index = self.to_discrete(action)  # (validates the action)
        base: Any = self.env.unwrapped
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        if not base.check_waypoint(a).ok:
            return int(self._grid.shape[0])
        mask = self.action_masks()[: self._grid.shape[0]]
        if not mask[index]:
            d2 = ((self._grid64[:, :2] - a[None, :2]) ** 2).sum(axis=1)
            index = int(np.argmin(np.where(mask, d2, np.inf)))
        return int(index)

    def to_discrete(self, action: ArrayLike) -> Any:
        """Nearest grid index of a continuous env action (``(action_dim,)`` -> int,
        ``(N, action_dim)`` -> ``(N,)`` int64).

        The action is clipped to the box first; nearness is the Euclidean distance of the 2-D
        waypoint part, NONE counting as the zero step (its waypoint is the anchor: "come to rest
        where the current segment stops", also with ``stop_action``). With ``stop_action=True``
        a stop request (third component > 0) maps to NONE. (With BRAKE, :meth:`label` maps an
        action by what it does now.)

        Raises:
            ValueError: wrong shape, non-finite values, or a stop request with
                ``include_none=False``.
        """
        a = np.asarray(action, dtype=np.float64)
        dim = self._grid.shape[1]
        single = a.ndim == 1
        if a.ndim not in (1, 2) or a.shape[-1] != dim:
            raise ValueError(f"action must have shape ({dim},) or (N, {dim}), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError("action must be finite")
        a2 = np.clip(a.reshape(-1, dim), -1.0, 1.0)
        pts = self._grid64[:, :2]
        d2 = ((a2[:, None, :2] - pts[None, :, :]) ** 2).sum(axis=-1)
        idx = np.argmin(d2, axis=1).astype(np.int64)
        if self.stop_action:
            stop = a2[:, 2] > 0.0
            if stop.any() and not self.include_none:
                raise ValueError("a stop request cannot be mapped: include_none=False")
            idx[stop] = 0
        return int(idx[0]) if single else idx

    def __repr__(self) -> str:
        return (
            f"<DiscreteWaypoints(n_directions={self.n_directions}, radii={self.radii}, "
            f"include_none={self.include_none}, brake={self.brake}){self.env}>"
        )


POLAR_MODES = ("scaled", "nearest")
"""How :class:`PolarWaypoints` reads a GO action (see its docstring)."""


class PolarWaypoints(DiscreteWaypoints):
    r"""A continuous designation made for learning: BRAKE or GO, and a GO the env accepts.

    The paper's waypoint action makes braking a side effect of an infeasible request: with the
    2-D ``Box`` action a rejected waypoint is Algorithm 1's STOP, and while the robot moves the
    accepted waypoints are a narrow forward wedge, so the exploration noise of a Gaussian policy
    (PPO, SAC) mostly brakes. This wrapper separates the two. It keeps a
    :class:`DiscreteWaypoints` probe grid (NONE plus ``n_directions × len(radii)`` polar
    points, one batched what-if check per decision) and maps a continuous action into the
    accepted part of it.

    ## Action Space

    ``Box(-1, 1, (3,), float32)``, ``a = (gate, u, v)``:

    * ``gate > brake_threshold``: **BRAKE**, exactly as :class:`DiscreteWaypoints`' BRAKE index:
      a waypoint the env rejects (the first rejected candidate, NONE first), i.e. Algorithm
      1's STOP: the robot drives to its stop point and restarts from rest, where every
      direction is reachable (the rejection penalty applies). When the env rejects nothing
      (the robot is at rest), NONE: stay. :attr:`last_brake` is True.
    * ``gate <= brake_threshold`` and ``mode="nearest"`` (the default): **GO** to the waypoint ``(u, v)``, the env's own
      action (robot frame, relative to the anchor, in action units); when the env would reject
      it, to the accepted probe point nearest to it (:attr:`last_fallback` is True).
    * ``gate <= brake_threshold`` and ``mode="scaled"``: **GO** with ``u`` = direction and ``v``
      = reach, towards ``φ = π · u`` in the robot frame (0 = straight ahead, the robot's
      heading at the decision time):

      1. the probe grid gives, per grid direction ``θ_j``, the smallest and largest accepted
         probe radius (``lo_j``, ``hi_j``; a direction with none is *closed*);
      2. if both grid directions around ``φ`` are open, the waypoint direction is ``φ`` and
         ``lo``/``hi`` are interpolated linearly in angle between them; otherwise it is the open
         grid direction nearest to ``φ`` (the lower index on a tie) with its ``lo``/``hi``;
      3. the radius is ``lo + s · (hi - lo)`` with ``s = (v + 1) / 2``, in action units;
      4. that waypoint is checked (one more what-if query); if the env would reject it (the
         accepted set is not convex between probes), the accepted probe point nearest to it
         is used instead (:attr:`last_fallback` is True).

    In both modes a GO is accepted whenever some probe point is. If none is, the GO becomes a
    BRAKE (:attr:`last_brake` is True). Out-of-box actions are clipped to ``[-1, 1]`` first.

    The observation space, rewards and ``info`` are the env's. :meth:`action_masks` returns
    the probe grid's verdicts (NONE first) as they are, for inspection.

    ## Cost

    Two ``check_waypoints`` calls per decision: the probe grid (``1 + n_directions ·
    len(radii)`` candidates, cached as for :class:`DiscreteWaypoints`) and the chosen waypoint.

    Args:
        env: a ``TrajExt/*`` environment (as for :class:`DiscreteWaypoints`).
        n_directions: probe directions (int >= 2).
        radii: probe radii in action units, each in (0, 1], distinct.
        mode: ``"scaled"`` or ``"nearest"``: how a GO action is read (above).
        brake_threshold: the gate above which the action brakes, in [-1, 1). A Gaussian
            policy starts with its mean near 0, so it sets how often an untrained policy
            brakes (with SB3's initial σ = e^-1: 50% at 0, 9% at 0.5, 2% at 0.75).

    Raises:
        ValueError: a bad argument (the message names it), or ``env`` is not a TrajExt
            environment with a ``Box`` action space.
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        n_directions: int = 16,
        radii: Sequence[float] = (0.25, 0.5, 0.75, 1.0),
        mode: str = "nearest",
        brake_threshold: float = 0.0,
    ) -> None:
        if isinstance(n_directions, (int, np.integer)) and not isinstance(n_directions, bool):
            if n_directions < 2:
                raise ValueError(f"n_directions must be an int >= 2, got {n_directions!r}")
        if mode not in POLAR_MODES:
            raise ValueError(f"mode must be one of {POLAR_MODES}, got {mode!r}")
        if not isinstance(brake_threshold, (int, float)) or not -1.0 <= brake_threshold < 1.0:
            raise ValueError(
                f"brake_threshold must be a number in [-1, 1), got {brake_threshold!r}"
            )
        gym.utils.RecordConstructorArgs.__init__(
            self, n_directions=n_directions, radii=radii, mode=mode, brake_threshold=brake_threshold
        )
        super().__init__(env, n_directions=n_directions, radii=radii, include_none=True)
        self.mode = mode
        self.brake_threshold = float(brake_threshold)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)  # type: ignore[assignment]
        self.last_brake = False
        self.last_fallback = False

    def action(self, action: Any) -> NDArray[np.float32]:
        """The env action of the continuous ``action`` on the wrapped env (see the class
        docstring); sets :attr:`last_brake` and :attr:`last_fallback`."""
        return self.action_on(action, self.env)

    def action_on(self, action: Any, env: gym.Env[Any, Any]) -> NDArray[np.float32]:
        """:meth:`action` for the current state of ``env`` (the wrapped env, or another env
        with the same action space, e.g. an evaluation env a designator acts in)."""
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (3,) or not np.all(np.isfinite(a)):
            raise ValueError(f"action must be 3 finite numbers, got {action!r}")
        a = np.clip(a, -1.0, 1.0)
        self.last_brake, self.last_fallback = False, False
        full = self.masks_for(env)
        mask = full[1:].reshape(len(self.radii), self.n_directions)
        if a[0] > self.brake_threshold or not mask.any():
            self.last_brake = True
            return self._brake_action(full)
        if self.mode == "scaled":
            wp = self._go(float(a[1]), float(a[2]), mask)
        else:
            wp = self._grid64[1].copy()
            wp[:2] = a[1:]
        wp = wp.astype(np.float32).astype(np.float64)  # check what step will receive
        if not bool(env.unwrapped.check_waypoints(wp[None, :]).ok[0]):  # type: ignore[attr-defined]
            self.last_fallback = True
            wp = self._nearest_accepted(wp, mask)
        return wp.astype(np.float32)

    def _compute_mask(self, base: Any) -> NDArray[np.bool_]:
        """The probe grid's verdicts as they are (no fallback unmasking)."""
        return np.array(base.check_waypoints(self._grid64).ok, dtype=bool)

    def _go(self, direction: float, reach: float, mask: NDArray[np.bool_]) -> NDArray[np.float64]:
        """The GO waypoint (steps 1-3 of the class docstring) as an env action row."""
        r = np.asarray(self.radii)[:, None]
        lo = np.where(mask, r, np.inf).min(axis=0)  # (n_directions,)
        hi = np.where(mask, r, -np.inf).max(axis=0)
        n = self.n_directions
        u = (direction * 0.5 * n) % n  # φ in grid steps, in [0, n)
        j0 = int(u) % n
        j1 = (j0 + 1) % n
        w = u - int(u)
        if np.isfinite(lo[j0]) and np.isfinite(lo[j1]):
            angle = math.pi * direction
            low = (1.0 - w) * lo[j0] + w * lo[j1]
            high = (1.0 - w) * hi[j0] + w * hi[j1]
        else:
            steps = np.arange(n, dtype=np.float64)
            dist = np.abs(((steps - u) + 0.5 * n) % n - 0.5 * n)
            j = int(np.argmin(np.where(np.isfinite(lo), dist, np.inf)))
            angle, low, high = 2.0 * math.pi * j / n, lo[j], hi[j]
        s = 0.5 * (reach + 1.0)
        rho = low + s * (high - low)
        row = self._grid64[1].copy()
        row[:2] = np.clip(rho * unit_vectors([angle])[0], -1.0, 1.0)
        return row

    def _nearest_accepted(
        self, wp: NDArray[np.float64], mask: NDArray[np.bool_]
    ) -> NDArray[np.float64]:
        """The accepted probe point nearest to ``wp`` (ties: the lower grid index)."""
        rings = self._grid64[1:]
        d2 = (rings[:, 0] - wp[0]) ** 2 + (rings[:, 1] - wp[1]) ** 2
        k = int(np.argmin(np.where(mask.reshape(-1), d2, np.inf)))
        return rings[k].copy()

    def __repr__(self) -> str:
        return (
            f"<PolarWaypoints(n_directions={self.n_directions}, radii={self.radii}, "
            f"mode={self.mode!r}, brake_threshold={self.brake_threshold}){self.env}>"
        )


__all__ += ["PolarWaypoints"]


class SafetyGymnasiumAPI(
    gym.Wrapper[NDArray[np.float32], NDArray[np.float32], NDArray[np.float32], NDArray[np.float32]],
    gym.utils.RecordConstructorArgs,
):
    r"""Safety-Gymnasium's step API: ``(obs, reward, cost, terminated, truncated, info)``.

    Constrained RL (a CMDP: maximise the return subject to an expected episode cost ≤ a budget)
    reads the cost as the third element of ``step``'s result, as Safety-Gymnasium environments
    return it. This wrapper does that for a ``TrajExt/*`` environment, taking the cost from
    ``info["cost"]`` — the same convention as Safety-Gymnasium's own
    ``Gymnasium2SafetyGymnasium`` wrapper: ``info`` is passed on unchanged (it keeps its
    ``"cost"`` key) and ``reset`` is untouched (``(obs, info)``).

    ## Cost

    ``info["cost"]`` of :class:`~trajext_gym.envs.leader_follow.LeaderFollowEnv`, per step: 1.0
    when the designated waypoint was rejected (a restriction or the collision sweep failed,
    ``info["restriction_failed"]``) or the robot touched something (``info["collision"]``),
    else 0.0. A voluntary stop and coasting cost nothing; 0.0 after ``reset``. The episode cost
    is thus the number of rejected waypoints plus one on a collision. The reward keeps its own
    rejection and collision penalties: set ``reward=RewardWeights(rejection=0.0, ...)`` to leave
    them to the constraint alone.

    Put it outermost: Gymnasium's own wrappers (``TimeLimit``, ``RecordEpisodeStatistics``,
    SB3's ``Monitor``...) expect the 5-tuple, so wrap them, not the other way round.

    ## Example

    ::

        import gymnasium as gym
        import trajext_gym
        from trajext_gym.envs import SafetyGymnasiumAPI

        env = SafetyGymnasiumAPI(gym.make("TrajExt/LeaderFollow-v0"))
        obs, info = env.reset(seed=0)
        obs, reward, cost, terminated, truncated, info = env.step(env.action_space.sample())

    Args:
        env: a Gymnasium environment whose ``step`` info has a ``"cost"`` entry (every
            ``TrajExt/*`` id).

    Raises:
        ValueError: ``env`` is not a ``gymnasium.Env``; from ``step``: the info has no
            ``"cost"`` or it is not a finite real number (the message says which).
    """

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        if not isinstance(env, gym.Env):
            raise ValueError(f"env must be a gymnasium.Env, got {type(env).__name__}")
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.Wrapper.__init__(self, env)

    def step(  # type: ignore[override]
        self, action: Any
    ) -> tuple[NDArray[np.float32], SupportsFloat, float, bool, bool, dict[str, Any]]:
        """Step the env; the cost is ``info["cost"]`` (see the class docstring)."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        if "cost" not in info:
            raise ValueError(
                "the info dict has no 'cost' entry, which the Safety-Gymnasium API requires"
            )
        raw = info["cost"]
        if isinstance(raw, (bool, np.bool_)) or not isinstance(raw, (int, float, np.number)):
            raise ValueError(f"info['cost'] must be a real number, got {raw!r}")
        cost = float(raw)
        if not np.isfinite(cost):
            raise ValueError(f"info['cost'] must be finite, got {cost}")
        return obs, reward, cost, terminated, truncated, info


__all__ += ["SafetyGymnasiumAPI"]
