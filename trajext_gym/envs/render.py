"""Rendering of the leader-following environments with pygame (imported lazily).

Frames have a fixed shape (``FRAME_SIZE`` × ``FRAME_SIZE`` × 3, uint8) whatever the arena size.
Drawn: arena and obstacles, lidar rays, the leader with its recent path and the follow-distance
ring, the robot with its heading, the driven (committed) trajectory, the current segment up to
its stop point, the designated waypoint (green when accepted, red when rejected) and the rejected
candidate segment (red), plus a status line.

``rgb_array`` needs no display; ``human`` opens a window (``SDL_VIDEODRIVER=dummy`` runs it
offscreen). Missing pygame raises ``gymnasium.error.DependencyNotInstalled`` naming the extra.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from trajext_gym.envs.config import LeaderFollowConfig

if TYPE_CHECKING:
    from trajext_gym.envs.leader_follow import LeaderFollowEnv

__all__ = ["FRAME_SIZE", "Renderer"]

FRAME_SIZE = 640
"""Side of a rendered frame [px]."""

_MARGIN = 16  # px around the arena
_STATUS_H = 22  # px for the status line at the top

_BG = (250, 250, 247)
_ARENA = (236, 236, 230)
_WALL = (90, 90, 90)
_OBST = (120, 120, 130)
_LIDAR = (255, 190, 190)
_LEADER = (235, 140, 30)
_LEADER_PATH = (245, 190, 120)
_RING = (200, 200, 200)
_ROBOT = (40, 90, 200)
_DRIVEN = (60, 60, 60)
_SEGMENT = (30, 160, 80)
_WAYPOINT_OK = (30, 160, 80)
_REJECT = (220, 40, 40)
_TEXT = (20, 20, 20)


def _import_pygame() -> Any:
    try:
        import pygame
    except ImportError as exc:  # pragma: no cover - depends on the installation
        from gymnasium.error import DependencyNotInstalled

        raise DependencyNotInstalled(
            'rendering needs pygame: pip install "trajext-gym[render]"'
        ) from exc
    return pygame


class Renderer:
    """Draws an env's state; one instance per env (created on the first ``render()``)."""

    def __init__(self, config: LeaderFollowConfig, mode: str, fps: int) -> None:
        self.pygame = _import_pygame()
        self.config = config
        self.mode = mode
        self.fps = fps
        w, h = config.world_config.arena_width, config.world_config.arena_height
        avail_w = FRAME_SIZE - 2 * _MARGIN
        avail_h = FRAME_SIZE - 2 * _MARGIN - _STATUS_H
        self.scale = min(avail_w / w, avail_h / h)  # px per metre
        self.ox = (FRAME_SIZE - self.scale * w) / 2.0
        self.oy = _STATUS_H + (FRAME_SIZE - _STATUS_H - self.scale * h) / 2.0
        self.height_m = h
        self.window: Any = None
        self.clock: Any = None
        self.font: Any = None
        self.surface = self.pygame.Surface((FRAME_SIZE, FRAME_SIZE))

    # -- coordinates ---------------------------------------------------------------------------
    def px(self, p: NDArray[np.float64]) -> tuple[int, int]:
        """World point [m] → pixel (y up in the world, down on screen)."""
        return (
            round(self.ox + self.scale * float(p[0])),
            round(self.oy + self.scale * (self.height_m - float(p[1]))),
        )

    def pxs(self, pts: NDArray[np.float64]) -> list[tuple[int, int]]:
        return [self.px(p) for p in pts]

    # -- drawing -------------------------------------------------------------------------------
    def draw(self, env: LeaderFollowEnv) -> NDArray[np.uint8] | None:
        pg = self.pygame
        surf = self.surface
        surf.fill(_BG)
        world = env.world
        cfg = self.config
        wcfg = cfg.world_config
        w, h = world.arena
        s = self.scale
        pg.draw.rect(
            surf, _ARENA, pg.Rect(*self.px(np.array([0.0, h])), round(s * w), round(s * h))
        )
        pg.draw.rect(
            surf, _WALL, pg.Rect(*self.px(np.array([0.0, h])), round(s * w), round(s * h)), 2
        )
        ext = env._ext
        if ext is None:
            return self._finish()
        for ob in world.obstacles:
            if ob.kind == "box":
                pg.draw.polygon(surf, _OBST, self.pxs(ob.vertices))
            elif ob.kind == "wall":
                a, b = ob.vertices
                width = max(1, round(s * ob.size[1]))
                pg.draw.line(surf, _OBST, self.px(a), self.px(b), width)
                for e in (a, b):
                    pg.draw.circle(surf, _OBST, self.px(e), max(1, round(s * ob.radius)))
            else:
                pg.draw.circle(
                    surf, _OBST, self.px(np.asarray(ob.center)), max(1, round(s * ob.radius))
                )

        t = ext.t
        robot = env.robot_position
        heading = env.heading
        # lidar rays
        n = env._lidar.shape[0]
        angles = heading + 2.0 * math.pi * np.arange(n) / n
        ends = robot[None, :] + env._lidar[:, None] * np.stack((np.cos(angles), np.sin(angles)), 1)
        rp = self.px(robot)
        for e in ends:
            pg.draw.line(surf, _LIDAR, rp, self.px(e), 1)

        # leader: recent path, follow ring, disc
        leader = world.leader
        hist = leader.history
        if hist.shape[0] >= 2:
            pg.draw.lines(surf, _LEADER_PATH, False, self.pxs(hist), 2)
        lp = leader.position
        pg.draw.circle(surf, _RING, self.px(lp), max(1, round(s * cfg.follow_distance)), 1)
        pg.draw.circle(surf, _LEADER, self.px(lp), max(2, round(s * wcfg.leader_radius)))
        if not env._visible:
            seen = env._seen_position
            pg.draw.circle(surf, _LEADER, self.px(seen), max(2, round(s * wcfg.leader_radius)), 1)

        # driven trajectory so far
        pts: list[NDArray[np.float64]] = []
        for piece, a, b in ext.trajectory.pieces:
            b = min(b, t)
            if b <= a:
                continue
            k = max(2, math.ceil((b - a) / 0.25) + 1)
            pts.append(piece.position(np.linspace(a, b, k)))
        if pts:
            driven = np.concatenate(pts)
            if driven.shape[0] >= 2:
                pg.draw.lines(surf, _DRIVEN, False, self.pxs(driven), 2)

        # current segment from now to its stop point
        seg = ext.current_segment
        if seg is not None and seg.t_end > t + 1e-9 and seg.degree > 0:
            ahead = seg.position(np.linspace(t, seg.t_end, 24))
            pg.draw.lines(surf, _SEGMENT, False, self.pxs(ahead), 2)
        stop_pt = ext.stop_position
        pg.draw.circle(surf, _SEGMENT, self.px(stop_pt), 3, 1)

        # rejected candidate and the designated waypoint
        rej = env._last_rejected
        if rej is not None and rej.degree > 0:
            cand = rej.position(np.linspace(rej.t0, rej.t_end, 24))
            pg.draw.lines(surf, _REJECT, False, self.pxs(cand), 2)
        wp = env._last_waypoint
        if wp is not None:
            colour = _WAYPOINT_OK if env._last_accepted else _REJECT
            x, y = self.px(wp)
            pg.draw.line(surf, colour, (x - 5, y - 5), (x + 5, y + 5), 2)
            pg.draw.line(surf, colour, (x - 5, y + 5), (x + 5, y - 5), 2)

        # robot disc and heading
        pg.draw.circle(surf, _ROBOT, rp, max(2, round(s * wcfg.robot_radius)))
        tip = robot + 1.6 * wcfg.robot_radius * np.array([math.cos(heading), math.sin(heading)])
        pg.draw.line(surf, (255, 255, 255), rp, self.px(tip), 2)

        d = float(np.hypot(*(lp - robot)))
        status = f"t={t:6.1f}s  {ext.state.name:<7}  d={d:4.2f}m  " + (
            "seen" if env._visible else "NOT SEEN"
        )
        if env._last_failed:
            status += "  rejected: " + ",".join(env._last_failed)
        if env._last_collision:
            status += "  COLLISION: " + env._last_collision
        self._text(status)
        return self._finish()

    def _text(self, text: str) -> None:
        pg = self.pygame
        if self.font is None:
            pg.font.init()
            self.font = pg.font.Font(None, 20)
        img = self.font.render(text, True, _TEXT)
        self.surface.blit(img, (_MARGIN, 4))

    def _finish(self) -> NDArray[np.uint8] | None:
        pg = self.pygame
        if self.mode == "rgb_array":
            return np.ascontiguousarray(
                np.transpose(pg.surfarray.array3d(self.surface), (1, 0, 2)), dtype=np.uint8
            )
        if self.window is None:
            pg.display.init()
            pg.display.set_caption("trajext-gym: LeaderFollow")
            self.window = pg.display.set_mode((FRAME_SIZE, FRAME_SIZE))
            self.clock = pg.time.Clock()
        pg.event.pump()
        self.window.blit(self.surface, (0, 0))
        pg.display.flip()
        self.clock.tick(self.fps)
        return None

    def close(self) -> None:
        if self.window is not None:
            self.pygame.display.quit()
            self.window = None
