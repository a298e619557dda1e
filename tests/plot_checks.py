"""Helpers for the figure tests: find what a figure drew, independently of how it drew it."""

from __future__ import annotations


def new_area_outlines(ax, bounds) -> list:
    """The patches of ``ax`` outlining the rectangle ``bounds`` = (x_min, x_max, y_min, y_max)."""
    x0, x1, y0, y1 = (float(b) for b in bounds)
    corners = {(x0, y0), (x1, y0), (x1, y1), (x0, y1)}
    found = []
    for patch in ax.patches:
        xy = patch.get_path().vertices
        xy = patch.get_patch_transform().transform(xy)  # patch coordinates -> data coordinates
        pts = {(round(float(x), 6), round(float(y), 6)) for x, y in xy}
        if {(round(x, 6), round(y, 6)) for x, y in corners} <= pts and len(pts) <= 5:
            found.append(patch)
    return found
