"""The leader: a person walking through the world on analytic, obstacle-free legs.

The leader moves on *legs* of constant velocity (a pause is a leg of zero velocity). Each moving
leg is planned once, when it is needed, and checked once with a pymunk thick-segment query at
``leader_radius + leader_margin`` against the obstacles and the arena walls: a leg is only
accepted when that query finds nothing, so the leader is obstacle-free *by construction* and an
advance of any duration is one compiled kernel call (:mod:`trajext_gym.world._leader_kernels`:
times, positions on the legs and the yield pre-test), not a physics integration. A leg ending
past an arena wall (by more than 1e-6 m beyond the clearance) is refused without the query,
which would refuse it too.

Motion models (:data:`~trajext_gym.world.config.LEADER_MODELS`), each a short pattern of legs:

- ``"walk"``: one walking leg, heading turned by at most ``leader_turn_max`` from the last one;
- ``"stop_and_go"``: a walking leg then a pause of ``leader_pause`` seconds;
- ``"reversal"``: a walking leg then a leg walked back (heading + pi, +-0.3 rad), so a follower
  may have to back up.

With ``leader_mix="per_leg"`` every pattern draws its model from ``leader_model_probs``; with
``"per_episode"`` one model is drawn at reset and kept. When no candidate leg is clear (rare, in
tight corners) the leader walks back along its previous moving leg, which is clear by
construction.

Yielding to the robot: :meth:`Leader.advance` may be given the robot's positions at the
substep times of the advance. The planned positions are tested against them in one vectorised
distance test; only when one comes within ``yield_reach = robot_radius + leader_radius +
leader_yield_margin`` are the substeps from there on walked one by one. A substep move that ends
within ``yield_reach`` of the robot *and* brings the leader closer to it is not made: the leader
holds its position for that substep (a ``"yield"`` leg of zero velocity is inserted and the rest of
the plan is delayed by the substep). After ``leader_yield_patience`` seconds of waiting in a row it
replans: the plan is cut at the current position and a new clear walking leg heading away from the
robot is drawn from the stored generator. Moves away from or past the robot are always made.
Without robot positions nothing of this runs (bit for bit the plan-only walk).

Randomness: the generator given to :meth:`Leader.reset` is stored and used for every later leg;
:meth:`Leader.advance` accepts another generator, which then replaces the stored one.

Planning: :meth:`Leader.resample` redraws everything an observer cannot see (the rest of the
current leg, what follows it, pause and yield timers, the generator) from an observed position
and velocity. ``copy.deepcopy`` of a leader (environment snapshots) is exact and shares only
constants (:meth:`Leader.__deepcopy__`).
"""

from __future__ import annotations

import bisect
import copy
import math
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajext_gym._bitgen import draw_source, rewind, saved_state
from trajext_gym.world._leader_kernels import (
    L,
    all_finite,
    eval_legs,
    min_dist2_at_most,
    walk_ahead,
)
from trajext_gym.world._planner_kernel import KINDS, NEED_PYTHON, P, S, plan_legs
from trajext_gym.world._yield_kernel import W, yield_walk
from trajext_gym.world.config import LEADER_MODELS, WorldConfig

__all__ = ["Leader"]

FloatArray = NDArray[np.float64]

#: legs kinds
WALK, PAUSE, REVERSE, YIELD = "walk", "pause", "reverse", "yield"
_REVERSE_JITTER = 0.3  # [rad]
_WALK_TRIES = 16
_REVERSE_TRIES = 8
_AWAY_TRIES = 16
_EPS_T = 1e-9  # [s] time tolerance when matching leg boundaries
_NO_ROBOT = np.zeros((0, 2))  # the kernels' "no robot path"
_NO_ROBOT.setflags(write=False)
_RESAMPLE_HALVINGS = 6  # resample: the current leg's rest is halved this often until clear
_KIND_CODES = {kind: float(code) for code, kind in enumerate(KINDS)}  # (the leg table's codes)
_MODEL_CODES = {model: float(code) for code, model in enumerate(LEADER_MODELS)}
_STANDING_CODES = (_KIND_CODES[PAUSE], _KIND_CODES[YIELD])
#: the compiled planner's constant tables by (config, leg-check margin): built once per config,
#: shared by the leaders of every reset (never written)
_PLAN_CONSTS: dict[tuple[WorldConfig, float], tuple[FloatArray, ...]] = {}
_PLAN_ROWS = 64  # legs one compiled planning pass may add (more: it plans in Python)
_TABLE_ROWS = 2 * _PLAN_ROWS  # the leg table's first capacity (doubled when needed)
# Leader attributes set once in __init__ from the config and never changed: shared by copies
_CONSTANT_ATTRS = frozenset(
    {
        "config",
        "radius",
        "_cum_models",
        "_sub",
        "yield_reach",
        "_reach2",
        "_walk_tries",
        "_reverse_tries",
        "_away_tries",
        "_wall_lo",
        "_wall_x",
        "_wall_y",
        "_leg_check",
        "_plan_consts",
    }
)


class Leader:
    """A disc of radius ``config.leader_radius`` walking on planned constant-velocity legs.

    Args:
        config: the world configuration (speeds, turn limit, leg lengths, pauses, model mix).
        clear_path: ``clear_path(a, b) -> bool``, True when a disc of radius
            ``leader_radius + leader_margin`` can move straight from ``a`` to ``b`` [m]
            (``(x, y)`` tuples of floats); not asked about legs ending past an arena wall.
        leg_check: optional ``(obs, edges, discs, segments, margin)``: the scene's tables from
            which ``clear_path`` decides with
            :func:`~trajext_gym.world._kernels.thick_segment_verdict` (the world's clear-path
            query). With it the legs are planned by one compiled call
            (:mod:`~trajext_gym.world._planner_kernel`), the same legs and draws as the Python
            planner, which plans the passes where that verdict is UNSURE (and every pass
            without ``leg_check``).

    State (after :meth:`reset`): :attr:`time` [s], :attr:`position` [m], :attr:`velocity`
    [m/s], :attr:`heading` [rad] (of the last moving leg while standing), :attr:`is_standing`,
    :attr:`is_yielding`, :attr:`model` (motion model of the current pattern), :attr:`history`
    (recent positions at the substep times, oldest first).
    """

    def __init__(
        self,
        config: WorldConfig,
        clear_path: Callable[[tuple[float, float], tuple[float, float]], bool],
        leg_check: tuple[FloatArray, FloatArray, FloatArray, FloatArray, float] | None = None,
    ) -> None:
        self.config = config
        self._clear = clear_path
        self._leg_check = leg_check
        self.radius = float(config.leader_radius)
        # cumulative model probabilities as floats: bisect_right == searchsorted(side="right")
        self._cum_models: list[float] = np.cumsum(config.leader_model_probs).tolist()
        self._rng: np.random.Generator | None = None
        # the compiled planner's draw source for self._rng's bit generator (addresses valid
        # in this process only: a copy or a pickle drops it)
        self._draw_source: tuple[np.random.BitGenerator, tuple[int, int]] | None = None
        self._grid_cache: dict[int, FloatArray] = {}
        self.time = 0.0
        self._window_start = 0.0
        # the leg table: one row per planned leg, columns _leader_kernels.L, sorted by start
        # time; the first _m rows are the plan, the rest room for the planner and the yield walk
        self._legs = np.empty((_TABLE_ROWS, L.SIZE))
        self._m = 0
        self._sub = float(config.leader_substep)
        self._dur_key: float | None = None  # last valid duration and its substep count
        self._dur_n = 0
        self._heading = 0.0
        self._episode_model = LEADER_MODELS[0]
        self._history: deque[FloatArray] = deque(maxlen=int(config.leader_history))
        self.position = np.zeros(2)
        self.velocity = np.zeros(2)
        self.model = LEADER_MODELS[0]
        self._cur = 0
        #: the leader keeps this centre distance [m] from the robot when it yields
        self.yield_reach = float(
            config.robot_radius + config.leader_radius + config.leader_yield_margin
        )
        self._reach2 = self.yield_reach * self.yield_reach
        # (spread [rad], length scale) of each try of a walking / reversal / away leg
        turn = config.leader_turn_max
        self._walk_tries = [
            (min(math.pi, turn * (1.0 + a / 4.0)), 0.5 ** (a // 8)) for a in range(_WALK_TRIES)
        ]
        self._reverse_tries = [(_REVERSE_JITTER, 0.5 ** (a // 4)) for a in range(_REVERSE_TRIES)]
        self._away_tries = [
            (min(0.5 * math.pi, 0.5 * turn * (1.0 + a / 4.0)), 0.5 ** (a // 8))
            for a in range(_AWAY_TRIES)
        ]
        # a leg ending beyond these [m] reaches into an arena wall (see _try_leg)
        r_clear = float(config.leader_radius + config.leader_margin)
        self._wall_lo = r_clear - 1e-6
        self._wall_x = float(config.arena_width) - r_clear + 1e-6
        self._wall_y = float(config.arena_height) - r_clear + 1e-6
        # the compiled planner's constants (_planner_kernel.P) and tables, one set per config
        margin = leg_check[4] if leg_check is not None else 0.0
        key = (config, margin)
        if key not in _PLAN_CONSTS:
            if len(_PLAN_CONSTS) >= 64:  # (a sweep over many configs: keep the memo small)
                _PLAN_CONSTS.clear()
            consts = np.empty(P.SIZE)
            consts[[P.LEG_LO, P.LEG_HI]] = config.leader_leg_length
            consts[[P.REV_LO, P.REV_HI]] = config.leader_reverse_length
            consts[[P.PAUSE_LO, P.PAUSE_HI]] = config.leader_pause
            consts[[P.SPEED_MIN, P.SPEED_MAX]] = config.leader_speed_min, config.leader_speed_max
            consts[[P.WALL_LO, P.WALL_X, P.WALL_Y]] = self._wall_lo, self._wall_x, self._wall_y
            consts[P.R_CLEAR] = config.leader_radius + config.leader_margin  # (clear_path's)
            consts[P.MARGIN] = margin
            tables = (
                consts,
                np.array(self._cum_models),
                *map(np.array, (self._walk_tries, self._reverse_tries)),
            )
            _PLAN_CONSTS[key] = tables  # (writable, as an unpickled copy's: one kernel signature)
        self._plan_consts = _PLAN_CONSTS[key]
        self._waited = 0.0  # [s] waited in a row for the robot
        self._yielding = False  # the last substep of the last advance was a wait

    # -- setup -----------------------------------------------------------------------------
    def reset(
        self, position: FloatArray, heading: float, rng: np.random.Generator, time: float = 0.0
    ) -> None:
        """Place the leader at ``position`` [m] facing ``heading`` [rad] at ``time`` [s]; plan from ``rng``."""
        self._rng = rng
        self.time = float(time)
        self._window_start = self.time
        self._m = 0
        self._heading = float(heading)
        if self.config.leader_mix == "per_episode":
            self._episode_model = self._draw_model(rng)
        self._end_pos = (float(position[0]), float(position[1]))
        self._end_t = self.time
        self._last_move: tuple[tuple[float, float], tuple[float, float]] | None = None
        self._waited = 0.0
        self._yielding = False
        self._ensure_planned(self.time + 1e-9)
        self._history.clear()
        self._history.append(np.array(position, dtype=np.float64).reshape(1, 2))
        self._update_state()

    def __deepcopy__(self, memo: dict[int, Any]) -> Leader:
        """An exact copy (``copy.deepcopy``): it walks on exactly as this leader would.

        The generic deep copy, made faster (environment snapshots copy the leader at every
        restore): the constants set in ``__init__`` are shared, the leg table and the position
        history are copied flat, the cache of substep grids (read-only arrays) is shared per
        grid; everything else (the generator, the clear-path query bound to the world) goes
        through ``copy.deepcopy`` with ``memo``, so objects shared with the caller (the world, a
        generator) stay shared in the copy.
        """
        new = Leader.__new__(Leader)
        memo[id(self)] = new
        nv = vars(new)
        for k, v in vars(self).items():
            if k in _CONSTANT_ATTRS:
                nv[k] = v
            elif k == "_legs":
                nv[k] = v.copy()
            elif k == "_history":
                nv[k] = deque([a.copy() for a in v], maxlen=v.maxlen)
            elif k == "_grid_cache":
                nv[k] = dict(v)
            elif k == "_draw_source":
                nv[k] = None
            else:
                nv[k] = copy.deepcopy(v, memo)
        return new

    def __getstate__(self) -> dict[str, Any]:
        """The pickled state: everything but the draw source (addresses of this process)."""
        state = dict(vars(self))
        state["_draw_source"] = None
        return state

    def resample(
        self,
        position: ArrayLike,
        velocity: ArrayLike,
        rng: np.random.Generator,
        heading: float | None = None,
    ) -> None:
        """Redraw the leader's hidden state from what an observer sees: position and velocity.

        For planning under uncertainty (the ``planner`` designator samples futures of the
        leader with it). The time stays; the leader is put at ``position`` [m] moving with
        ``velocity`` [m/s], and what an observer cannot see is drawn afresh from ``rng``,
        which is stored for every later leg (as at :meth:`reset`):

        - moving (``|velocity| > 0``): it walks on with ``velocity`` for ``u·L`` m (``u``
          uniform in [0, 1), ``L`` a fresh ``leader_leg_length`` draw: the unseen rest of the
          current leg), halved up to 6 times until the leg is clear (else it stands one
          substep); the pattern it belongs to gets a fresh motion model (``leader_model_probs``;
          with ``leader_mix="per_episode"`` the episode's model is redrawn too): a pause
          follows for ``stop_and_go``, a leg walked back for ``reversal``;
        - standing: it pauses for ``u·P`` s (``P`` a fresh ``leader_pause`` draw; at least one
          substep), then walks on turning from ``heading`` [rad] (default: a uniform draw).

        Not waiting for the robot (the yield timer restarts); the legs after these are planned
        as usual; :meth:`position_at` answers the current time only. Draws, in order: the
        episode's model (per-episode mix), the pattern's model (per-leg mix), ``u`` and the
        length or duration, the heading (standing, ``heading=None``), then the legs' own.

        Raises:
            ValueError: before :meth:`reset`; a position or velocity not finite of shape
                ``(2,)``; ``rng`` not a ``numpy.random.Generator``; a non-finite heading.
        """
        if self._rng is None:
            raise ValueError("Leader.resample called before reset")
        p = np.asarray(position, dtype=np.float64)
        v = np.asarray(velocity, dtype=np.float64)
        for name, a in (("position", p), ("velocity", v)):
            if a.shape != (2,) or not all_finite(a.reshape(1, 2)):
                raise ValueError(f"resample {name} must be finite of shape (2,), got {a!r}")
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        if heading is not None and not math.isfinite(heading):
            raise ValueError(f"heading must be finite, got {heading}")
        cfg = self.config
        px, py = p.tolist()
        vx, vy = v.tolist()
        speed = math.hypot(vx, vy)
        self._rng = rng
        self._m = 0
        self._cur = 0
        self._window_start = self.time
        self._end_pos = (px, py)
        self._end_t = self.time
        self._last_move = None
        self._waited = 0.0
        self._yielding = False
        if cfg.leader_mix == "per_episode":
            self._episode_model = self._draw_model(rng)
            model = self._episode_model
        else:
            model = self._draw_model(rng)
        u, w = rng.random(2).tolist()
        if speed > 0.0:
            lo, hi = cfg.leader_leg_length
            length = u * (lo + (hi - lo) * w)
            h = math.atan2(vy, vx)
            self._heading = h
            clear = False
            for _ in range(_RESAMPLE_HALVINGS + 1):
                if length > 1e-6 and self._try_leg(h, length, speed, WALK, model):
                    clear = True
                    break
                length *= 0.5
            if not clear:
                self._add_leg(self._sub, (0.0, 0.0), PAUSE, model)
            elif model == "stop_and_go":
                plo, phi = cfg.leader_pause
                self._add_leg(plo + (phi - plo) * float(rng.random()), (0.0, 0.0), PAUSE, model)
            elif model == "reversal":
                self._reverse_leg(rng, model)
        else:
            plo, phi = cfg.leader_pause
            pause = max(self._sub, u * (plo + (phi - plo) * w))
            self._heading = (
                float(heading) if heading is not None else 2.0 * math.pi * float(rng.random())
            )
            self._add_leg(pause, (0.0, 0.0), PAUSE, model)
        self._ensure_planned(self.time + 1e-9)
        self._history.append(np.array([[px, py]]))
        self._update_state()

    # -- properties --------------------------------------------------------------------------
    @property
    def heading(self) -> float:
        """Heading of the current (or, while standing, the last) moving leg [rad]."""
        return float(self._legs[self._cur, L.HEADING])

    @property
    def is_standing(self) -> bool:
        """True while the leader pauses (zero velocity), including while it waits for the robot."""
        return self._yielding or self._legs.item(self._cur, L.KIND) in _STANDING_CODES

    @property
    def is_yielding(self) -> bool:
        """True if the leader waited for the robot during the last substep of the last advance."""
        return self._yielding

    @property
    def waited(self) -> float:
        """Time [s] the leader has waited for the robot in a row (0 once it moves again)."""
        return self._waited

    @property
    def history(self) -> FloatArray:
        """Recent positions ``(N, 2)`` at the substep times, oldest first (N <= leader_history)."""
        cap = self.config.leader_history
        return np.concatenate(list(self._history))[-cap:].copy()

    @property
    def legs(self) -> list[tuple[float, float, FloatArray, FloatArray, str]]:
        """Planned legs still in memory: ``(t0, t1, start position, velocity, kind)``."""
        return [
            (t0, t1, np.array([px, py]), np.array([vx, vy]), KINDS[int(kind)])
            for t0, px, py, vx, vy, t1, kind, _, _ in self._legs[: self._m].tolist()
        ]

    # -- motion -----------------------------------------------------------------------------
    def substep_times(self, duration: float) -> FloatArray:
        """The times ``(n,)`` [s] that :meth:`advance` of ``duration`` s would return now.

        ``time + substep * (1..n)``, the last exactly ``time + n * substep``; for computing the
        robot's positions to pass as ``robot_path`` before advancing. Same checks as
        :meth:`advance` (``ValueError`` on a bad duration).
        """
        n = self._substeps(duration)
        return self._times(n)

    def _substeps(self, duration: float) -> int:
        if duration == self._dur_key:  # the usual case: the same duration every step
            return self._dur_n
        key = duration
        duration = float(duration)
        sub = self._sub
        if not (math.isfinite(duration) and duration > 0.0):
            raise ValueError(f"step_leader duration must be finite and > 0, got {duration}")
        n = round(duration / sub)
        if n < 1 or abs(n * sub - duration) > 1e-9 * max(1.0, duration):
            raise ValueError(
                f"step_leader duration {duration} s must be a multiple of leader_substep {sub} s"
            )
        if type(key) is float:
            self._dur_key, self._dur_n = key, n
        return n

    def _times(self, n: int) -> FloatArray:
        sub = self._sub
        grid = self._grid_cache.get(n)
        if grid is None:
            grid = sub * np.arange(1, n + 1, dtype=np.float64)
            grid.setflags(write=False)  # shared by copies (__deepcopy__)
            self._grid_cache[n] = grid
        times = grid + self.time
        times[-1] = self.time + n * sub
        return times

    def advance(
        self,
        duration: float,
        rng: np.random.Generator | None = None,
        robot_path: ArrayLike | None = None,
    ) -> tuple[FloatArray, FloatArray]:
        """Walk for ``duration`` seconds (a positive multiple of ``leader_substep``).

        Returns ``(times (n,), positions (n, 2))`` at the substep times
        ``time + substep * (1..n)`` of the advance (the last one is the new :attr:`time`).
        :meth:`position_at` answers any time of the last advance.

        ``robot_path`` (optional): the robot's positions ``(n, 2)`` [m] at those same times
        (see :meth:`substep_times`); the leader then yields to the robot (module docstring).
        A wrong shape or a non-finite value raises ``ValueError`` before anything changes.

        Cost: one compiled kernel (:func:`~trajext_gym.world._leader_kernels.walk_ahead`) fills
        the times and positions and makes the vectorised yield pre-test; legs are planned (rows
        added to the leg table) only when the advance runs past the plan.
        """
        n = self._substeps(duration)
        if self._rng is None:
            raise ValueError("Leader.advance called before reset")
        robot = _NO_ROBOT
        if robot_path is not None:
            robot = np.asarray(robot_path, dtype=np.float64)
            if robot.shape != (n, 2):
                raise ValueError(
                    f"robot_path must have shape ({n}, 2) (one robot position per leader substep), got {robot.shape}"
                )
        if robot_path is not None and self._end_t < self.time + n * self._sub:
            # planning changes the state: check the robot path first
            if not all_finite(robot):
                raise ValueError("robot_path must be finite")
        t_prev, sub, n, legs, i, reach2 = self._walk_ahead(duration, rng)
        times = np.empty(n)
        positions = np.empty((n, 2))
        k0, k_end, drop = walk_ahead(legs, i, t_prev, sub, robot, reach2, times, positions)
        if k0 == -2:  # the kernel checked the robot path first: nothing changed
            raise ValueError("robot_path must be finite")
        if k0 == -1:
            self._walked(rng, t_prev, positions, k_end, drop)
            return times, positions
        # a planned substep comes within yield reach: walk them one by one from there
        if rng is not None:
            self._rng = rng
        self._prune(drop)
        self._window_start = t_prev
        self.time = t_new = t_prev + n * sub
        self._yield_walk(positions, times, robot, t_prev, t_new, k0)
        self._history.append(positions)
        self._update_state(positions[-1])
        if self._yielding:
            self.velocity = np.zeros(2)
        return times, positions

    def _walked(
        self,
        rng: np.random.Generator | None,
        t_prev: float,
        positions: FloatArray,
        k_end: int,
        drop: int,
    ) -> None:
        """End an advance from ``t_prev`` that walked to ``positions (n, 2)`` (a fresh array)
        without coming within yield reach: the clock moves ``n`` substeps on, leg ``k_end``
        becomes the current one and the first ``drop`` legs are pruned (as
        :func:`~trajext_gym.world._leader_kernels.walk_ahead` returns them)."""
        if rng is not None:
            self._rng = rng
        self._window_start = t_prev
        self.time = t_prev + positions.shape[0] * self._sub
        self._history.append(positions)
        self.position = positions[-1].copy()
        if k_end != self._cur or self._yielding:  # on another leg, or moving again
            self._yielding = False
            self._cur = k_end
            legs = self._legs
            self.velocity = legs[k_end, L.VX : L.T1].copy()
            self.model = LEADER_MODELS[int(legs.item(k_end, L.MODEL))]
        self._waited = 0.0
        if drop:
            self._prune(drop)

    # -- the advance of a caller that walks the legs itself ------------------------------------
    def _walk_ahead(
        self, duration: float, rng: np.random.Generator | None
    ) -> tuple[float, float, int, FloatArray, int, float]:
        """Prepare an advance of ``duration``: plan the legs it needs (the draws of
        :meth:`advance`), then return ``(t_prev, substep, n, legs, i, reach2)``: the clock,
        the substeps, the leg table's rows in use (:meth:`_legs_rows`, a view), the current
        leg's index and the squared yield reach, the arguments of
        :func:`~trajext_gym.world._leader_kernels.walk_ahead` after the output arrays.

        :meth:`advance` walks with that kernel; a caller that walks the leader itself (the
        environment's compiled step, :func:`~trajext_gym.envs._kernels.drive_and_walk`) ends
        the advance with :meth:`_walked` if no substep came within yield reach of the robot,
        otherwise calls :meth:`advance`, which has nothing left to plan, walks the same legs
        and yields.
        """
        n = self._substeps(duration)
        if self._rng is None:
            raise ValueError("Leader.advance called before reset")
        t_prev = self.time
        t_new = t_prev + n * self._sub
        if self._end_t < t_new:
            if rng is not None:
                self._rng = rng
            self._ensure_planned(t_new)
        return t_prev, self._sub, n, self._legs_rows(), self._cur, self._reach2

    # -- yielding ------------------------------------------------------------------------------
    def _yield_walk(
        self,
        positions: FloatArray,
        times: FloatArray,
        robot: FloatArray,
        t_prev: float,
        t_new: float,
        k0: int,
    ) -> None:
        """Slow path: walk substep by substep from ``k0`` (the first within reach), waiting or
        replanning: the compiled walk on the leg table
        (:func:`~trajext_gym.world._yield_kernel.yield_walk`), which stops where the leader has
        waited for its patience; it then replans here (:meth:`_replan_away`) and goes on.

        ``positions`` (the planned ones) is overwritten in place from row ``k0`` on.
        """
        w = np.empty(W.SIZE)
        if k0 > 0:  # it moved before coming within reach
            self._waited = 0.0
            self._yielding = False
            w[W.PX], w[W.PY], w[W.T_A] = positions[k0 - 1, 0], positions[k0 - 1, 1], times[k0 - 1]
        else:
            w[W.PX], w[W.PY], w[W.T_A] = self.position[0], self.position[1], t_prev
        patience = self.config.leader_yield_patience
        j, replanned = k0, False
        while True:
            w[W.WAITED], w[W.YIELDING] = self._waited, self._yielding
            w[W.END_T], w[W.M], w[W.CUR] = self._end_t, self._m, self._cur
            self._reserve(2 * (times.shape[0] - j) + 1)  # (<= 2 legs inserted a substep)
            j = yield_walk(
                self._legs, w, positions, times, robot, j, replanned, self._reach2, patience, _EPS_T
            )
            self._m, self._cur = int(w[W.M]), int(w[W.CUR])
            self._end_t, self._waited = float(w[W.END_T]), float(w[W.WAITED])
            self._yielding = bool(w[W.YIELDING])
            if j < 0:
                return
            pos, at = (float(w[W.PX]), float(w[W.PY])), (float(robot[j, 0]), float(robot[j, 1]))
            self._replan_away(float(w[W.T_A]), pos, at, t_new)
            replanned = True

    def _leg_index(self, t: float) -> int:
        """Index of the leg holding time ``t`` (the last with ``t0 <= t``)."""
        return max(0, int(np.searchsorted(self._legs[: self._m, L.T0], t, "right")) - 1)

    def _replan_away(
        self, t_a: float, pos: tuple[float, float], robot: tuple[float, float], t_new: float
    ) -> None:
        """Cut the plan at ``t_a`` (position ``pos``) and walk a clear leg away from ``robot``."""
        rng = self._rng
        assert rng is not None
        cfg = self.config
        i = self._leg_index(t_a)
        legs = self._legs
        model = LEADER_MODELS[int(legs[i, L.MODEL])]
        keep = i + 1 if legs[i, L.T0] < t_a - _EPS_T else i
        if keep == 0:  # the plan starts at t_a: keep a zero-length yield leg (the window)
            legs[0, : L.KIND] = (t_a, pos[0], pos[1], 0.0, 0.0, t_a)
            legs[0, L.KIND] = _KIND_CODES[YIELD]
            keep = 1
        self._m = keep
        legs[keep - 1, L.T1] = t_a
        self._cur = min(self._cur, keep - 1)
        self._end_pos = (float(pos[0]), float(pos[1]))
        self._end_t = t_a
        self._last_move = None
        for t0, px, py, vx, vy, t1, kind, _, _ in reversed(legs[:keep].tolist()):
            if kind not in _STANDING_CODES:
                dt = t1 - t0
                if dt > 0.0:
                    self._last_move = ((px, py), (px + vx * dt, py + vy * dt))
                    break
        away = math.atan2(pos[1] - robot[1], pos[0] - robot[0])
        self._try_legs(rng, away, self._away_tries, cfg.leader_leg_length, WALK, model)
        self._waited = 0.0
        self._ensure_planned(t_new)

    def touches(
        self, points: FloatArray, reach2: float, positions: FloatArray | None = None
    ) -> bool:
        """True if a squared centre distance ``<= reach2`` [m^2] occurs between ``points`` and
        ``positions`` (both float64 ``(N, 2)``, paired by row), or the current :attr:`position`
        when ``positions`` is None. No rows, or a NaN distance, gives False."""
        other = self.position[None, :] if positions is None else positions
        return bool(min_dist2_at_most(points, other, reach2))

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
    def _reserve(self, rows: int) -> None:
        """Make room for ``rows`` more legs after the plan (the table's capacity doubled)."""
        need = self._m + rows
        if need > self._legs.shape[0]:
            table = np.empty((max(need, 2 * self._legs.shape[0]), L.SIZE))
            table[: self._m] = self._legs[: self._m]
            self._legs = table

    def _legs_rows(self) -> FloatArray:
        """The leg table's rows in use ``(m, L.SIZE)`` (a view), the kernels' input."""
        return self._legs[: self._m]

    def _eval(self, times: FloatArray) -> FloatArray:
        """Positions ``(N, 2)`` [m] at the times ``(N,)`` [s] (on the last leg with ``t0 <= t``)."""
        out = np.empty((times.shape[0], 2))
        eval_legs(self._legs_rows(), np.ascontiguousarray(times, dtype=np.float64), out)
        return out

    def _update_state(self, position: FloatArray | None = None) -> None:
        t = self.time
        i = self._cur
        legs = self._legs
        m = self._m
        while i + 1 < m and legs[i + 1, L.T0] <= t:
            i += 1
        while i > 0 and legs[i, L.T0] > t:
            i -= 1
        self._cur = i
        t0, px, py, vx, vy, _, _, model, _ = legs[i].tolist()
        if position is None:
            dt = t - t0
            position = np.array([px + vx * dt, py + vy * dt])
        self.position = position.copy()
        self.velocity = np.array([vx, vy])
        self.model = LEADER_MODELS[int(model)]

    def _prune(self, drop: int) -> None:
        """Drop the first ``drop`` legs (ended before the last advance began)."""
        if drop:
            m = self._m
            self._legs[: m - drop] = self._legs[drop:m]
            self._m = m - drop
            self._cur = max(0, self._cur - drop)

    def _draw_model(self, rng: np.random.Generator) -> str:
        u = float(rng.random())
        return LEADER_MODELS[min(bisect.bisect_right(self._cum_models, u), len(LEADER_MODELS) - 1)]

    def _ensure_planned(self, t: float) -> None:
        """Plan patterns of legs until the plan reaches ``t``: one compiled call with
        ``leg_check`` (:meth:`_plan_compiled`), else (or where it needs pymunk) in Python."""
        if self._end_t >= t:
            return
        if self._leg_check is not None and self._plan_compiled(t):
            return
        while self._end_t < t:
            rng = self._rng
            assert rng is not None
            model = (
                self._episode_model
                if self.config.leader_mix == "per_episode"
                else self._draw_model(rng)
            )
            self._walk_leg(rng, model)
            if model == "stop_and_go":
                lo, hi = self.config.leader_pause
                self._add_leg(lo + (hi - lo) * float(rng.random()), (0.0, 0.0), PAUSE, model)
            elif model == "reversal":
                self._reverse_leg(rng, model)

    def _plan_compiled(self, t: float) -> bool:
        """:meth:`_ensure_planned` by :func:`~trajext_gym.world._planner_kernel.plan_legs`,
        drawing from the generator; False, nothing changed (the draws taken back), where a leg
        check is UNSURE or the rows run out."""
        rng = self._rng
        assert rng is not None and self._leg_check is not None
        bits = rng.bit_generator
        source = self._draw_source
        if source is None or source[0] is not bits:
            source = self._draw_source = (bits, draw_source(bits))
        saved = saved_state(bits)
        state = np.empty(S.SIZE)
        state[S.DRAWN] = 0.0
        state[S.END_X], state[S.END_Y] = self._end_pos
        state[S.END_T], state[S.HEADING] = self._end_t, self._heading
        last = self._last_move
        state[S.HAS_LAST] = 0.0 if last is None else 1.0
        if last is not None:
            (state[S.LAST_AX], state[S.LAST_AY]), (state[S.LAST_BX], state[S.LAST_BY]) = last
        fixed = (
            LEADER_MODELS.index(self._episode_model)
            if self.config.leader_mix == "per_episode"
            else -1
        )
        self._reserve(_PLAN_ROWS)
        consts, cum, walk_tries, reverse_tries = self._plan_consts
        obs, edges, discs, segments, _ = self._leg_check
        m = plan_legs(
            source[1],
            t,
            state,
            consts,
            fixed,
            cum,
            walk_tries,
            reverse_tries,
            obs,
            edges,
            discs,
            segments,
            self._legs[: self._m + _PLAN_ROWS],
            self._m,
        )
        if m == NEED_PYTHON:  # (the rows it wrote after the plan are free rows again)
            rewind(bits, int(state[S.DRAWN]), saved)
            return False
        self._m = m
        sv = state.tolist()
        self._end_pos = (sv[S.END_X], sv[S.END_Y])
        self._end_t, self._heading = sv[S.END_T], sv[S.HEADING]
        if sv[S.HAS_LAST]:
            self._last_move = ((sv[S.LAST_AX], sv[S.LAST_AY]), (sv[S.LAST_BX], sv[S.LAST_BY]))
        return True

    def _add_leg(
        self, duration: float, velocity: tuple[float, float], kind: str, model: str
    ) -> None:
        p0 = self._end_pos
        t0 = self._end_t
        t1 = t0 + duration
        end = (p0[0] + velocity[0] * duration, p0[1] + velocity[1] * duration)
        if kind != PAUSE:
            self._last_move = (p0, end)
            self._heading = math.atan2(velocity[1], velocity[0])
        self._append_leg(t0, t1, p0, velocity, kind, model, self._heading)
        self._end_pos = end
        self._end_t = t1

    def _append_leg(
        self,
        t0: float,
        t1: float,
        p0: tuple[float, float],
        velocity: tuple[float, float],
        kind: str,
        model: str,
        heading: float,
    ) -> None:
        """Append a leg to the leg table (the plan's end is the caller's)."""
        self._reserve(1)
        self._legs[self._m] = (
            t0,
            p0[0],
            p0[1],
            velocity[0],
            velocity[1],
            t1,
            _KIND_CODES[kind],
            _MODEL_CODES[model],
            heading,
        )
        self._m += 1

    def _try_leg(self, heading: float, length: float, speed: float, kind: str, model: str) -> bool:
        """Add the leg if ``clear_path`` accepts it.

        A leg whose end lies more than 1e-6 m beyond ``leader_radius + leader_margin`` of an
        arena wall's inner face (the interior is ``[0, W] x [0, H]``) is refused without the
        query: from a clear start the thick segment reaches into the wall, so the query would
        refuse it too (about half of the refused walking tries, each a pymunk query saved).
        """
        p0 = self._end_pos
        c, s = math.cos(heading), math.sin(heading)
        ex, ey = p0[0] + length * c, p0[1] + length * s
        lo = self._wall_lo
        if ex < lo or ey < lo or ex > self._wall_x or ey > self._wall_y:
            return False
        if not self._clear(p0, (ex, ey)):
            return False
        self._add_leg(length / speed, (speed * c, speed * s), kind, model)
        return True

    def _fallback(self, rng: np.random.Generator, model: str) -> None:
        """Walk back along the previous moving leg (clear by construction), else pause 1 s."""
        speed = self._draw_speed(float(rng.random()))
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

    def _try_legs(
        self,
        rng: np.random.Generator,
        base: float,
        tries: list[tuple[float, float]],
        lengths: tuple[float, float],
        kind: str,
        model: str,
    ) -> bool:
        """Draw up to ``len(tries)`` legs until one is clear; True if one was added.

        Try ``k`` draws ``u = rng.random(3)``: heading ``base + (2 u0 - 1) * spread_k``, length
        ``(lo + (hi - lo) * u1) * scale_k`` with ``(spread_k, scale_k) = tries[k]`` and
        ``(lo, hi) = lengths``, speed from ``u2`` (:meth:`_draw_speed`).
        """
        lo, hi = lengths
        for spread, scale in tries:
            u0, u1, u2 = rng.random(3).tolist()
            heading = base + (2.0 * u0 - 1.0) * spread
            length = (lo + (hi - lo) * u1) * scale
            if self._try_leg(heading, length, self._draw_speed(u2), kind, model):
                return True
        return False

    def _walk_leg(self, rng: np.random.Generator, model: str) -> None:
        """A walking leg turned from the last heading (the turn range widens with the tries)."""
        if not self._try_legs(
            rng, self._heading, self._walk_tries, self.config.leader_leg_length, WALK, model
        ):
            self._fallback(rng, model)

    def _draw_speed(self, u: float) -> float:
        """Leg speed [m/s] from a uniform draw ``u`` in [0, 1)."""
        cfg = self.config
        return cfg.leader_speed_min + (cfg.leader_speed_max - cfg.leader_speed_min) * u

    def _reverse_leg(self, rng: np.random.Generator, model: str) -> None:
        """A leg walked back: the last heading + pi, +- the reversal jitter."""
        lengths = self.config.leader_reverse_length
        if not self._try_legs(
            rng, self._heading + math.pi, self._reverse_tries, lengths, REVERSE, model
        ):
            self._fallback(rng, model)
