"""Exudyn graphics data → JSON primitives for the page (once per client, on connect).

Exudyn's graphics data are dicts: ``TriangleList`` (points, triangles, colors per point,
optional normals), ``Spheres`` (points, radii, colors: drawn as spheres), ``Line`` (data: the
polyline's points, color). Each item is one Exudyn object that carries graphics, in its body
(or ground) frame; the page draws its primitives in that frame and moves the item by the
per-frame poses (:mod:`exucobot_vr.web.viewer_messages`). Other types (text, circles) are
counted, not drawn.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from exucobot_vr.errors import ExucobotVrError

DECIMALS = 6
"""Coordinates rounded to µm (m) and colours to 1e-6: the JSON stays short."""


class SceneExportError(ExucobotVrError):
    """A graphics data dict cannot be exported (malformed arrays); the message names the item."""


@dataclass(frozen=True)
class GraphicsItem:
    """One Exudyn object with graphics: ``name`` (e.g. 'object 1', 'room'), its graphics data
    in its own frame."""

    name: str
    graphics: Sequence[Mapping[str, Any]]


@dataclass
class ExportedScene:
    items: list[dict[str, Any]]
    """[{'name': str, 'primitives': [...]}]: see :func:`export_primitive`."""
    skipped: Counter[str] = field(default_factory=Counter)
    """Graphics types not drawn by the page, with their count."""

    @property
    def triangles(self) -> int:
        return sum(len(p["indices"]) // 3 for item in self.items for p in item["primitives"]
                   if p["kind"] == "mesh")


def _flat(values: Any, width: int, what: str) -> list[float]:
    array = np.asarray(values, dtype=float).reshape(-1)
    if array.size % width or not np.all(np.isfinite(array)):
        raise SceneExportError(f"{what}: {array.size} numbers, not finite groups of {width}")
    return [float(v) for v in np.round(array, DECIMALS)]


def _triangle_indices(data: Mapping[str, Any], what: str) -> list[int]:
    """Flat triangles (3 indices each); a 6-node triangle (``triangles6``: corners c0 c1 c2,
    mid-side nodes m01 m12 m20) becomes the 4 flat ones Exudyn's STL export makes of it."""
    flat = np.asarray(data.get("triangles", []), dtype=np.int64).reshape(-1)
    six = np.asarray(data.get("triangles6", []), dtype=np.int64).reshape(-1)
    if six.size % 6:
        raise SceneExportError(f"{what}: {six.size} triangles6 indices, not groups of 6")
    c0, c1, c2, m01, m12, m20 = six.reshape(-1, 6).T
    split = np.stack([c0, m01, m20, m01, c1, m12, m20, m12, c2, m01, m12, m20], axis=1)
    return [int(i) for i in np.concatenate([flat, split.reshape(-1)])]


def export_primitive(data: Mapping[str, Any], what: str) -> dict[str, Any] | None:
    """One graphics data dict as a JSON primitive, or None for a type the page does not draw.

    ``mesh``: positions (3 per vertex, m), colors (4 per vertex, 0..1), indices (3 per
    triangle), normals (3 per vertex) or none; ``spheres``: centers (m), radii (m), colors;
    ``line``: points (m), color.
    """
    kind = data.get("type")
    if kind == "TriangleList":
        positions = _flat(data["points"], 3, f"{what} points")
        n_vertices = len(positions) // 3
        colors = _flat(data.get("colors", []), 4, f"{what} colors")
        if len(colors) != 4 * n_vertices:
            colors = (colors[:4] or [0.5, 0.5, 0.5, 1.0]) * n_vertices
        indices = _triangle_indices(data, what)
        if len(indices) % 3 or (indices and not 0 <= min(indices) <= max(indices) < n_vertices):
            raise SceneExportError(f"{what}: triangle indices outside its {n_vertices} points")
        normals = _flat(data.get("normals", []), 3, f"{what} normals")
        return {"kind": "mesh", "positions": positions, "colors": colors, "indices": indices,
                "normals": normals if len(normals) == len(positions) else []}
    if kind == "Spheres":
        centers = _flat(data["points"], 3, f"{what} points")
        radii = _flat(data["radii"], 1, f"{what} radii")
        colors = _flat(data["colors"], 4, f"{what} colors")
        if len(radii) * 3 != len(centers) or len(colors) != 4 * len(radii):
            raise SceneExportError(f"{what}: {len(centers) // 3} sphere centres, {len(radii)} "
                                   f"radii, {len(colors) // 4} colours")
        return {"kind": "spheres", "centers": centers, "radii": radii, "colors": colors}
    if kind == "Line":
        return {"kind": "line", "points": _flat(data["data"], 3, f"{what} points"),
                "color": _flat(data.get("color", [0, 0, 0, 1]), 4, f"{what} color")}
    return None


def export_scene(items: Sequence[GraphicsItem]) -> ExportedScene:
    """Every item's primitives; Raises SceneExportError naming a malformed item."""
    scene = ExportedScene(items=[])
    for item in items:
        primitives = []
        for i, data in enumerate(item.graphics):
            primitive = export_primitive(data, f"{item.name} graphics {i}")
            if primitive is None:
                scene.skipped[str(data.get("type"))] += 1
            else:
                primitives.append(primitive)
        if primitives:
            scene.items.append({"name": item.name, "primitives": primitives})
    return scene
