"""A native Gymnasium vector env: N leader-following environments stepped in one call.

:class:`LeaderFollowVectorEnv` is the ``vector_entry_point`` of every registered id, so::

    envs = gymnasium.make_vec("TrajExt/LeaderFollow-v0", num_envs=8,
                              vectorization_mode="vector_entry_point")

builds it (``make_vec`` passes the id's ``level`` and ``max_episode_steps``, and any config
keyword given to it). It holds N :class:`~trajext_gym.envs.leader_follow.LeaderFollowEnv`
cores and steps each through the single env's own ``step`` and ``reset``: there is one
implementation of the dynamics, and env ``i`` reset with seed ``s + i`` produces, step for
step, the episode of ``gymnasium.make(id)`` reset with seed ``s + i`` (the tests check it bit for
bit against a ``SyncVectorEnv`` of such envs, across autoresets).

Semantics are Gymnasium 1.x's (those of ``SyncVectorEnv``): ``metadata["autoreset_mode"]`` is
``AutoresetMode.NEXT_STEP`` by default (an env that ended is reset by the *next* ``step``,
which returns its reset observation with reward 0, ``terminated = truncated = False`` and its
reset info, ignoring its action); ``SAME_STEP`` (``final_obs``/``final_info`` in the info) and
``DISABLED`` (reset with ``options={"reset_mask": mask}``) are available through
``autoreset_mode=``. ``info`` is the dict of arrays Gymnasium vector envs return: every key of
the single env's info, an array over the envs, with its ``_key`` mask (nested dicts such as
``rewards`` recursively; strings and tuples as object arrays). ``call``, ``get_attr`` and
``set_attr`` are ``SyncVectorEnv``'s, on the cores, for public names only; ``call`` refuses the
methods that would move an env and ``set_attr`` the attributes the cores would not honour.
"""

from __future__ import annotations

import inspect
import operator
from collections.abc import Iterator, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import EnvSpec
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from trajext_gym.envs._kernels import clip_rows
from trajext_gym.envs.config import LeaderFollowConfig
from trajext_gym.envs.leader_follow import LeaderFollowEnv, WaypointBatchCheck

__all__ = ["LeaderFollowVectorEnv", "Transition"]

ObsArray = NDArray[np.float32]

#: One env's outcome of a vector step: ``(obs, reward, terminated, truncated, info, final)``,
#: ``final`` = ``(final_obs, final_info)`` when the env ended and was reset in the same step
#: (``SAME_STEP``), else None.
Transition = tuple[
    ObsArray, float, bool, bool, dict[str, Any], tuple[ObsArray, dict[str, Any]] | None
]

#: core methods :meth:`LeaderFollowVectorEnv.call` refuses: they would change an env's episode
#: without the vector env's bookkeeping (elapsed steps, autoresets, last observations)
_MOVING_METHODS = frozenset({"step", "reset", "set_state", "close"})
#: core methods :meth:`LeaderFollowVectorEnv.call` refuses: they would get or set any attribute,
#: around the checks of ``get_attr`` and ``set_attr``
_BYPASSING_METHODS = frozenset({"get_wrapper_attr", "set_wrapper_attr"})
#: the core attributes :meth:`LeaderFollowVectorEnv.set_attr` changes, each honoured: a core reads
#: ``render_mode`` at every render (its renderer is rebuilt for a new mode) and passes
#: ``np_random`` to the leader at every step; ``spec`` is a record nothing computes from
_SETTABLE_ATTRS = frozenset({"np_random", "render_mode", "spec"})

_REFUSED_KINDS = {"b": "booleans", "c": "complex numbers", "U": "strings", "S": "bytes"}
#: the dtypes the clipping kernel reads; other real dtypes are converted to float64 first
_KERNEL_DTYPES = (np.dtype(np.float64), np.dtype(np.float32))


def _holds_bool(seq: list[Any] | tuple[Any, ...]) -> bool:
    """Whether a nested list/tuple holds a bool (Python, numpy or a bool array) anywhere: the
    single env refuses a bool among numbers, which numpy would read as 0/1."""
    for x in seq:
        if isinstance(x, (bool, np.bool_)) or (isinstance(x, np.ndarray) and x.dtype.kind == "b"):
            return True
        if isinstance(x, (list, tuple)) and _holds_bool(x):
            return True
    return False


def _columns(
    infos: Sequence[dict[str, Any] | None],
) -> tuple[tuple[str, ...], list[tuple[Any, ...]]] | None:
    """``(keys, columns)`` of info dicts that all have the same keys (``columns[j]``: key
    ``keys[j]`` of every dict, in the first dict's key order), else None."""
    first = infos[0]
    if first is None or not first:
        return None
    keys = tuple(first)
    if not all(d is not None and len(d) == len(keys) for d in infos):
        return None
    get = operator.itemgetter(*keys)
    try:
        rows = [get(d) for d in infos]  # type: ignore[arg-type]  # (None ruled out above)
    except KeyError:  # as many keys, not the same ones
        return None
    if len(keys) == 1:  # (an itemgetter of one key returns the value itself)
        return keys, [tuple(rows)]
    return keys, list(zip(*rows, strict=True))


class LeaderFollowVectorEnv(VectorEnv):
    """``num_envs`` leader-following environments with one config, stepped together.

    Args:
        num_envs: number of environments (an int >= 1).
        render_mode: None or ``"rgb_array"`` (``render()`` returns a tuple of frames).
        max_episode_steps: the time limit (truncation) in steps, as the registered ids'
            ``TimeLimit``; None (or -1) for none. ``make_vec`` passes the id's (200).
        autoreset_mode: an :class:`~gymnasium.vector.AutoresetMode` or its value
            (``"NextStep"``, default; ``"SameStep"``; ``"Disabled"``).
        **config_kwargs: the single env's config keywords (``level``, ``dt``, ``lidar_rays``,
            ...; see :class:`~trajext_gym.envs.leader_follow.LeaderFollowEnv`). An unknown key
            or a bad value raises ``ValueError``.

    Attributes:
        envs: the N cores (``LeaderFollowEnv``, unwrapped; read them, do not step them).
        config: the shared :class:`~trajext_gym.envs.config.LeaderFollowConfig`.
    """

    metadata: dict[str, Any] = {  # noqa: RUF012
        "render_modes": ["rgb_array"],
        "render_fps": LeaderFollowEnv.metadata["render_fps"],
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **config_kwargs: Any,
    ) -> None:
        if (
            isinstance(num_envs, bool)
            or not isinstance(num_envs, (int, np.integer))
            or num_envs < 1
        ):
            raise ValueError(f"num_envs must be an int >= 1, got {num_envs!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        if max_episode_steps is not None and (
            isinstance(max_episode_steps, bool)
            or not isinstance(max_episode_steps, (int, np.integer))
            or not (max_episode_steps >= 1 or max_episode_steps == -1)
        ):
            raise ValueError(
                f"max_episode_steps must be None, -1 or an int >= 1, got {max_episode_steps!r}"
            )
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(
                f"autoreset_mode must be one of {[m.value for m in AutoresetMode]}, "
                f"got {autoreset_mode!r}"
            ) from None
        config = LeaderFollowConfig.from_kwargs(**config_kwargs)  # bad keys fail here, once
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        self.max_episode_steps = None if max_episode_steps in (None, -1) else int(max_episode_steps)
        self.autoreset_mode = mode
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.config = config
        self.envs: list[LeaderFollowEnv] = [
            LeaderFollowEnv(render_mode=render_mode, config=config) for _ in range(self.num_envs)
        ]
        first = self.envs[0]
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self._obs_shape: tuple[int, ...] = (self.num_envs, first.codec.size)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._action_shape = (self.num_envs, config.action_dim)
        self._elapsed = [0] * self.num_envs  # steps since each env's reset (the time limit)
        self._autoreset = [False] * self.num_envs  # ended: reset by the next step (NEXT_STEP)
        self._last_obs = np.zeros(self._obs_shape, dtype=np.float32)
        self._was_reset = False

    # ------------------------------------------------------------------------------------------
    # gymnasium VectorEnv API
    # ------------------------------------------------------------------------------------------
    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[ObsArray, dict[str, Any]]:
        """Reset the envs: ``seed`` None (fresh entropy for each), an int ``s`` (env ``i`` gets
        ``s + i``) or a list of N ints/None. ``options`` may hold only ``reset_mask`` (a
        ``(num_envs,)`` bool array: reset just those envs, as ``SyncVectorEnv`` does)."""
        obs, per_env = self.reset_envs(seed=seed, options=options)
        return obs, self._batch_infos(per_env)

    def reset_envs(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[ObsArray, list[dict[str, Any] | None]]:
        """:meth:`reset` with the single envs' info dicts, a list (None for an env that
        ``reset_mask`` left alone): for adapters such as the SB3 ``VecEnv`` one."""
        seeds = self._seeds(seed)
        mask = self._reset_mask(options)
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            super().reset(seed=int(seed))
        obs = np.empty(self._obs_shape, dtype=np.float32)
        infos: list[dict[str, Any] | None] = []
        for i in range(self.num_envs):
            if mask is not None and not mask[i]:
                obs[i] = self._last_obs[i]
                infos.append(None)
                continue
            obs[i], info = self._reset_env(i, seeds[i])
            infos.append(info)
            self._autoreset[i] = False
        self._last_obs = obs.copy()
        self._was_reset = True
        return obs, infos

    def step(
        self, actions: Any
    ) -> tuple[ObsArray, NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        """Step every env with its row of ``actions`` ``(num_envs, action_dim)`` (see the
        module docstring for the autoreset semantics). Any real dtype the single env takes
        is taken, converted to float64 as it converts it. A wrong shape, a non-finite value or
        what the single env refuses (booleans, also among numbers in a list; complex numbers;
        strings; objects) raises ``ValueError`` before any env moves."""
        n = self.num_envs
        obs = np.empty(self._obs_shape, dtype=np.float32)
        rewards = np.zeros(n, dtype=np.float64)
        terminated = np.zeros(n, dtype=np.bool_)
        truncated = np.zeros(n, dtype=np.bool_)
        per_env: list[dict[str, Any] | None] = []
        for i, (o, r, te, tr, info, final) in enumerate(self.transitions(actions)):
            obs[i], rewards[i], terminated[i], truncated[i] = o, r, te, tr
            if final is not None:  # (SyncVectorEnv adds these two before the reset's info)
                info = {"final_obs": final[0], "final_info": final[1], **info}
            per_env.append(info)
        self._last_obs = obs.copy()
        return obs, rewards, terminated, truncated, self._batch_infos(per_env)

    def transitions(self, actions: Any) -> Iterator[Transition]:
        """The per-env outcomes of one vector step, env by env (what :meth:`step` batches):
        for adapters that need the single envs' info dicts (the SB3 ``VecEnv`` adapter).

        The actions are validated as a whole first; the envs move as the iterator is consumed
        (consume it entirely: a partly consumed step leaves the later envs unstepped)."""
        self._require_reset()
        rows = self._check_actions(actions)
        if self.autoreset_mode is AutoresetMode.DISABLED and any(self._autoreset):
            ended = [i for i, e in enumerate(self._autoreset) if e][:10]
            raise ValueError(
                f"envs {ended} ended; with autoreset_mode DISABLED reset them first "
                "(reset(options={'reset_mask': mask}))"
            )
        return self._transitions(rows)

    def _transitions(self, rows: list[list[float]]) -> Iterator[Transition]:
        mode, limit = self.autoreset_mode, self.max_episode_steps
        for i, env in enumerate(self.envs):
            if mode is AutoresetMode.NEXT_STEP and self._autoreset[i]:
                o, info = self._reset_env(i, None)
                self._autoreset[i] = False
                yield o, 0.0, False, False, info, None
                continue
            o, r, te, tr, info = env._step_clipped(rows[i])  # (checked and clipped above)
            self._elapsed[i] += 1
            tr = bool(tr) or (limit is not None and self._elapsed[i] >= limit)
            te = bool(te)
            final = None
            if te or tr:
                if mode is AutoresetMode.SAME_STEP:
                    final = (o, info)
                    o, info = self._reset_env(i, None)
                else:
                    self._autoreset[i] = True
            yield o, float(r), te, tr, info, final

    def check_waypoints(self, actions: Any) -> list[WaypointBatchCheck]:
        """The what-if check of ``K`` candidate actions per env, ``actions (num_envs, K,
        action_dim)``: env ``i``'s :meth:`LeaderFollowEnv.check_waypoints` of ``actions[i]``
        (one batched restrictions check and sweep per env; nothing changes)."""
        self._require_reset()
        a = self._as_numeric(actions, "actions")
        dim = self.config.action_dim
        if a.ndim != 3 or a.shape[0] != self.num_envs or a.shape[2] != dim:
            raise ValueError(f"actions must have shape ({self.num_envs}, K, {dim}), got {a.shape}")
        if not np.all(np.isfinite(a)):
            bad = np.flatnonzero(~np.all(np.isfinite(a), axis=(1, 2)))
            raise ValueError(f"actions must be finite; envs {bad[:10].tolist()} have NaN/inf")
        return [env.check_waypoints(a[i]) for i, env in enumerate(self.envs)]

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """``SyncVectorEnv.call``: each core's method ``name`` called with the arguments, or
        its attribute's value when it is not callable, as a tuple over the envs.

        ``name`` must be a public attribute of the cores (no leading underscore:
        ``ValueError``; unknown: ``AttributeError``), and not one of :data:`_MOVING_METHODS`
        (``step``, ``reset``, ``set_state``, ``close``): those would move an env behind this
        vector env's back (its time limit and autoreset bookkeeping); use its own ``step``,
        ``reset`` and ``close``. Nor ``get_wrapper_attr``/``set_wrapper_attr``, which would
        reach any attribute around :meth:`get_attr`'s and :meth:`set_attr`'s checks."""
        self._require_attr(name)
        if name in _MOVING_METHODS:
            raise ValueError(
                f"call({name!r}) would move the envs behind the vector env's back; "
                "use the vector env's own step/reset/close"
            )
        if name in _BYPASSING_METHODS:
            raise ValueError(
                f"call({name!r}) would bypass the checks of get_attr/set_attr; use those"
            )
        results = []
        for env in self.envs:
            value = getattr(env, name)
            results.append(value(*args, **kwargs) if callable(value) else value)
        return tuple(results)

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """``SyncVectorEnv.get_attr``: :meth:`call` with no arguments (a method is called;
        the same names are refused)."""
        return self.call(name)

    def set_attr(self, name: str, values: list[Any] | tuple[Any, ...] | Any) -> None:
        """``SyncVectorEnv.set_attr``: set attribute ``name`` of every core, to ``values[i]``
        for a list or tuple of ``num_envs`` values, else to ``values`` itself.

        Only the attributes whose change the cores honour can be set (:data:`_SETTABLE_ATTRS`:
        ``np_random``, a ``numpy.random.Generator``; ``render_mode``, None or
        ``"rgb_array"``/``"human"``; ``spec``). Everything else raises a one-line
        ``ValueError``: ``config`` and what is built from it (the solver, restrictions, world,
        codec, spaces) are fixed at construction and cached in the cores' compiled state, so
        a change would leave the dynamics on the old values; methods and read-only properties
        are not data. A private name also raises ``ValueError``, an attribute the cores do not
        have ``AttributeError``, a bad value or a list of the wrong length ``ValueError``;
        nothing is set then.
        """
        self._require_attr(name)
        if name not in _SETTABLE_ATTRS:
            raise ValueError(self._unsettable(name))
        if not isinstance(values, (list, tuple)):
            values = [values] * self.num_envs
        if len(values) != self.num_envs:
            raise ValueError(
                f"set_attr({name!r}) needs {self.num_envs} values (one per env), got {len(values)}"
            )
        for value in values:
            self._check_attr_value(name, value)
        for env, value in zip(self.envs, values, strict=True):
            if name == "render_mode" and value != env.render_mode:
                env.close()  # (drops its renderer, built for the old mode)
            setattr(env, name, value)

    def render(self) -> tuple[NDArray[np.uint8], ...] | None:
        """``rgb_array``: one frame per env; without a render mode a warning and None."""
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; pass render_mode='rgb_array' to make_vec"
            )
            return None
        return tuple(env.render() for env in self.envs)  # type: ignore[misc]

    def close_extras(self, **kwargs: Any) -> None:
        for env in self.envs:
            env.close()

    def __repr__(self) -> str:
        name = self.spec.id if self.spec is not None else f"level={self.config.level}"
        return f"LeaderFollowVectorEnv({name}, num_envs={self.num_envs})"

    # ------------------------------------------------------------------------------------------
    # internals
    # ------------------------------------------------------------------------------------------
    def _reset_env(self, i: int, seed: int | None) -> tuple[ObsArray, dict[str, Any]]:
        self._elapsed[i] = 0
        return self.envs[i].reset(seed=seed)

    def _batch_infos(self, infos: Sequence[dict[str, Any] | None]) -> dict[str, Any]:
        """The vector info of the envs' info dicts (None: the env gave none), key by key: the
        dict ``VectorEnv._add_info`` builds when called env by env, in one pass per key.

        Its rules: a key's array takes the type of the first env's value (``np.zeros(N,
        dtype=type(v))`` for Python ints/floats/bools and numpy numbers, ``(N, *shape)`` of
        the dtype for arrays, an object array otherwise and for ``final_obs``), nested dicts
        recurse, and ``_key`` masks the envs that have the key; keys in order of appearance.
        """
        columns = _columns(infos)
        if columns is None:
            return self._batch_general(infos)
        return self._batch_columns(infos, *columns)  # type: ignore[arg-type]

    def _batch_general(self, infos: Sequence[dict[str, Any] | None]) -> dict[str, Any]:
        """:meth:`_batch_infos` for any mix of keys (some envs without info or keys)."""
        n = self.num_envs
        order: dict[str, None] = {}
        for d in infos:
            if d is not None:
                order.update(dict.fromkeys(d))
        out: dict[str, Any] = {}
        for key in order:
            present = [d is not None and key in d for d in infos]
            values = [d[key] if p else None for d, p in zip(infos, present, strict=True)]  # type: ignore[index]
            first = values[present.index(True)]
            if key != "final_obs" and isinstance(first, dict):
                array: Any = self._batch_infos(values)
            else:
                tv = type(first)
                if key == "final_obs":
                    array = np.full(n, None, dtype=object)
                elif tv in (int, float, bool) or issubclass(tv, np.number):
                    array = np.zeros(n, dtype=tv)
                elif isinstance(first, np.ndarray):
                    array = np.zeros((n, *first.shape), dtype=first.dtype)
                else:
                    array = np.full(n, None, dtype=object)
                if array.dtype != object and all(present):
                    array[:] = values
                else:
                    for i, (v, p) in enumerate(zip(values, present, strict=True)):
                        if p:
                            array[i] = v
            out[key] = array
            out[f"_{key}"] = np.array(present, dtype=np.bool_)
        return out

    def _batch_columns(
        self,
        infos: Sequence[dict[str, Any]],
        keys: tuple[str, ...],
        columns: list[tuple[Any, ...]],
    ) -> dict[str, Any]:
        """:meth:`_batch_infos` when every env has the same keys (the usual case): one array
        per key straight from its column of values (``columns[j]``: key ``keys[j]`` over the
        envs), all masks True."""
        n = self.num_envs
        out: dict[str, Any] = {}
        masks = iter(np.ones((len(keys), n), dtype=np.bool_))  # one row (own mask) per key
        for key, values in zip(keys, columns, strict=True):
            first = values[0]
            tv = type(first)
            if key == "final_obs":
                array: Any = np.fromiter(values, dtype=object, count=n)
            elif isinstance(first, dict):
                array = self._batch_infos(values)
            elif tv is float or tv is bool or tv is int or issubclass(tv, np.number):
                array = np.array(values, dtype=tv)
            elif isinstance(first, np.ndarray):
                array = np.array(values, dtype=first.dtype)
                if array.shape != (n, *first.shape):  # ragged: leave it to the general path
                    return self._batch_general(infos)
            else:
                array = np.fromiter(values, dtype=object, count=n)
            out[key] = array
            out[f"_{key}"] = next(masks)
        return out

    def _require_attr(self, name: str) -> None:
        if not isinstance(name, str):
            raise ValueError(f"the attribute name must be a str, got {name!r}")
        if name.startswith("_"):
            raise ValueError(
                f"{name!r} is private: call, get_attr and set_attr take public names only"
            )
        if not hasattr(self.envs[0], name):
            raise AttributeError(
                f"the envs ({type(self.envs[0]).__name__}) have no attribute {name!r}"
            )

    def _unsettable(self, name: str) -> str:
        """The one-line reason :meth:`set_attr` refuses the existing public attribute ``name``."""
        static = inspect.getattr_static(self.envs[0], name)
        if isinstance(static, property):
            why = "a read-only property of the cores"
        elif callable(static):
            why = "a method of the cores, not data"
        else:
            why = (
                "the cores read it when built (their config and what is built from it are "
                "cached in their compiled state), so a change would not be honoured; build a "
                "new vector env instead"
            )
        return f"set_attr({name!r}) refused: {why} (settable: {sorted(_SETTABLE_ATTRS)})"

    @staticmethod
    def _check_attr_value(name: str, value: Any) -> None:
        """A one-line ``ValueError`` for a value :meth:`set_attr` would make a core fail on."""
        modes = LeaderFollowEnv.metadata["render_modes"]
        if name == "render_mode" and value is not None and value not in modes:
            raise ValueError(f"render_mode must be None or one of {modes}, got {value!r}")
        if name == "np_random" and not isinstance(value, np.random.Generator):
            raise ValueError(
                f"np_random must be a numpy.random.Generator, got {type(value).__name__}"
            )
        if name == "spec" and value is not None and not isinstance(value, EnvSpec):
            raise ValueError(f"spec must be None or an EnvSpec, got {type(value).__name__}")

    def _require_reset(self) -> None:
        if not self._was_reset:
            raise gym.error.ResetNeeded("call reset() before step() or check_waypoints()")

    def _seeds(self, seed: Any) -> list[int | None]:
        n = self.num_envs
        if seed is None:
            return [None] * n
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            if seed < 0:
                raise ValueError(f"seed must be >= 0, got {seed}")
            return [int(seed) + i for i in range(n)]
        if isinstance(seed, (list, tuple)):
            if len(seed) != n:
                raise ValueError(f"seed list must have num_envs={n} entries, got {len(seed)}")
            for s in seed:
                if s is not None and (
                    isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0
                ):
                    raise ValueError(f"seed list entries must be ints >= 0 or None, got {s!r}")
            return [None if s is None else int(s) for s in seed]
        raise ValueError(f"seed must be None, an int or a list of {n} ints, got {seed!r}")

    def _reset_mask(self, options: dict[str, Any] | None) -> NDArray[np.bool_] | None:
        if not options:
            return None
        unknown = sorted(set(options) - {"reset_mask"})
        if unknown:
            raise ValueError(f"reset options may hold only 'reset_mask', got keys {unknown}")
        mask = options["reset_mask"]
        if not (
            isinstance(mask, np.ndarray)
            and mask.dtype == np.bool_
            and mask.shape == (self.num_envs,)
        ):
            raise ValueError(
                f"options['reset_mask'] must be a bool array of shape ({self.num_envs},), "
                f"got {mask!r}"
            )
        if not mask.any():
            raise ValueError("options['reset_mask'] must select at least one env")
        if not self._was_reset and not mask.all():
            raise ValueError("the first reset must reset every env (no partial reset_mask)")
        return mask

    @staticmethod
    def _as_numeric(value: Any, name: str) -> NDArray[Any]:
        """``value`` as a real-valued numeric array, or a one-line ``ValueError``."""
        if value is None or isinstance(value, (str, bytes, bytearray, dict, set, frozenset)):
            raise ValueError(
                f"{name} must be a real-valued numeric array, got {type(value).__name__}"
            )
        if isinstance(value, (list, tuple)) and _holds_bool(value):
            raise ValueError(
                f"{name} must be a real-valued numeric array, got a bool in {type(value).__name__}"
            )
        try:
            arr = value if isinstance(value, np.ndarray) else np.asarray(value)
        except Exception as exc:  # ragged sequences, ...
            why = " ".join(str(exc).split())[:160]
            raise ValueError(f"{name} must be a real-valued numeric array ({why})") from exc
        if arr.dtype.kind not in "fiu":
            what = _REFUSED_KINDS.get(arr.dtype.kind, f"dtype {arr.dtype}")
            raise ValueError(f"{name} must be a real-valued numeric array, got {what}")
        return arr

    def _check_actions(self, actions: Any) -> list[list[float]]:
        """The actions checked as a whole (shape, finite) and clipped to [-1, 1] as the single
        env clips them, as rows of Python floats (one compiled pass, ``clip_rows``). A real
        dtype other than native float32/float64 (float16, long double, byte-swapped, integers)
        is first converted to float64 as the single env converts it."""
        a = self._as_numeric(actions, "actions")
        if a.shape != self._action_shape:
            raise ValueError(f"actions must have shape {self._action_shape}, got {a.shape}")
        if a.dtype not in _KERNEL_DTYPES:
            a = a.astype(np.float64)
        out = np.empty(a.shape)
        if clip_rows(a, out) >= 0:
            bad = np.flatnonzero(~np.isfinite(a).all(axis=1))[:10].tolist()
            raise ValueError(f"actions must be finite; rows {bad} have NaN/inf")
        rows: list[list[float]] = out.tolist()  # type: ignore[assignment]
        return rows
