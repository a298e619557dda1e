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


def render(fig) -> None:
    """Draw ``fig`` (a figure that cannot be drawn is no figure) and check it has a real size."""
    from matplotlib.figure import Figure

    assert isinstance(fig, Figure)
    fig.canvas.draw()
    assert fig.canvas.get_width_height()[0] > 100


def point_offsets(ax) -> list:
    """The (n, 2) offsets of every non-empty scatter collection of ``ax``, in drawing order."""
    return [c.get_offsets() for c in ax.collections if hasattr(c, "get_offsets") and len(c.get_offsets())]


def area_kwargs(draw, train_pixels) -> dict:
    """The trained area, the new area and the demonstrations of an experiment, as the pixel-plane
    figures take them."""
    return dict(
        trained_vertices=draw.trained_area.vertices,
        new_area_vertices=draw.new_area.vertices,
        train_pixels=train_pixels,
    )
