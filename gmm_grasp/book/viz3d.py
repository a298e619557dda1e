"""Interactive 3-D views of pybullet scenes with meshcat, exported as self-contained HTML.

The book shows the simulated work cell (Fig. 9) as a 3-D scene the reader can orbit, and grasp
trials as animations, without any server: :func:`static_html` returns one HTML document with
meshcat's viewer JavaScript (three.js bundle) and every scene command inlined (msgpack,
base64 ``data:`` URLs), and :func:`embed_html` wraps it in an ``<iframe srcdoc=...>`` for a
Jupyter/Sphinx page.

Typical use::

    with viz3d.visualizer() as vis:
        viz3d.scene_from_pybullet(client, {"ur3": robot, "table": table, "block": block}, vis=vis)
        viz3d.add_camera_frustum(vis, layout.camera)
        html = viz3d.static_html(vis)
    viz3d.embed_html(html)

Frames and units
----------------
* Everything is in the **pybullet world frame**, metres, z up (meshcat's scene is z up too).
  In this project that is also the UR base frame (:mod:`gmm_grasp.sim.layout`).
* Scene paths (below meshcat's root ``/meshcat``): ``<body>/<link>`` is a group whose
  transform is the world pose of the link's URDF frame (``getLinkState(...)[4:6]``; for the
  root link, the body frame of :func:`gmm_grasp.robot.assets.body_pose`, i.e. the base's
  inertial pose with its local inertial offset undone). ``<body>/<link>/visual_<i>`` is the
  link's i-th visual shape, with the local visual frame reported by
  ``getVisualShapeData`` (relative to the URDF link frame, not the centre of mass; measured
  with pybullet 3.2.7 for URDF and ``createMultiBody`` bodies) times the mesh scale.
* Colours are pybullet's ``rgbaColor`` of each visual shape (a mesh's own material colours
  are not used, matching what ``getVisualShapeData`` reports).

Meshes
------
``.stl``, ``.obj`` and ``.dae`` files are sent as they are and parsed in the browser by
three.js (STLLoader / OBJLoader2 / ColladaLoader, whose node transforms are kept and whose
``Z_UP`` tag is ignored, so vertex coordinates stay in the URDF link frame). The UR3's visual
meshes are Collada; they render correctly but are text, ~6.9 MB for the arm, so one arm scene
is ~10 MB of HTML (0.85 MB of it the viewer). ``mesh_substitute`` lets a caller swap them,
e.g. for the binary collision STLs next to them (:func:`ros_collision_stl`: 1.9 MB of meshes,
~3.5 MB per scene; in a headless-chromium screenshot the two looked the same).

Reproducible HTML
-----------------
meshcat names every object, geometry and material by a ``uuid.uuid1()`` (clock and MAC
address); here each gets a UUID-5 of its scene path instead (``_set_object``), so building the
same scene twice gives byte-identical HTML (the book's builds are compared byte for byte, see
:mod:`gmm_grasp.book.reproducible`). Objects set on a visualizer directly with
``vis[path].set_object(...)`` keep meshcat's random ids.

Processes
---------
``meshcat.Visualizer()`` starts a zmq/tornado server subprocess on 127.0.0.1 (the scene tree
lives there; :func:`static_html` asks it for the HTML). meshcat 0.3.2's own
``Visualizer.close()`` is broken (``ViewerWindow`` has no ``close``), so use :func:`close`
or the :func:`visualizer` context manager, which kill and reap that process.
"""

from __future__ import annotations

import contextlib
import html as _html
import io
import re
import uuid
import warnings
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import umsgpack
from numpy.typing import NDArray

with warnings.catch_warnings():  # meshcat 0.3.2 imports pyzmq's deprecated zmq.eventloop.ioloop
    warnings.filterwarnings(
        "ignore", message="zmq.eventloop.ioloop is deprecated", category=DeprecationWarning
    )
    import meshcat
    import meshcat.geometry as mg
    from meshcat.animation import Animation

from gmm_grasp.robot.assets import body_pose, pose_matrix, pybullet_module

__all__ = [
    "new_visualizer",
    "close",
    "visualizer",
    "link_names",
    "link_poses",
    "scene_from_pybullet",
    "update_from_pybullet",
    "frustum_points",
    "add_camera_frustum",
    "set_camera_position",
    "animate",
    "static_html",
    "embed_html",
    "write_html",
    "ros_collision_stl",
]


# --------------------------------------------------------------------------- server lifetime


def new_visualizer() -> meshcat.Visualizer:
    """Start a meshcat server subprocess (loopback only) and return a visualizer for it.

    No browser is opened; meshcat's "You can open the visualizer..." message is swallowed.
    Close it with :func:`close`.
    """
    with contextlib.redirect_stdout(io.StringIO()):
        return meshcat.Visualizer()


def close(vis: meshcat.Visualizer) -> None:
    """Close the visualizer's zmq socket and kill + reap its server subprocess (idempotent)."""
    window = vis.window
    sock = getattr(window, "zmq_socket", None)
    if sock is not None and not sock.closed:
        sock.close(linger=0)
    proc = getattr(window, "server_proc", None)
    if proc is not None:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=10)
        for stream in (proc.stdout, proc.stderr):
            if stream is not None:
                stream.close()
        window.server_proc = None


@contextlib.contextmanager
def visualizer() -> Iterator[meshcat.Visualizer]:
    """``with visualizer() as vis:`` -- a fresh visualizer, closed (server killed) on exit."""
    vis = new_visualizer()
    try:
        yield vis
    finally:
        close(vis)


# --------------------------------------------------------------------------- pybullet reading


def _clean(name: str) -> str:
    # '/' separates meshcat path elements; an empty element would reset the path to the root.
    return name.replace("/", "_") or "_"


def link_names(client: int, body: int) -> dict[int, str]:
    """``{link index: URDF link name}`` with -1 for the root link, as used in scene paths.

    ('/' in a name becomes '_'; a repeated name gets ``_<index>`` appended. pybullet names the
    root of a ``createMultiBody`` body ``link0``.)"""
    p = pybullet_module()
    names = {-1: _clean(p.getBodyInfo(body, physicsClientId=client)[0].decode())}
    for j in range(p.getNumJoints(body, physicsClientId=client)):
        name = _clean(p.getJointInfo(body, j, physicsClientId=client)[12].decode())
        names[j] = name if name not in names.values() else f"{name}_{j}"  # keep paths unique
    return names


def link_poses(client: int, body: int) -> dict[int, NDArray[np.float64]]:
    """World poses (4, 4; metres) of every link's URDF frame at the current joint state.

    Key -1 is the root link (body frame, :func:`gmm_grasp.robot.assets.body_pose`); key j
    is link j, from ``getLinkStates(..., computeForwardKinematics=True)`` entries 4 and 5
    (the link frame, not the centre of mass).
    """
    p = pybullet_module()
    out = {-1: body_pose(body, client)}
    n = p.getNumJoints(body, physicsClientId=client)
    if n:
        states = p.getLinkStates(body, list(range(n)), computeForwardKinematics=True, physicsClientId=client)
        for j, st in enumerate(states):
            out[j] = pose_matrix(st[4], st[5])
    return out


def ros_collision_stl(mesh_file: Path) -> Path | None:
    """For ``.../meshes/<robot>/visual/<name>.dae`` return ``.../collision/<name>.stl`` if it
    exists (the ROS-Industrial layout of the UR3's meshes), else None. For ``mesh_substitute``."""
    mesh_file = Path(mesh_file)
    if mesh_file.suffix.lower() != ".dae" or mesh_file.parent.name != "visual":
        return None
    cand = mesh_file.parent.parent / "collision" / (mesh_file.stem + ".stl")
    return cand if cand.is_file() else None


# --------------------------------------------------------------------------- geometry

#: Namespace of the scene ids :func:`_set_object` derives from scene paths.
_ID_NAMESPACE = uuid.uuid5(uuid.NAMESPACE_URL, "gmm-grasp:viz3d")


def _scene_id(path: str, role: str) -> str:
    return str(uuid.uuid5(_ID_NAMESPACE, f"{path}#{role}"))


def _set_object(node: meshcat.Visualizer, geometry_or_object, material=None) -> None:
    """``node.set_object(...)`` with ids derived from the node's scene path.

    meshcat gives every object, geometry, material, texture and image a ``uuid.uuid1()`` (time
    and MAC address), so the same scene would give a different static HTML on every build. Here
    they are UUID-5s of ``<path>#<role>``: unique within a scene (one object per path) and the
    same on every build. The ids are set just before sending, which serialises them at once, so
    a material shared by several nodes (a capsule's caps) is sent with each node's own id.
    """
    if isinstance(geometry_or_object, mg.Object):
        if material is not None:
            raise ValueError("give either an Object or a geometry and a material")
        obj = geometry_or_object
    else:
        material = mg.MeshPhongMaterial() if material is None else material
        cls = mg.Points if isinstance(material, mg.PointsMaterial) else mg.Mesh
        obj = cls(geometry_or_object, material)
    path = node.path.lower()
    elements = {"object": obj, "geometry": obj.geometry, "material": obj.material}
    texture = getattr(obj.material, "map", None)
    if texture is not None:
        elements["texture"] = texture
        if getattr(texture, "image", None) is not None:
            elements["image"] = texture.image
    for role, element in elements.items():
        element.uuid = _scene_id(path, role)
    node.set_object(obj)


def _color(rgba) -> tuple[int, float]:
    r, g, b, a = (float(np.clip(c, 0.0, 1.0)) for c in rgba)
    return (int(round(r * 255)) << 16) | (int(round(g * 255)) << 8) | int(round(b * 255)), a


class _MeshFile(mg.MeshGeometry):
    """A mesh file parsed by the browser, tagged ``_meshfile_geometry`` (the type meshcat's
    viewer expects; meshcat-python 0.3.2 still sends the deprecated ``_meshfile``)."""

    def lower(self, object_data):
        data = super().lower(object_data)
        data["type"] = "_meshfile_geometry"
        return data


def _mesh_geometry(fname: Path) -> _MeshFile | None:
    ext = fname.suffix.lower()
    if ext == ".stl":  # binary or ASCII, sent as bytes (msgpack ext type 0x12 = Uint8Array)
        return _MeshFile(umsgpack.Ext(0x12, fname.read_bytes()), "stl")
    if ext in (".dae", ".obj"):  # text
        return _MeshFile(fname.read_text(encoding="utf-8", errors="replace"), ext[1:])
    return None


_RX90 = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])
"""Rotation of +90 deg about x: maps three.js's cylinder axis (y) onto pybullet's (z)."""


def _set_visual(node: meshcat.Visualizer, shape: tuple, substitute) -> bool:
    """Create the meshcat object(s) for one ``getVisualShapeData`` entry at ``node``.

    Sets ``node``'s transform to the local visual frame (times mesh scale, or the cylinder
    axis rotation). Returns False (with a warning) for shapes that cannot be shown.
    """
    p = pybullet_module()
    geom_type, dims, fname, pos, orn, rgba = shape[2], shape[3], shape[4], shape[5], shape[6], shape[7]
    color, alpha = _color(rgba)
    material = mg.MeshPhongMaterial(color=color, opacity=alpha)
    local = pose_matrix(pos, orn)
    if geom_type == p.GEOM_MESH:
        fname = fname.decode() if isinstance(fname, bytes) else str(fname)
        path = Path(fname)
        if substitute is not None and fname:
            path = Path(substitute(path) or path)
        geometry = _mesh_geometry(path) if fname and path.is_file() else None
        if geometry is None:
            warnings.warn(
                f"viz3d: cannot show mesh {fname!r} (link {shape[1]} of body "
                f"{shape[0]}): only .stl/.obj/.dae files are supported",
                stacklevel=3,
            )
            return False
        _set_object(node, geometry, material)
        node.set_transform(local @ np.diag([*map(float, dims[:3]), 1.0]))
    elif geom_type == p.GEOM_BOX:
        _set_object(node, mg.Box([float(d) for d in dims[:3]]), material)  # full edge lengths
        node.set_transform(local)
    elif geom_type == p.GEOM_SPHERE:
        _set_object(node, mg.Sphere(float(dims[0])), material)
        node.set_transform(local)
    elif geom_type in (p.GEOM_CYLINDER, p.GEOM_CAPSULE):
        length, radius = float(dims[0]), float(dims[1])  # pybullet: (length, radius), axis z
        _set_object(node, mg.Cylinder(length, radius), material)
        node.set_transform(local @ _RX90)
        if geom_type == p.GEOM_CAPSULE:
            for k, y in (("cap_0", -length / 2), ("cap_1", length / 2)):
                T = np.eye(4)
                T[1, 3] = y  # along the cylinder axis in the rotated (three.js) frame
                _set_object(node[k], mg.Sphere(radius), material)
                node[k].set_transform(T)
    else:
        warnings.warn(
            f"viz3d: pybullet geometry type {geom_type} (e.g. GEOM_PLANE) of link "
            f"{shape[1]} of body {shape[0]} is not shown",
            stacklevel=3,
        )
        return False
    return True


# --------------------------------------------------------------------------- scenes


def scene_from_pybullet(
    client: int,
    bodies: Mapping[str, int],
    *,
    vis: meshcat.Visualizer | None = None,
    mesh_substitute: Callable[[Path], Path | None] | None = None,
) -> meshcat.Visualizer:
    """Build a meshcat scene mirroring the visual shapes of pybullet bodies.

    Parameters
    ----------
    client : pybullet physics client id.
    bodies : ``{scene name: pybullet body id}``; the name is the top-level scene path.
    vis : an open visualizer to draw into; by default a new one is started -- the caller
        then owns it and must :func:`close` it (or pass one from :func:`visualizer`).
    mesh_substitute : optional ``f(mesh path) -> replacement path or None`` applied to every
        mesh file, e.g. :func:`ros_collision_stl` to use the UR3's STL collision meshes
        instead of its (3.6x larger) Collada visual meshes.

    Every link of every body gets a group ``<name>/<link>`` (also links without visuals,
    e.g. ``tool0``), posed at the link's current world pose; see the module docstring for
    frames. Returns the visualizer.
    """
    own = vis is None
    if own:
        vis = new_visualizer()
    try:
        for name, body in bodies.items():
            names = link_names(client, body)
            count: dict[int, int] = {}
            for shape in pybullet_module().getVisualShapeData(body, physicsClientId=client):
                link = shape[1]
                i = count.get(link, 0)
                count[link] = i + 1
                _set_visual(vis[_clean(name)][names[link]][f"visual_{i}"], shape, mesh_substitute)
        update_from_pybullet(vis, client, bodies)
    except BaseException:
        if own:
            close(vis)
        raise
    return vis


def _push(vis: meshcat.Visualizer, poses: Mapping[str, tuple[dict[int, str], dict]]) -> None:
    for name, (names, body_poses) in poses.items():
        for link, T in body_poses.items():
            vis[_clean(name)][names[link]].set_transform(T)


def _read(client: int, bodies: Mapping[str, int]) -> dict[str, tuple[dict[int, str], dict]]:
    return {name: (link_names(client, b), link_poses(client, b)) for name, b in bodies.items()}


def update_from_pybullet(vis: meshcat.Visualizer, client: int, bodies: Mapping[str, int]) -> None:
    """Set every ``<name>/<link>`` transform to the link's current world pose."""
    _push(vis, _read(client, bodies))


def set_camera_position(vis: meshcat.Visualizer, eye) -> None:
    """Put the viewer's camera at world point ``eye`` (m), looking at the world origin.

    (meshcat's orbit controls always orbit the origin; its camera lives in three.js's y-up
    frame, so world (x, y, z) is set as (x, z, -y).)
    """
    x, y, z = (float(v) for v in eye)
    vis["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])


# --------------------------------------------------------------------------- camera frustum


def frustum_points(camera, depth: float = 0.4) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Camera centre (3,) and the four image-corner points (4, 3), world frame, metres.

    The corners are the outer corners of the image -- pixels (-0.5, -0.5), (W-0.5, -0.5),
    (W-0.5, H-0.5), (-0.5, H-0.5) in the convention of :mod:`gmm_grasp.perception.camera` (top-left,
    top-right, bottom-right, bottom-left) -- placed on their viewing rays at ``depth`` metres
    along the optical axis (camera-frame z), so the far rectangle is parallel to the image.
    """
    depth = float(depth)
    if not (np.isfinite(depth) and depth > 0):
        raise ValueError(f"depth must be positive, got {depth!r}")
    w, h = camera.image_size
    px = np.array([[-0.5, -0.5], [w - 0.5, -0.5], [w - 0.5, h - 0.5], [-0.5, h - 0.5]])
    d = camera.rays(px)
    axis = np.asarray(camera.rotation)[2]  # optical axis (camera z) in the world frame
    c = np.asarray(camera.position, dtype=float)
    return c, c + depth * d / (d @ axis)[:, None]


def add_camera_frustum(
    vis: meshcat.Visualizer, camera, *, depth: float = 0.4, path: str = "/camera", color: int = 0x202020
) -> None:
    """Draw a :class:`gmm_grasp.perception.camera.Camera`: its viewing frustum out to ``depth`` metres.

    At ``path`` (relative to ``/meshcat``; a leading '/' is ignored): ``lines`` -- line
    segments (world coordinates) from the centre to the four image corners plus the far
    rectangle (:func:`frustum_points`); ``centre`` -- a 1 cm sphere at the camera centre;
    ``axes`` -- a 5 cm triad at the camera pose (OpenCV axes: x right (red), y down (green),
    z forward (blue)).
    """
    c, corners = frustum_points(camera, depth)
    segs = [pt for k in range(4) for pt in (c, corners[k])]
    segs += [pt for k in range(4) for pt in (corners[k], corners[(k + 1) % 4])]
    node = vis[path.strip("/") or "camera"]
    _set_object(
        node["lines"],
        mg.LineSegments(
            mg.PointsGeometry(np.asarray(segs, dtype=np.float32).T), mg.LineBasicMaterial(color=color)
        ),
    )
    T = np.eye(4)
    T[:3, 3] = c
    _set_object(node["centre"], mg.Sphere(0.01), mg.MeshPhongMaterial(color=color))
    node["centre"].set_transform(T)
    T[:3, :3] = np.asarray(camera.rotation).T  # camera -> world
    _set_object(node["axes"], mg.triad(0.05))
    node["axes"].set_transform(T)


# --------------------------------------------------------------------------- animation


def animate(
    vis: meshcat.Visualizer,
    client: int,
    bodies: Mapping[str, int],
    set_state: Callable[[int], Any],
    n_frames: int,
    fps: float = 30,
) -> Animation:
    """Record an animation of the bodies' link poses and load it into the viewer (paused).

    For each frame ``i`` in ``range(n_frames)``: ``set_state(i)`` (e.g. a recorded trajectory's
    ``set_visual_state``), then every ``<name>/<link>`` world pose is keyed at time ``i / fps``
    seconds. The static transforms are reset to frame 0, so the page opens at the start; the
    pybullet client is left in the state of the last frame. Play it from the viewer's
    "Open Controls" > Animations panel. Returns the :class:`meshcat.animation.Animation`.
    """
    n_frames = int(n_frames)
    if n_frames < 1:
        raise ValueError(f"n_frames must be >= 1, got {n_frames}")
    anim = Animation(default_framerate=fps)
    first = None
    for i in range(n_frames):
        set_state(i)
        poses = _read(client, bodies)
        first = poses if first is None else first
        with anim.at_frame(vis, i) as frame:
            for name, (names, body_poses) in poses.items():
                for link, T in body_poses.items():
                    frame[_clean(name)][names[link]].set_transform(T)
    vis.set_animation(anim, play=False)
    _push(vis, first)
    return anim


# --------------------------------------------------------------------------- HTML

_EXTERNAL = re.compile(r"""(?:src|href)\s*=\s*["']?\s*(?:https?:)?//""", re.IGNORECASE)


def static_html(vis: meshcat.Visualizer) -> str:
    """The scene as one self-contained HTML document (meshcat's ``static_html``).

    It inlines meshcat's viewer bundle and every scene command; nothing is fetched from the
    network (checked: raises RuntimeError if a ``src``/``href`` points to an external URL).
    """
    html = vis.static_html()
    m = _EXTERNAL.search(html)
    if m:
        raise RuntimeError(
            f"meshcat's static HTML references an external URL near "
            f"{html[max(0, m.start() - 40) : m.end() + 60]!r}"
        )
    return html


def embed_html(html: str, height: int = 500):
    """An ``IPython.display.HTML`` ``<iframe srcdoc=...>`` showing ``html`` inline.

    Works in Jupyter and in a built Jupyter Book page without any server; ``height`` in CSS
    pixels, width 100 %.
    """
    from IPython.display import HTML

    return HTML(
        f'<div style="width: 100%"><iframe srcdoc="{_html.escape(html, quote=True)}" '
        f'style="width: 100%; height: {int(height)}px; border: none"></iframe></div>'
    )


def write_html(html: str, path) -> Path:
    """Write ``html`` to ``path`` (UTF-8, parent directories created); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(html, encoding="utf-8")
    return path
