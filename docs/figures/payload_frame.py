"""Draw docs/figures/payload_frame.png: where robot.payload_com and robot.payload_gyration sit.

    python docs/figures/payload_frame.py

Left: a flange in side view, its tip frame (z out of the flange, as ROS's tool0), the payload's
centre of mass c = robot.payload_com with its axial (z) and radial (x) offsets, the ellipse of
gyration (radii r_x, r_z = robot.payload_gyration). Right: the paper's planar arm from above,
whose tip frame has x along link 2 and z out of the plane of motion. A schematic: no numbers of
fjr's are computed here.
"""

from pathlib import Path

import matplotlib

matplotlib.use('Agg')

from matplotlib.patches import Ellipse, FancyArrowPatch, Rectangle
import matplotlib.pyplot as plt
import numpy as np

OUT = Path(__file__).resolve().parent / 'payload_frame.png'
BODY = (0.9, 0.1, 0.6)  # the payload markers' colour (fjr_sim.markers)


def arrow(ax, start, end, color, text='', offset=(0.0, 0.0), **style):
    """An arrow from `start` to `end`, labelled `text` at its head moved by `offset`."""
    ax.add_patch(FancyArrowPatch(start, end, arrowstyle='-|>', mutation_scale=12, color=color,
                                 lw=1.6, **style))
    if text:
        ax.text(end[0] + offset[0], end[1] + offset[1], text, color=color, fontsize=10)


def frame(ax, origin, angle, names, size=0.35):
    """Two axes of a frame at `origin`, the first at `angle` [rad]."""
    o = np.asarray(origin)
    for k, (name, color) in enumerate(zip(names, ('tab:red', 'tab:blue'))):
        a = angle + k * np.pi / 2
        tip = o + size * np.array([np.cos(a), np.sin(a)])
        arrow(ax, o, tip, color, name, (0.03, 0.03))


def flange_view(ax):
    """The flange, its tip frame and an offset payload, side view (x across, z up)."""
    ax.add_patch(Rectangle((-0.45, -0.9), 0.9, 0.75, color='0.8'))  # the last link
    ax.add_patch(Rectangle((-0.3, -0.15), 0.6, 0.15, color='0.6'))  # the flange
    ax.text(0.0, -0.55, 'last link', ha='center', fontsize=9)
    com = np.array([0.55, 0.75])
    ax.add_patch(Ellipse(com, 2 * 0.22, 2 * 0.3, color=BODY, alpha=0.25))
    ax.text(com[0] + 0.25, com[1] + 0.22, 'payload: inertia m·diag(r²)\nabout c',
            fontsize=8, color=BODY)
    arrow(ax, com, com + np.array([0.22, 0.0]), BODY, 'r_x', (0.02, -0.08))
    arrow(ax, com, com + np.array([0.0, 0.3]), BODY, 'r_z', (0.03, -0.05))
    ax.plot(*com, 'o', color=BODY, ms=8)
    ax.text(com[0] + 0.05, com[1] - 0.12, 'c', color=BODY, fontsize=12)
    frame(ax, (0.0, 0.0), 0.0, ('x', 'z'))
    ax.text(-0.42, 0.06, 'tip_frame', fontsize=9)
    arrow(ax, (0.0, 0.0), com, 'black', linestyle=':')
    ax.annotate('', (-0.12, com[1]), (-0.12, 0.0), arrowprops={'arrowstyle': '<->'})
    ax.text(-0.16, com[1] / 2, 'axial\noffset c_z', ha='right', va='center', fontsize=9)
    ax.plot([-0.2, com[0]], [com[1], com[1]], color='0.5', lw=0.6, ls='--')
    ax.annotate('', (com[0], 1.3), (0.0, 1.3), arrowprops={'arrowstyle': '<->'})
    ax.text(com[0] / 2, 1.34, 'radial offset c_x', ha='center', fontsize=9)
    ax.plot([0.0, 0.0], [0.0, 1.35], color='0.5', lw=0.6, ls='--')
    ax.plot([com[0], com[0]], [com[1], 1.35], color='0.5', lw=0.6, ls='--')
    ax.set_title('a flange (ROS tool0: z out of the flange), side view', fontsize=10)
    ax.set_xlim(-0.9, 1.5)
    ax.set_ylim(-0.95, 1.5)


def planar_view(ax):
    """The paper's arm from above, its tip frame and an offset payload."""
    q1, q2 = 0.5, 1.1
    elbow = np.array([np.cos(q1), np.sin(q1)])
    tip = elbow + np.array([np.cos(q1 + q2), np.sin(q1 + q2)])
    ax.plot([0.0, elbow[0], tip[0]], [0.0, elbow[1], tip[1]], '-', color='0.55', lw=6,
            solid_capstyle='round')
    ax.plot([0.0, elbow[0]], [0.0, elbow[1]], 'o', color='black', ms=6)
    ax.text(0.05, -0.12, 'joint1', fontsize=8)
    ax.text(elbow[0] + 0.05, elbow[1] - 0.12, 'joint2', fontsize=8)
    frame(ax, tip, q1 + q2, ('x', 'y'), 0.3)
    ax.text(tip[0] + 0.04, tip[1] - 0.12, 'tip (z out of the page)', fontsize=8)
    com = tip + 0.5 * np.array([np.cos(q1 + q2), np.sin(q1 + q2)]) + 0.45 * np.array(
        [-np.sin(q1 + q2), np.cos(q1 + q2)])
    ax.add_patch(Ellipse(com, 0.3, 0.3, color=BODY, alpha=0.25))
    ax.plot(*com, 'o', color=BODY, ms=8)
    ax.text(com[0] - 0.1, com[1] + 0.2, 'c = (c_x, c_y, 0)', color=BODY, fontsize=9)
    arrow(ax, tip, com, 'black', linestyle=':')
    ax.set_title("the paper's planar arm, from above: x along link 2", fontsize=10)
    ax.set_xlim(-0.6, 1.6)
    ax.set_ylim(-0.3, 2.6)


def main():
    """Draw both views into OUT."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(10.0, 4.6))
    flange_view(left)
    planar_view(right)
    for ax in (left, right):
        ax.set_aspect('equal')
        ax.axis('off')
    fig.suptitle('robot.payload_com c [m] and robot.payload_gyration r [m], in robot.tip_frame',
                 fontsize=11)
    fig.tight_layout()
    fig.savefig(OUT, dpi=90)


if __name__ == '__main__':
    main()
