"""An RLlib checkpoint's policy as a designator: :class:`RLlibDesignator`.

An RLlib checkpoint is pickled code: load checkpoints only from a trusted source.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from agents.base import BaseDesignator

if TYPE_CHECKING:
    from agents.rllib.checkpoints import RLlibRun

__all__ = ["RLlibDesignator"]


class RLlibDesignator(BaseDesignator):
    """An RLlib checkpoint's RLModule as a designator (``agents.base.Designator`` protocol).

    The action is the mode of the module's inference action distribution, unsquashed and clipped
    into the env's box (``unsquash_action``, what RLlib's env runners feed the env), composed
    with the residual base designator when the run was trained through
    ``ResidualActionWrapper``. Deterministic: same observation → same action.
    """

    def __init__(self, run: RLlibRun, env: Any) -> None:
        super().__init__(env.action_space)
        import torch
        from ray.rllib.core import (
            COMPONENT_LEARNER,
            COMPONENT_LEARNER_GROUP,
            COMPONENT_RL_MODULE,
            DEFAULT_MODULE_ID,
        )
        from ray.rllib.core.rl_module.rl_module import RLModule

        from agents.base import make_designator

        path = (
            run.directory
            / COMPONENT_LEARNER_GROUP
            / COMPONENT_LEARNER
            / COMPONENT_RL_MODULE
            / DEFAULT_MODULE_ID
        )
        try:
            self.module = RLModule.from_checkpoint(str(path.resolve()))
        except Exception as exc:
            raise ValueError(f"{run.directory}: cannot load the RLModule ({exc})") from None
        self.module.eval()
        self._torch = torch
        self._dist_cls = self.module.get_inference_action_dist_cls()
        self.name = run.name
        residual = run.manifest["wrappers"].get("residual")
        self.residual_base = make_designator(residual["base"], env) if residual else None
        self.residual_scale = float(residual["scale"]) if residual else 0.0

    def reset(self, seed: int | None = None) -> None:
        """Reseed the residual base designator (the RLModule itself is deterministic)."""
        if self.residual_base is not None:
            self.residual_base.reset(seed=seed)

    def act(self, obs: Any, env: Any = None) -> np.ndarray:
        """The action for ``obs`` (see the class docstring)."""
        from ray.rllib.core.columns import Columns
        from ray.rllib.utils.spaces.space_utils import unsquash_action

        from agents.learned import combine_residual

        torch = self._torch
        x = torch.as_tensor(np.asarray(obs, dtype=np.float32)[None, :])
        with torch.no_grad():
            out = self.module.forward_inference({Columns.OBS: x})
            dist = self._dist_cls.from_logits(out[Columns.ACTION_DIST_INPUTS])
            raw = dist.to_deterministic().sample()[0].numpy()
        box = self.action_space
        a = np.asarray(unsquash_action(raw, box), dtype=np.float32)  # as the env runners do
        if self.residual_base is not None:
            return combine_residual(self.residual_base(obs), a, self.residual_scale, box)
        return a
