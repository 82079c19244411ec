"""Render one episode of a TrajExt environment to a PNG frame strip or an animated GIF.

    python examples/render_episode.py --out episode.gif
    python examples/render_episode.py --env TrajExt/LeaderFollowCluttered-v0 --out strip.png

The robot is driven by a tiny built-in designator (aim at the follow distance behind the
leader, keep the first candidate that ``check_waypoints`` accepts, from the observation only);
``--random`` uses uniform random actions instead (mostly rejected: red candidates).
Needs the ``render`` extra (pygame; Pillow comes with matplotlib).
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

import numpy as np

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")


def _designate(env, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Candidate targets around 'follow distance behind the leader', first feasible one wins."""
    base = env.unwrapped
    d = base.codec.decode(obs)
    cfg = base.config
    leader = d["leader_position"]
    anchor = d["anchor"]
    to_leader = leader - anchor
    dist = float(np.hypot(*to_leader))
    goal = leader - cfg.follow_distance * to_leader / max(dist, 1e-9)
    step = goal - anchor
    targets = [anchor + step * f for f in (1.0, 0.7, 0.5, 0.3, 0.15)]
    for ang in (0.5, -0.5, 1.0, -1.0):
        c, s = math.cos(ang), math.sin(ang)
        rot = np.array([[c, -s], [s, c]])
        targets.append(anchor + rot @ step * 0.4)
    targets.append(anchor)
    stop = False if cfg.stop_action else None
    actions = np.stack([base.codec.target_to_action(obs, t, stop=stop) for t in targets])
    ok = np.flatnonzero(base.check_waypoints(actions).ok)
    if ok.size:
        return actions[int(ok[0])]
    return rng.uniform(-0.3, 0.3, base.action_space.shape).astype(np.float32)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="TrajExt/LeaderFollow-v0", help="environment id")
    parser.add_argument("--seed", type=int, default=0, help="reset seed")
    parser.add_argument("--steps", type=int, default=60, help="number of steps to render")
    parser.add_argument("--out", type=Path, required=True, help="output .png (frame strip) or .gif")
    parser.add_argument("--frames", type=int, default=6, help="frames in a PNG strip")
    parser.add_argument("--random", action="store_true", help="uniform random actions")
    args = parser.parse_args()
    suffix = args.out.suffix.lower()
    if suffix not in (".png", ".gif"):
        parser.error("--out must end in .png or .gif")
    if args.steps < 1 or args.frames < 1:
        parser.error("--steps and --frames must be >= 1")

    import gymnasium
    from PIL import Image

    import trajext_gym  # noqa: F401  (registers the ids)

    env = gymnasium.make(args.env, render_mode="rgb_array")
    rng = np.random.default_rng(args.seed)
    obs, _ = env.reset(seed=args.seed)
    frames = [env.render()]
    total = 0.0
    for _ in range(args.steps):
        if args.random:
            action = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        else:
            action = _designate(env, obs, rng)
        obs, reward, term, trunc, info = env.step(action)
        total += float(reward)
        frames.append(env.render())
        if term or trunc:
            break
    env.close()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    images = [Image.fromarray(f) for f in frames]
    if suffix == ".gif":
        images[0].save(args.out, save_all=True, append_images=images[1:], duration=250, loop=0)
    else:
        idx = np.linspace(0, len(images) - 1, min(args.frames, len(images))).round().astype(int)
        pick = [images[i] for i in idx]
        cols = min(3, len(pick))
        rows = math.ceil(len(pick) / cols)
        w, h = pick[0].size
        strip = Image.new("RGB", (cols * w, rows * h), (255, 255, 255))
        for j, im in enumerate(pick):
            strip.paste(im, ((j % cols) * w, (j // cols) * h))
        strip.save(args.out)
    print(f"{len(frames)} frames, return {total:.2f}, end: {info.get('t', 0):.0f} s -> {args.out}")


if __name__ == "__main__":
    main()
