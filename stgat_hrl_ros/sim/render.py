"""Top-down frames with the static road drawn once (highway-env's viewer redraws every lane
every frame, ~50-90 ms here). Uses highway-env's WorldSurface / RoadGraphics / VehicleGraphics."""
from __future__ import annotations

import numpy as np
import pygame
from highway_env.road.graphics import RoadGraphics, WorldSurface


class CachedViewer:
    def __init__(self, env, extent: float = 150.0) -> None:
        cfg = env.config
        self.env = env
        self.size = (int(cfg["screen_width"]), int(cfg["screen_height"]))
        self.scaling = float(cfg["scaling"])
        self.centering = list(cfg["centering_position"])
        c = np.array([env.smap.center[0], -env.smap.center[1]])
        px = int(2 * extent * self.scaling)
        self.bg = WorldSurface((px, px), 0, pygame.Surface((px, px)))
        self.bg.scaling = self.scaling
        self.bg.origin = c - extent
        RoadGraphics.display(env.road, self.bg)
        self.frame = WorldSurface(self.size, 0, pygame.Surface(self.size))
        self.frame.scaling = self.scaling
        self.frame.centering_position = self.centering
        self.map_center = c

    def render(self, center_screen: np.ndarray) -> np.ndarray:
        f = self.frame
        f.move_display_window_to(center_screen)
        f.fill(WorldSurface.GREY)
        off = np.round((self.bg.origin - f.origin) * self.scaling).astype(int)
        f.blit(self.bg, (int(off[0]), int(off[1])))
        RoadGraphics.display_traffic(self.env.road, f, offscreen=True)
        w, h = self.size
        return np.frombuffer(pygame.image.tobytes(f, "RGB"), dtype=np.uint8).reshape(h, w, 3).copy()
