"""Rendering of the leader-following environments with pygame (imported lazily).

Frames have a fixed shape (``FRAME_SIZE`` × ``FRAME_SIZE`` × 3, uint8) whatever the arena size.
Drawn: arena and obstacles, lidar rays, the leader with its recent path and the follow-distance
ring (and where it was last seen, when it is out of sight), the robot with its heading, the
driven (committed) trajectory, the current segment up to its stop point, the designated waypoint
(green when accepted, red when rejected) and the rejected candidate segment (red), plus a status
line. Everything is read from the env's public state: :attr:`LeaderFollowEnv.last_step
<trajext_gym.envs.leader_follow.LeaderFollowEnv.last_step>`, ``world``, ``extender``,
``robot_position`` and ``heading``.

``rgb_array`` needs no display; ``human`` opens a window (``SDL_VIDEODRIVER=dummy`` runs it
offscreen). Missing pygame raises ``gymnasium.error.DependencyNotInstalled`` naming the extra.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import gymnasium as gym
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
        """Draw the env's current state; the frame (``rgb_array``) or None (``human``)."""
        self.surface.fill(_BG)
        self._arena(env)
        try:
            _ = env.extender  # (raises ResetNeeded before the first reset)
        except gym.error.ResetNeeded:  # never reset: the empty arena
            return self._finish()
        self._lidar(env)
        self._leader(env)
        self._trajectory(env)
        self._designation(env)
        self._robot(env)
        self._status(env)
        return self._finish()

    def _radius(self, metres: float, least: int) -> int:
        return max(least, round(self.scale * metres))

    def _arena(self, env: LeaderFollowEnv) -> None:
        """The arena, its wall and the obstacles."""
        pg, surf, world = self.pygame, self.surface, env.world
        w, h = world.arena
        corner = self.px(np.array([0.0, h]))
        size = (round(self.scale * w), round(self.scale * h))
        pg.draw.rect(surf, _ARENA, pg.Rect(*corner, *size))
        pg.draw.rect(surf, _WALL, pg.Rect(*corner, *size), 2)
        for ob in world.obstacles:
            if ob.kind == "box":
                pg.draw.polygon(surf, _OBST, self.pxs(ob.vertices))
            elif ob.kind == "wall":
                a, b = ob.vertices
                pg.draw.line(surf, _OBST, self.px(a), self.px(b), self._radius(ob.size[1], 1))
                for e in (a, b):
                    pg.draw.circle(surf, _OBST, self.px(e), self._radius(ob.radius, 1))
            else:
                centre = self.px(np.asarray(ob.center))
                pg.draw.circle(surf, _OBST, centre, self._radius(ob.radius, 1))

    def _lidar(self, env: LeaderFollowEnv) -> None:
        """The lidar rays of the last step, from the robot."""
        lidar, robot = env.last_step.lidar, env.robot_position
        angles = env.heading + 2.0 * math.pi * np.arange(lidar.shape[0]) / lidar.shape[0]
        ends = robot[None, :] + lidar[:, None] * np.stack((np.cos(angles), np.sin(angles)), 1)
        for e in ends:
            self.pygame.draw.line(self.surface, _LIDAR, self.px(robot), self.px(e), 1)

    def _leader(self, env: LeaderFollowEnv) -> None:
        """The leader's recent path, its follow ring, its disc, and where it was last seen."""
        pg, surf, cfg = self.pygame, self.surface, self.config
        leader, last = env.world.leader, env.last_step
        radius = self._radius(cfg.world_config.leader_radius, 2)
        if leader.history.shape[0] >= 2:
            pg.draw.lines(surf, _LEADER_PATH, False, self.pxs(leader.history), 2)
        lp = self.px(leader.position)
        pg.draw.circle(surf, _RING, lp, self._radius(cfg.follow_distance, 1), 1)
        pg.draw.circle(surf, _LEADER, lp, radius)
        if not last.leader_visible:
            pg.draw.circle(surf, _LEADER, self.px(last.leader_seen_position), radius, 1)

    def _trajectory(self, env: LeaderFollowEnv) -> None:
        """The driven trajectory so far, the current segment ahead and its stop point."""
        pg, surf, ext = self.pygame, self.surface, env.extender
        t = ext.t
        pts: list[NDArray[np.float64]] = []
        for piece, a, b in ext.trajectory.pieces:
            b = min(b, t)
            if b > a:
                k = max(2, math.ceil((b - a) / 0.25) + 1)
                pts.append(piece.position(np.linspace(a, b, k)))
        if pts and sum(p.shape[0] for p in pts) >= 2:
            pg.draw.lines(surf, _DRIVEN, False, self.pxs(np.concatenate(pts)), 2)
        seg = ext.current_segment
        if seg is not None and seg.t_end > t + 1e-9 and seg.degree > 0:
            ahead = seg.position(np.linspace(t, seg.t_end, 24))
            pg.draw.lines(surf, _SEGMENT, False, self.pxs(ahead), 2)
        pg.draw.circle(surf, _SEGMENT, self.px(env.anchor), 3, 1)

    def _designation(self, env: LeaderFollowEnv) -> None:
        """The rejected candidate (red) and the designated waypoint (green: accepted)."""
        pg, surf, last = self.pygame, self.surface, env.last_step
        rej = last.rejected_segment
        if rej is not None and rej.degree > 0:
            cand = rej.position(np.linspace(rej.t0, rej.t_end, 24))
            pg.draw.lines(surf, _REJECT, False, self.pxs(cand), 2)
        if last.accepted or last.rejected:  # (not after a reset, a NONE or while coasting)
            colour = _WAYPOINT_OK if last.accepted else _REJECT
            x, y = self.px(last.waypoint)
            pg.draw.line(surf, colour, (x - 5, y - 5), (x + 5, y + 5), 2)
            pg.draw.line(surf, colour, (x - 5, y + 5), (x + 5, y - 5), 2)

    def _robot(self, env: LeaderFollowEnv) -> None:
        """The robot's disc and a tick along its heading."""
        pg, surf = self.pygame, self.surface
        r = self.config.world_config.robot_radius
        robot, heading = env.robot_position, env.heading
        tip = robot + 1.6 * r * np.array([math.cos(heading), math.sin(heading)])
        pg.draw.circle(surf, _ROBOT, self.px(robot), self._radius(r, 2))
        pg.draw.line(surf, (255, 255, 255), self.px(robot), self.px(tip), 2)

    def _status(self, env: LeaderFollowEnv) -> None:
        """The status line: time, state, distance to the leader, sight, what went wrong."""
        ext, last = env.extender, env.last_step
        d = float(np.hypot(*(env.world.leader.position - env.robot_position)))
        status = f"t={ext.t:6.1f}s  {ext.state.name:<7}  d={d:4.2f}m  " + (
            "seen" if last.leader_visible else "NOT SEEN"
        )
        if last.failed_checks:
            status += "  rejected: " + ",".join(last.failed_checks)
        if last.collision_with:
            status += "  COLLISION: " + last.collision_with
        self._text(status)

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
