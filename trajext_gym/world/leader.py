"""The leader: a person walking through the world on analytic, obstacle-free legs.

The leader moves on *legs* of constant velocity (a pause is a leg of zero velocity). Each moving
leg is planned once, when it is needed, and checked once with a pymunk thick-segment query at
``leader_radius + leader_margin`` against the obstacles and the arena walls: a leg is only
accepted when that query finds nothing, so the leader is obstacle-free *by construction* and an
advance of any duration is a few array operations, not a physics integration.

Motion models (:data:`~trajext_gym.world.config.LEADER_MODELS`), each a short pattern of legs:

- ``"walk"``: one walking leg, heading turned by at most ``leader_turn_max`` from the last one;
- ``"stop_and_go"``: a walking leg then a pause of ``leader_pause`` seconds;
- ``"reversal"``: a walking leg then a leg walked back (heading + pi, +-0.3 rad), so a follower
  may have to back up.

With ``leader_mix="per_leg"`` every pattern draws its model from ``leader_model_probs``; with
``"per_episode"`` one model is drawn at reset and kept. When no candidate leg is clear (rare, in
tight corners) the leader walks back along its previous moving leg, which is clear by
construction.

Randomness: the generator given to :meth:`Leader.reset` is stored and used for every later leg;
:meth:`Leader.advance` accepts another generator, which then replaces the stored one.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from trajext_gym.world.config import LEADER_MODELS, WorldConfig

__all__ = ["Leader"]

FloatArray = NDArray[np.float64]

#: legs kinds
WALK, PAUSE, REVERSE = "walk", "pause", "reverse"
_REVERSE_JITTER = 0.3  # [rad]
_WALK_TRIES = 16
_REVERSE_TRIES = 8


class Leader:
    """A disc of radius ``config.leader_radius`` walking on planned constant-velocity legs.

    Args:
        config: the world configuration (speeds, turn limit, leg lengths, pauses, model mix).
        clear_path: ``clear_path(a, b) -> bool``, True when a disc of radius
            ``leader_radius + leader_margin`` can move straight from ``a`` to ``b`` [m].

    State (after :meth:`reset`): :attr:`time` [s], :attr:`position` [m], :attr:`velocity`
    [m/s], :attr:`heading` [rad] (of the last moving leg while standing), :attr:`is_standing`,
    :attr:`model` (motion model of the current pattern), :attr:`history` (recent positions at the
    substep times, oldest first).
    """

    def __init__(self, config: WorldConfig, clear_path: Callable[[FloatArray, FloatArray], bool]) -> None:
        self.config = config
        self._clear = clear_path
        self.radius = float(config.leader_radius)
        self._cum_models = np.cumsum(config.leader_model_probs)
        self._rng: np.random.Generator | None = None
        self._grid_cache: dict[int, FloatArray] = {}
        self.time = 0.0
        self._window_start = 0.0
        self._legs_t0: list[float] = []
        self._legs_t1: list[float] = []
        self._legs_p0: list[tuple[float, float]] = []
        self._legs_v: list[tuple[float, float]] = []
        self._legs_kind: list[str] = []
        self._legs_model: list[str] = []
        self._legs_heading: list[float] = []
        self._arrays: tuple[FloatArray, FloatArray, FloatArray] | None = None
        self._heading = 0.0
        self._episode_model = LEADER_MODELS[0]
        self._history: deque[FloatArray] = deque(maxlen=int(config.leader_history))
        self.position = np.zeros(2)
        self.velocity = np.zeros(2)
        self.model = LEADER_MODELS[0]
        self._cur = 0

    # -- setup -----------------------------------------------------------------------------
    def reset(self, position: FloatArray, heading: float, rng: np.random.Generator, time: float = 0.0) -> None:
        """Place the leader at ``position`` [m] facing ``heading`` [rad] at ``time`` [s]; plan from ``rng``."""
        self._rng = rng
        self.time = float(time)
        self._window_start = self.time
        for lst in (self._legs_t0, self._legs_t1, self._legs_p0, self._legs_v, self._legs_kind, self._legs_model, self._legs_heading):
            lst.clear()
        self._arrays = None
        self._heading = float(heading)
        if self.config.leader_mix == "per_episode":
            self._episode_model = self._draw_model(rng)
        self._end_pos = (float(position[0]), float(position[1]))
        self._end_t = self.time
        self._last_move: tuple[tuple[float, float], tuple[float, float]] | None = None
        self._ensure_planned(self.time + 1e-9)
        self._history.clear()
        self._history.append(np.array(position, dtype=np.float64).reshape(1, 2))
        self._update_state()

    # -- properties --------------------------------------------------------------------------
    @property
    def heading(self) -> float:
        """Heading of the current (or, while standing, the last) moving leg [rad]."""
        return self._legs_heading[self._cur]

    @property
    def is_standing(self) -> bool:
        """True while the leader pauses (zero velocity)."""
        return self._legs_kind[self._cur] == PAUSE

    @property
    def history(self) -> FloatArray:
        """Recent positions ``(N, 2)`` at the substep times, oldest first (N <= leader_history)."""
        cap = self.config.leader_history
        return np.concatenate(list(self._history))[-cap:].copy()

    @property
    def legs(self) -> list[tuple[float, float, FloatArray, FloatArray, str]]:
        """Planned legs still in memory: ``(t0, t1, start position, velocity, kind)``."""
        return [
            (a, b, np.array(p), np.array(v), k)
            for a, b, p, v, k in zip(self._legs_t0, self._legs_t1, self._legs_p0, self._legs_v, self._legs_kind, strict=True)
        ]

    # -- motion -----------------------------------------------------------------------------
    def advance(self, duration: float, rng: np.random.Generator | None = None) -> tuple[FloatArray, FloatArray]:
        """Walk for ``duration`` seconds (a positive multiple of ``leader_substep``).

        Returns ``(times (n,), positions (n, 2))`` at the substep times
        ``time + substep * (1..n)`` of the advance (the last one is the new :attr:`time`).
        :meth:`position_at` answers any time of the last advance.
        """
        duration = float(duration)
        sub = self.config.leader_substep
        if not (math.isfinite(duration) and duration > 0.0):
            raise ValueError(f"step_leader duration must be finite and > 0, got {duration}")
        n = round(duration / sub)
        if n < 1 or abs(n * sub - duration) > 1e-9 * max(1.0, duration):
            raise ValueError(f"step_leader duration {duration} s must be a multiple of leader_substep {sub} s")
        if self._rng is None:
            raise ValueError("Leader.advance called before reset")
        if rng is not None:
            self._rng = rng
        grid = self._grid_cache.get(n)
        if grid is None:
            grid = sub * np.arange(1, n + 1, dtype=np.float64)
            self._grid_cache[n] = grid
        t_prev = self.time
        t_new = t_prev + n * sub
        if self._end_t < t_new:
            self._ensure_planned(t_new)
        if self._legs_t1[0] < t_prev:
            self._prune(t_prev)
        times = grid + t_prev
        times[-1] = t_new
        i = self._cur
        if self._legs_t1[i] > t_new and self._legs_t0[i] <= t_prev:
            # fast path: the whole advance on the current leg, which stays current
            t0s, p0s, vs = self._arrays if self._arrays is not None else self._leg_arrays()
            positions = p0s[i] + vs[i] * (times - t0s[i])[:, None]
            self._window_start = t_prev
            self.time = t_new
            self._history.append(positions)
            self.position = positions[-1].copy()
            return times, positions
        positions = self._eval(times)
        self._window_start = t_prev
        self.time = t_new
        self._history.append(positions)
        self._update_state(positions[-1])
        return times, positions

    def position_at(self, t: float | FloatArray) -> FloatArray:
        """Position [m] at time(s) ``t`` within the last advance ``[time - duration, time]``.

        A float gives ``(2,)``, a 1-D array ``(N, 2)``; a time outside that window raises
        ``ValueError``.
        """
        arr = np.asarray(t, dtype=np.float64)
        scalar = arr.ndim == 0
        arr = arr.reshape(-1)
        eps = 1e-9
        if arr.size and (arr.min() < self._window_start - eps or arr.max() > self.time + eps):
            raise ValueError(
                f"leader position_at: times must lie in the last advance [{self._window_start}, {self.time}]"
            )
        out = self._eval(arr)
        return out[0] if scalar else out

    # -- internals ---------------------------------------------------------------------------
    def _leg_arrays(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        if self._arrays is None:
            arrays = (
                np.asarray(self._legs_t0, dtype=np.float64),
                np.asarray(self._legs_p0, dtype=np.float64).reshape(-1, 2),
                np.asarray(self._legs_v, dtype=np.float64).reshape(-1, 2),
            )
            for a in arrays:
                a.setflags(write=False)
            self._arrays = arrays
        return self._arrays

    def _eval(self, times: FloatArray) -> FloatArray:
        t0s, p0s, vs = self._leg_arrays()
        i = np.searchsorted(t0s, times, side="right") - 1  # <= len - 1 already
        np.maximum(i, 0, out=i)
        return p0s[i] + vs[i] * (times - t0s[i])[:, None]

    def _update_state(self, position: FloatArray | None = None) -> None:
        t = self.time
        i = self._cur
        n = len(self._legs_t0)
        while i + 1 < n and self._legs_t0[i + 1] <= t:
            i += 1
        while i > 0 and self._legs_t0[i] > t:
            i -= 1
        self._cur = i
        if position is None:
            px, py = self._legs_p0[i]
            vx, vy = self._legs_v[i]
            dt = t - self._legs_t0[i]
            position = np.array([px + vx * dt, py + vy * dt])
        self.position = position.copy()
        self.velocity = self._leg_arrays()[2][i]
        self.model = self._legs_model[i]

    def _prune(self, t_keep: float) -> None:
        drop = 0
        while drop + 1 < len(self._legs_t1) and self._legs_t1[drop] < t_keep:
            drop += 1
        if drop:
            for lst in (self._legs_t0, self._legs_t1, self._legs_p0, self._legs_v, self._legs_kind, self._legs_model, self._legs_heading):
                del lst[:drop]
            self._cur = max(0, self._cur - drop)
            self._arrays = None

    def _draw_model(self, rng: np.random.Generator) -> str:
        u = float(rng.random())
        return LEADER_MODELS[min(int(np.searchsorted(self._cum_models, u, side="right")), len(LEADER_MODELS) - 1)]

    def _ensure_planned(self, t: float) -> None:
        while self._end_t < t:
            rng = self._rng
            assert rng is not None
            model = self._episode_model if self.config.leader_mix == "per_episode" else self._draw_model(rng)
            self._walk_leg(rng, model)
            if model == "stop_and_go":
                lo, hi = self.config.leader_pause
                self._add_leg(lo + (hi - lo) * float(rng.random()), (0.0, 0.0), PAUSE, model)
            elif model == "reversal":
                self._reverse_leg(rng, model)

    def _add_leg(self, duration: float, velocity: tuple[float, float], kind: str, model: str) -> None:
        p0 = self._end_pos
        t0 = self._end_t
        t1 = t0 + duration
        self._legs_t0.append(t0)
        self._legs_t1.append(t1)
        self._legs_p0.append(p0)
        self._legs_v.append(velocity)
        self._legs_kind.append(kind)
        self._legs_model.append(model)
        self._arrays = None
        end = (p0[0] + velocity[0] * duration, p0[1] + velocity[1] * duration)
        if kind != PAUSE:
            self._last_move = (p0, end)
            self._heading = math.atan2(velocity[1], velocity[0])
        self._legs_heading.append(self._heading)
        self._end_pos = end
        self._end_t = t1

    def _try_leg(self, heading: float, length: float, speed: float, kind: str, model: str) -> bool:
        p0 = self._end_pos
        c, s = math.cos(heading), math.sin(heading)
        end = (p0[0] + length * c, p0[1] + length * s)
        if not self._clear(np.asarray(p0), np.asarray(end)):
            return False
        self._add_leg(length / speed, (speed * c, speed * s), kind, model)
        return True

    def _fallback(self, rng: np.random.Generator, model: str) -> None:
        """Walk back along the previous moving leg (clear by construction), else pause 1 s."""
        cfg = self.config
        speed = cfg.leader_speed_min + (cfg.leader_speed_max - cfg.leader_speed_min) * float(rng.random())
        if self._last_move is None:
            self._add_leg(1.0, (0.0, 0.0), PAUSE, model)
            return
        (ax, ay), (bx, by) = self._last_move
        ex, ey = self._end_pos
        dx, dy = ax - ex, ay - ey
        length = math.hypot(dx, dy)
        if length < 1e-9:  # standing at the start of the previous leg: walk it forward again
            dx, dy = bx - ex, by - ey
            length = math.hypot(dx, dy)
        if length < 1e-9:
            self._add_leg(1.0, (0.0, 0.0), PAUSE, model)
            return
        self._add_leg(length / speed, (speed * dx / length, speed * dy / length), REVERSE, model)

    def _walk_leg(self, rng: np.random.Generator, model: str) -> None:
        cfg = self.config
        for attempt in range(_WALK_TRIES):
            u = rng.random(3)
            spread = min(math.pi, cfg.leader_turn_max * (1.0 + attempt / 4.0))
            heading = self._heading + (2.0 * float(u[0]) - 1.0) * spread
            lo, hi = cfg.leader_leg_length
            length = (lo + (hi - lo) * float(u[1])) * 0.5 ** (attempt // 8)
            speed = cfg.leader_speed_min + (cfg.leader_speed_max - cfg.leader_speed_min) * float(u[2])
            if self._try_leg(heading, length, speed, WALK, model):
                return
        self._fallback(rng, model)

    def _reverse_leg(self, rng: np.random.Generator, model: str) -> None:
        cfg = self.config
        for attempt in range(_REVERSE_TRIES):
            u = rng.random(3)
            heading = self._heading + math.pi + (2.0 * float(u[0]) - 1.0) * _REVERSE_JITTER
            lo, hi = cfg.leader_reverse_length
            length = (lo + (hi - lo) * float(u[1])) * 0.5 ** (attempt // 4)
            speed = cfg.leader_speed_min + (cfg.leader_speed_max - cfg.leader_speed_min) * float(u[2])
            if self._try_leg(heading, length, speed, REVERSE, model):
                return
        self._fallback(rng, model)
