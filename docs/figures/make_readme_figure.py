"""Regenerate docs/figures/arches.svg (the README picture): ``python docs/figures/make_readme_figure.py``.

Draws the shipped example structures with the simulator's own geometry as plain SVG (no plotting
library): grounds dark grey, blocks blue, a dot in the robot's colour on a held block, and the contact
forces of the LP solution as arrows (length proportional to the force).  The rendering issue replaces
this with drystone.render.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drystone.sim import build, lattice, loads_structure

ROOT = Path(__file__).resolve().parents[2]
PANELS = [
    ("arch-links-gap3.json", "stands alone: linkh, hexagon, linkh across gap 3"),
    ("arch-hexagons-gap3-held.json", "3 hexagons across gap 3: robot 0 holds the last"),
    ("cantilever-released.json", "released cantilever: soft-LP failure points"),
]
SCALE = 40.0
ROBOT_COLOURS = ("#f5a623", "#d0021b")


def panel(name: str, title: str, x0: float) -> tuple[list[str], float]:
    spec = loads_structure((ROOT / "examples" / name).read_text())
    s = build(spec).structure
    assert s is not None
    res = s.stability(forces=True)
    cells = np.concatenate([e.cells for e in s.elements])
    verts = lattice.cell_vertices(cells).reshape(-1, 2)
    lo, hi = verts.min(axis=0) - 0.6, verts.max(axis=0) + 0.6
    width = (hi[0] - lo[0]) * SCALE

    def xy(p: np.ndarray) -> tuple[float, float]:
        return x0 + (p[0] - lo[0]) * SCALE, 40 + (hi[1] - p[1]) * SCALE

    out = [f'<text x="{x0 + 4:.1f}" y="22" font-family="sans-serif" font-size="13">{title}</text>']
    for e in s.elements:
        fill = "#2f4f4f" if e.is_ground else "#2b4c9b"
        for tri in lattice.cell_vertices(e.cells):
            pts = " ".join("{:.1f},{:.1f}".format(*xy(v)) for v in tri)
            out.append(f'<polygon points="{pts}" fill="{fill}" stroke="{fill}" stroke-width="0.6"/>')
        for a, b in lattice.side_endpoints(e.sides):
            (x1, y1), (x2, y2) = xy(a), xy(b)
            out.append(f'<line x1="{x1:.1f}" y1="{y1:.1f}" x2="{x2:.1f}" y2="{y2:.1f}" stroke="#ddd" stroke-width="1.2"/>')
    if res.stable:
        cf = res.contact_forces()
        top = max(float(np.abs(cf.force).max()), 1e-9)
        for p, f in zip(cf.point, cf.force):
            if np.hypot(*f) < 1e-6:
                continue
            (x1, y1), (x2, y2) = xy(p - 0.8 * f / top), xy(p)
            out.append(f'<line x1="{x1:.1f}" y1="{y1:.1f}" x2="{x2:.1f}" y2="{y2:.1f}" stroke="#7fd66b" stroke-width="2.5" marker-end="url(#arrow)"/>')
    else:
        for fp in s.failure_points():
            cx, cy = xy(np.array(fp.point))
            out.append(f'<circle cx="{cx:.1f}" cy="{cy:.1f}" r="6" fill="none" stroke="#e00" stroke-width="3"/>')
    for n, b in enumerate(s.holds):
        if b >= 0:
            cx, cy = xy(s.block(b).centroid)
            out.append(f'<circle cx="{cx:.1f}" cy="{cy:.1f}" r="{0.3 * SCALE:.1f}" fill="{ROBOT_COLOURS[n % 2]}"/>')
    return out, width


def main() -> None:
    body: list[str] = []
    x = 10.0
    for name, title in PANELS:
        part, w = panel(name, title, x)
        body += part
        x += max(w, 330.0) + 20
    height = 240
    svg = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{x:.0f}" height="{height}" viewBox="0 0 {x:.0f} {height}">',
        (
            '<defs><marker id="arrow" markerWidth="6" markerHeight="6" refX="5" refY="3" orient="auto">'
            '<path d="M0,0 L6,3 L0,6 z" fill="#7fd66b"/></marker></defs>'
        ),
        f'<rect width="{x:.0f}" height="{height}" fill="white"/>',
        *body,
        "</svg>",
    ]
    target = ROOT / "docs" / "figures" / "arches.svg"
    target.write_text("\n".join(svg) + "\n")
    print(f"wrote {target}")


if __name__ == "__main__":
    main()
