"""The symbol wall in a viser scene: the 48 symbols built from thin bars, one batched mesh per shape
(six instances, one per colour), on a dark panel, with outlines for the symbol looked at and, in
the experimenter's view only, the requested one.

Meshes are built in the internal frame (x right, y up, z forward, the symbols facing the head at
-z) and mapped to viser's frame here, at the boundary. Create once with `add_symbol_wall`, then
`update` every drawn tick: only what changed is sent (a change of gaze target recolours one shape's
six instances and moves one outline).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import trimesh
import viser

from app.tasks.symbol_wall import COLOURS, SHAPES, WallLayout, WallState
from app.viewer.conversions import to_viser_points

BAR_WIDTH = 0.16  # a stroke's width, as a fraction of the symbol's edge
BAR_DEPTH = 0.01  # m, how far the strokes stand off the panel
LOOKED_AT_OUTLINE = 1.2  # the highlight outlines' edges, as fractions of the symbol's: the request's
REQUEST_OUTLINE = 1.45  # is the larger, so that both show when the gaze is on the requested symbol
OUTLINE_WIDTH = 0.07  # its stroke, as a fraction of the symbol's edge
LOOKED_AT_COLOUR = (255, 255, 255)
REQUEST_COLOUR = (255, 40, 40)
BRIGHTEN = 0.55  # the symbol looked at is drawn this far from its colour towards white
PANEL_COLOUR = (38, 40, 46)
PANEL_MARGIN = 0.6  # m of panel around the outer symbols' centres
_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])
_DIAGONAL = math.sqrt(2.0)
_ARM = math.hypot(1.0, 0.5)  # a chevron arm runs from the tip (-1/2, 0) to a corner (1/2, ±1/2)
_ARM_ANGLE = math.degrees(math.atan2(0.5, 1.0))

# Each shape's strokes in a unit square centred on the origin: (x, y, length, angle in degrees).
STROKES: dict[str, tuple[tuple[float, float, float, float], ...]] = {
    "X": ((0.0, 0.0, _DIAGONAL, 45.0), (0.0, 0.0, _DIAGONAL, -45.0)),
    "+": ((0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 1.0, 90.0)),
    "\\": ((0.0, 0.0, _DIAGONAL, -45.0),),
    "/": ((0.0, 0.0, _DIAGONAL, 45.0),),
    "<": ((0.0, 0.25, _ARM, _ARM_ANGLE), (0.0, -0.25, _ARM, -_ARM_ANGLE)),
    ">": ((0.0, 0.25, _ARM, -_ARM_ANGLE), (0.0, -0.25, _ARM, _ARM_ANGLE)),
    "|": ((0.0, 0.0, 1.0, 90.0),),
    "-": ((0.0, 0.0, 1.0, 0.0),),
}
assert tuple(STROKES) == SHAPES


def _bars(bars: list[tuple[float, float, float, float, float]]) -> trimesh.Trimesh:
    """Boxes (x, y, length, width, angle in degrees) in the wall plane, BAR_DEPTH deep, as one mesh."""
    meshes = []
    for x, y, length, width, angle in bars:
        box = trimesh.creation.box(extents=(length, width, BAR_DEPTH))
        turn = trimesh.transformations.rotation_matrix(math.radians(angle), (0.0, 0.0, 1.0))
        box.apply_transform(trimesh.transformations.translation_matrix((x, y, 0.0)) @ turn)
        meshes.append(box)
    return trimesh.util.concatenate(meshes)


def shape_mesh(shape: str, size: float) -> trimesh.Trimesh:
    """A symbol's strokes for an edge of `size` m, internal frame, centred on the origin.

    The glyph is shrunk by one stroke width so that the strokes' square ends stay inside the edge.
    """
    scale = size * (1.0 - BAR_WIDTH)
    return _bars([(x * scale, y * scale, n * scale, BAR_WIDTH * size, a) for x, y, n, a in STROKES[shape]])


def outline_mesh(size: float, factor: float) -> trimesh.Trimesh:
    """A square frame of edge `factor` x `size` m around a symbol (a highlight), internal frame."""
    edge, width = factor * size, OUTLINE_WIDTH * size
    half = 0.5 * (edge - width)
    sides = [(0.0, half, edge, width, 0.0), (0.0, -half, edge, width, 0.0)]
    sides += [(half, 0.0, edge - 2 * width, width, 90.0), (-half, 0.0, edge - 2 * width, width, 90.0)]
    return _bars(sides)


def to_viser_mesh(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces in viser's frame: the y-z swap is a reflection, so the faces' winding is
    reversed to keep their normals pointing outwards."""
    return to_viser_points(mesh.vertices), np.ascontiguousarray(mesh.faces[:, ::-1])


def _rgb8(rgb: tuple[float, float, float] | np.ndarray) -> np.ndarray:
    return np.clip(np.round(np.asarray(rgb, dtype=np.float64) * 255.0), 0, 255).astype(np.uint8)


@dataclass
class WallHandles:
    """Every handle of one wall; `update` with each drawn tick's `WallState`."""

    # Core.
    layout: WallLayout
    # Handles (created once).
    symbols: dict[str, viser.BatchedMeshHandle]  # keyed by shape
    panel: viser.BoxHandle
    looked_at: viser.MeshHandle
    request: viser.MeshHandle | None  # None: a view that must not show the request (the participant's)
    # Cached visualization state.
    slots: list[tuple[str, int]] = field(repr=False)  # per symbol: (shape, instance in that handle)
    base_colours: dict[str, np.ndarray] = field(repr=False)  # per shape: (6, 3) uint8
    _looked: int = field(init=False, default=-1)
    _request: int = field(init=False, default=-1)
    _visible: bool = field(init=False, default=True)

    def update(self, state: WallState) -> None:
        """Draw one tick's highlights (call inside the server's `atomic()`); sends only changes."""
        if state.looked_at != self._looked:
            previous, self._looked = self._looked, state.looked_at
            for shape in {self.slots[i][0] for i in (previous, state.looked_at) if i >= 0}:
                self._recolour(shape)
            self._place(self.looked_at, state.looked_at)
        if self.request is not None and state.request != self._request:
            self._request = state.request
            self._place(self.request, state.request)

    def set_visible(self, visible: bool) -> None:
        """Show or hide the whole wall (e.g. between trials); the outlines only where they point."""
        self._visible = visible
        for handle in (self.panel, *self.symbols.values()):
            handle.visible = visible
        self._place(self.looked_at, self._looked)
        if self.request is not None:
            self._place(self.request, self._request)

    def remove(self) -> None:
        """Take the wall out of the scene (before drawing another trial's arrangement)."""
        for handle in (self.panel, self.looked_at, self.request, *self.symbols.values()):
            if handle is not None:
                handle.remove()

    def _recolour(self, shape: str) -> None:
        colours = self.base_colours[shape].copy()
        if self._looked >= 0 and self.slots[self._looked][0] == shape:
            lit = colours[self.slots[self._looked][1]].astype(np.float64)
            colours[self.slots[self._looked][1]] = np.round(lit + BRIGHTEN * (255.0 - lit)).astype(np.uint8)
        self.symbols[shape].batched_colors = colours

    def _place(self, handle: viser.MeshHandle, index: int) -> None:
        """Put an outline around symbol `index`, just in front of its strokes; hide it for -1."""
        if index >= 0:
            front = self.layout.positions[index] - np.array([0.0, 0.0, BAR_DEPTH])
            handle.position = to_viser_points(front)
        visible = self._visible and index >= 0
        if handle.visible != visible:
            handle.visible = visible


def add_symbol_wall(
    scene: viser.SceneApi, layout: WallLayout, name: str = "/wall", *, show_request: bool = True
) -> WallHandles:
    """Add the wall of `layout` under `name`: panel, symbols and outlines (hidden until needed).

    Args:
        scene: a server's scene (every client) or one client's.
        layout: the trial's wall.
        name: the scene path the wall's nodes go under.
        show_request: outline the requested symbol too: the experimenter's view only.
    """
    symbols: dict[str, viser.BatchedMeshHandle] = {}
    base: dict[str, np.ndarray] = {}
    slots = [(SHAPES[0], 0)] * len(layout.shapes)  # every entry is set below
    for k, shape in enumerate(SHAPES):
        members = [i for i, s in enumerate(layout.shapes) if s == shape]
        for slot, i in enumerate(members):
            slots[i] = (shape, slot)
        base[shape] = _rgb8(np.array([COLOURS[layout.colours[i]] for i in members]))
        vertices, faces = to_viser_mesh(shape_mesh(shape, layout.size))
        symbols[shape] = scene.add_batched_meshes_simple(
            f"{name}/symbols/{k}",  # shapes such as "/" cannot be path names
            vertices=vertices,
            faces=faces,
            batched_wxyzs=np.tile(_IDENTITY, (len(members), 1)),  # the wall faces the head
            batched_positions=to_viser_points(layout.positions[members]),
            batched_colors=base[shape],
            lod="off",  # a few boxes: nothing to simplify
            flat_shading=True,
            cast_shadow=False,
            receive_shadow=False,
        )
    lo, hi = layout.positions.min(axis=0), layout.positions.max(axis=0)
    extents = np.array([hi[0] - lo[0] + PANEL_MARGIN, hi[1] - lo[1] + PANEL_MARGIN, BAR_DEPTH])
    centre = 0.5 * (lo + hi) + np.array([0.0, 0.0, BAR_DEPTH])  # just behind the strokes
    panel = scene.add_box(
        f"{name}/panel",
        color=PANEL_COLOUR,
        dimensions=tuple(to_viser_points(extents).tolist()),
        position=to_viser_points(centre),
        cast_shadow=False,
        receive_shadow=False,
    )

    def outline(path: str, factor: float, colour: tuple[int, int, int]) -> viser.MeshHandle:
        vertices, faces = to_viser_mesh(outline_mesh(layout.size, factor))
        return scene.add_mesh_simple(
            f"{name}/{path}",
            vertices,
            faces,
            color=colour,
            flat_shading=True,
            cast_shadow=False,
            receive_shadow=False,
            visible=False,
        )

    looked_at = outline("looked_at", LOOKED_AT_OUTLINE, LOOKED_AT_COLOUR)
    request = outline("request", REQUEST_OUTLINE, REQUEST_COLOUR) if show_request else None
    return WallHandles(
        layout=layout,
        symbols=symbols,
        panel=panel,
        looked_at=looked_at,
        request=request,
        slots=slots,
        base_colours=base,
    )
