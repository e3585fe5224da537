"""One picture of a workcell for people: the scene camera beside both hand-camera views
and the head screen (``rapidbaxter scene``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import imageio.v3 as iio
import numpy as np

from rapidbaxter.scenario import load_scenario
from rapidbaxter.sim.contacts import disturbed_pieces
from rapidbaxter.sim.physics import Simulation

SETTLE_SECONDS = 1.0


def _label(image: np.ndarray, text: str) -> np.ndarray:
    out = image.copy()
    cv2.rectangle(out, (0, 0), (out.shape[1], 26), (0, 0, 0), -1)
    cv2.putText(out, text, (8, 19), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1, cv2.LINE_AA)
    return out


def status_card(title: str, lines: list[str]) -> np.ndarray:
    """A 1024 × 600 screen image with a title and a few lines (until faces exist)."""
    img = np.full((600, 1024, 3), (30, 30, 40), np.uint8)
    cv2.putText(
        img, title, (60, 140), cv2.FONT_HERSHEY_SIMPLEX, 2.4, (255, 255, 255), 5, cv2.LINE_AA
    )
    for i, line in enumerate(lines):
        cv2.putText(
            img,
            line,
            (60, 250 + 70 * i),
            cv2.FONT_HERSHEY_SIMPLEX,
            1.5,
            (200, 220, 255),
            3,
            cv2.LINE_AA,
        )
    return img


def compose(
    scene: np.ndarray, left: np.ndarray, right: np.ndarray, screen: np.ndarray
) -> np.ndarray:
    """Scene on the left (its native size), the three small views stacked on the right."""
    h = scene.shape[0]
    col_w = 320
    views = []
    for img, name in (
        (left, "left hand camera"),
        (right, "right hand camera"),
        (screen, "head screen"),
    ):
        scale = col_w / img.shape[1]
        small = cv2.resize(img, (col_w, int(img.shape[0] * scale)), interpolation=cv2.INTER_AREA)
        views.append(_label(small, name))
    column = np.vstack(views)
    if column.shape[0] < h:
        column = np.vstack([column, np.zeros((h - column.shape[0], col_w, 3), np.uint8)])
    return np.hstack([_label(scene, "scene"), column[:h]])


def render_scene_png(
    scenario: str | Path, out: Path, *, seed: int | None = None, realism: str | None = None
) -> dict[str, Any]:
    sc = load_scenario(scenario, seed=seed)
    sim = Simulation(sc, seed=seed or 0, realism=realism)
    try:
        sim.set_screen(
            status_card("rapidbaxter", [f"scenario: {sc.name}", f"{len(sc.pieces)} pieces"])
        )
        sim.step(int(SETTLE_SECONDS / sim.timestep))
        left = sim.render("left_hand_camera", 640, 400).image
        right = sim.render("right_hand_camera", 640, 400).image
        scene = sim.render_view(sim.layout.scene_camera, 800, 600)
        picture = compose(scene, left, right, sim.screen_image)
        out.parent.mkdir(parents=True, exist_ok=True)
        iio.imwrite(out, picture)
        return {
            "scenario": sc.name,
            "realism": sim.realism.name,
            "pieces": [
                {"color": p.color, "x": round(p.x, 3), "y": round(p.y, 3), "marker": p.marker}
                for p in sc.pieces
            ],
            "unallowed_contacts": len(sim.audit.disallowed()),
            "disturbed_pieces": len(disturbed_pieces(sim.audit.disturbances)),
        }
    finally:
        sim.close()
