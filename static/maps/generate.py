"""Regenerate the example maps of this folder: ``python static/maps/generate.py``.

Every map is drawn in world coordinates (north, east in metres, NED) on 0.5 m cells, as the
thesis's virtual maps (§6.1.1): certainty 10 for rock, lower values where a map says "probably".
The figures of chapter 6 give the situations, not coordinates, so the geometry here is ours;
README.md says which section each map stands for. Deterministic: no randomness without a seed.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
CELL = 0.5


class Canvas:
    def __init__(self, north0: float, east0: float, north1: float, east1: float):
        self.origin = (north0, east0)
        self.rows = round((north1 - north0) / CELL)
        self.cols = round((east1 - east0) / CELL)
        self.cells = np.zeros((self.rows, self.cols), np.uint8)
        n = north0 + (np.arange(self.rows) + 0.5) * CELL
        e = east0 + (np.arange(self.cols) + 0.5) * CELL
        self.N, self.E = np.meshgrid(n, e, indexing="ij")     # cell centres

    def paint(self, mask: np.ndarray, certainty: int) -> None:
        self.cells[mask] = np.maximum(self.cells[mask], certainty)

    def disc(self, n: float, e: float, r: float, certainty: int = 10, soft: float = 0.0, soft_certainty: int = 3) -> None:
        d = np.hypot(self.N - n, self.E - e)
        if soft:
            self.paint(d <= r + soft, soft_certainty)
        self.paint(d <= r, certainty)

    def rect(self, n0: float, e0: float, n1: float, e1: float, certainty: int = 10) -> None:
        self.paint((self.N >= n0) & (self.N <= n1) & (self.E >= e0) & (self.E <= e1), certainty)

    def band(self, polyline, inner: float, outer: float, certainty: int = 10, rough: float = 0.0, seed: int = 0) -> None:
        """Rock between ``inner`` and ``outer`` metres from a polyline (a canyon's walls), the inner
        edge roughened by up to ``rough`` m (a fixed-seed wobble, so the walls are not straight)."""
        d = np.full(self.N.shape, np.inf)
        for (n0, e0), (n1, e1) in zip(polyline, polyline[1:]):
            dn, de = n1 - n0, e1 - e0
            t = np.clip(((self.N - n0) * dn + (self.E - e0) * de) / (dn * dn + de * de), 0.0, 1.0)
            d = np.minimum(d, np.hypot(self.N - (n0 + t * dn), self.E - (e0 + t * de)))
        if rough:
            rng = np.random.default_rng(seed)
            phase = rng.uniform(0, 2 * math.pi, 3)
            wobble = sum(np.sin(self.N * k + self.E * (k / 2) + p) for k, p in zip((0.7, 1.3, 2.1), phase)) / 3.0
            d = d - rough * wobble
        self.paint((d >= inner) & (d <= outer), certainty)

    def save(self, name: str) -> None:
        doc = {"origin": list(self.origin), "cell_size": CELL, "cells": self.cells.tolist()}
        (HERE / f"{name}.json").write_text(json.dumps(doc, separators=(",", ":")) + "\n")


def ca_single() -> None:
    c = Canvas(-10.0, -20.0, 40.0, 20.0)
    c.disc(15.0, 0.5, 2.5)
    c.save("ca-single")


def ca_trap() -> None:
    c = Canvas(-10.0, -25.0, 45.0, 25.0)
    c.rect(18.0, -8.0, 19.0, 8.0)           # the bottom of the U, across the way north
    c.rect(8.0, -8.0, 19.0, -7.0)           # its west arm
    c.rect(8.0, 7.0, 19.0, 8.0)             # its east arm
    c.save("ca-trap")


def ca_two_obstacles() -> None:
    c = Canvas(-10.0, -20.0, 40.0, 20.0)
    c.rect(13.0, -10.0, 17.0, -2.5)
    c.rect(13.0, 2.5, 17.0, 10.0)
    c.save("ca-two-obstacles")


def ca_corridor() -> None:
    c = Canvas(-10.0, -20.0, 40.0, 20.0)
    c.rect(4.0, -2.5, 20.0, -2.0)           # west wall of the corridor
    c.rect(4.0, 2.0, 20.0, 2.5)             # east wall
    c.rect(20.0, -2.5, 20.5, -0.25)         # the end wall, with a door at east −0.25..2.0
    c.rect(20.0, 2.0, 20.5, 6.0)            # ... the wall goes on east of the corridor
    c.rect(25.0, -7.0, 26.0, 2.0)           # a wall beyond the door: round it to the west
    c.save("ca-corridor")


def ca_canyon() -> None:
    c = Canvas(-10.0, -15.0, 50.0, 30.0)
    centre = [(-6.0, 0.0), (10.0, 0.0), (16.0, 8.0), (24.0, 8.0), (30.0, 16.0), (46.0, 16.0)]
    c.band(centre, 2.25, 6.0, rough=0.4, seed=6215)
    c.save("ca-canyon")


def ca_islands() -> None:
    c = Canvas(-10.0, -15.0, 40.0, 30.0)
    c.disc(11.0, 1.0, 2.5, soft=0.5)         # the "bottom" island, seen first
    c.disc(18.0, 9.5, 2.5, soft=0.5)         # the second island
    c.save("ca-islands")


MAPS = (ca_single, ca_trap, ca_two_obstacles, ca_corridor, ca_canyon, ca_islands)

if __name__ == "__main__":
    for make in MAPS:
        make()
        print("wrote", make.__name__.replace("_", "-"))
