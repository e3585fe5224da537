"""Table 3's chart: the columns side by side, and where each one's time goes."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from rapidbaxter.timeline import OTHER, PARTS


def columns(result: dict[str, Any]) -> list[str]:
    """The columns a result holds, in table order."""
    return [
        c for c in ("framework", "framework_calibrated", "framework_ros", "naive") if c in result
    ]


def chart(result: dict[str, Any], path: Path) -> Path:
    """A bar chart of the columns (reliability, s per grasp, sorted, contacts, disturbed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [
        ("reliability", "grasp reliability", 1.0),
        ("sim_s_per_grasp", "robot-time s per grasp", None),
        ("pieces_sorted", "pieces sorted", None),
        ("disallowed_contacts", "disallowed contacts", None),
        ("disturbed_pieces", "disturbed pieces", None),
    ]
    fig = plt.figure(figsize=(15, 6.4))
    grid = fig.add_gridspec(2, len(panels), height_ratios=[1.0, 0.9])
    axes = [fig.add_subplot(grid[0, i]) for i in range(len(panels))]
    names = columns(result)
    colours = {"framework": "#2a7ab9", "framework_calibrated": "#7a5fb9",
               "framework_ros": "#5fa35f", "naive": "#c0504d"}  # fmt: skip
    for ax, (key, title, top) in zip(axes, panels, strict=True):
        values = [result[c][key] for c in names]
        labels = [c.replace("framework_ros", "via ROS").replace("framework_", "") for c in names]
        bars = ax.bar(labels, values, color=[colours[c] for c in names])
        ax.bar_label(bars, labels=[f"{v:g}" for v in values])
        ax.tick_params(axis="x", labelsize=8)
        ax.set_title(title)
        if key == "pieces_sorted":
            ax.axhline(result["framework"]["pieces_total"], color="grey", ls="--", lw=1)
        if top is not None:
            ax.set_ylim(0, top * 1.1)
    _breakdown_panel(fig.add_subplot(grid[1, :]), result, names)
    fig.suptitle(
        f"table 3 in simulation: {result['framework']['grasps']} framework grasps, "
        f"{result['naive']['grasps']} naive ({result['scenario']}, {result['realism']})"
    )
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _breakdown_panel(ax: Any, result: dict[str, Any], names: list[str]) -> None:
    """Each column's robot seconds per grasp as a stacked bar of its parts, with the
    motion-only bound marked."""
    import matplotlib.pyplot as plt

    parts = [p for p in (*PARTS, OTHER) if any(result[c]["breakdown"].get(p) for c in names)]
    colours = plt.get_cmap("tab20")(np.linspace(0.0, 1.0, max(len(parts), 2)))
    labels = [c.replace("framework_ros", "via ROS").replace("framework_", "") for c in names]
    left = np.zeros(len(names))
    for part, colour in zip(parts, colours, strict=False):
        widths = np.array([result[c]["breakdown"].get(part, 0.0) for c in names])
        ax.barh(labels, widths, left=left, color=colour, label=part, edgecolor="white", lw=0.5)
        for i, w in enumerate(widths):
            if w >= 0.6:
                ax.text(left[i] + w / 2, i, f"{w:.1f}", ha="center", va="center", fontsize=7)
        left += widths
    for i, c in enumerate(names):
        bound = result[c]["motion_bound_s_per_grasp"]
        ax.plot([bound, bound], [i - 0.4, i + 0.4], color="black", lw=1.5)
        ax.text(left[i] + 0.1, i, f"{left[i]:.1f} s (motion alone {bound:.1f} s)", va="center",
                fontsize=8)  # fmt: skip
    ax.invert_yaxis()
    ax.set_xlim(0, max(left) * 1.3 if len(left) else 1.0)
    ax.set_xlabel("robot seconds per grasp, by part (black line: the trajectories alone)")
    ax.legend(ncol=9, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.28))
