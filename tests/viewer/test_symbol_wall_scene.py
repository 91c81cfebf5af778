"""The symbol wall on a real viser server: 48 instances in eight batched meshes, highlights that follow
the task's state, and only changes sent."""

from __future__ import annotations

import time
from collections.abc import Iterator

import numpy as np
import pytest
import trimesh
import viser
from numpy.testing import assert_allclose

from app.geometry import DEFAULT_HEAD_ORIGIN, normalize
from app.tasks.symbol_wall import COLOURS, SHAPES, SymbolWall, WallState
from app.viewer.conversions import to_viser_points
from app.viewer.symbol_wall import (
    BAR_DEPTH,
    LOOKED_AT_OUTLINE,
    REQUEST_OUTLINE,
    WallHandles,
    add_symbol_wall,
    outline_mesh,
    shape_mesh,
    to_viser_mesh,
)
from tests.viewer.wire import RawClient, message_types, wait_for

DT = 1.0 / 50.0


@pytest.fixture
def server() -> Iterator[viser.ViserServer]:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        yield server
    finally:
        server.stop()


def _look(wall: SymbolWall, index: int) -> WallState:
    wall.step(DT, DEFAULT_HEAD_ORIGIN, normalize(wall.layout.positions[index] - DEFAULT_HEAD_ORIGIN))
    return wall.state()


def _colour_of(handles: WallHandles, index: int) -> np.ndarray:
    shape, slot = handles.slots[index]
    return np.asarray(handles.symbols[shape].batched_colors[slot])


def _base(handles: WallHandles, index: int) -> np.ndarray:
    return np.round(np.array(COLOURS[handles.layout.colours[index]]) * 255).astype(np.uint8)


def test_the_wall_is_48_instances_at_their_places_in_their_colours(server: viser.ViserServer) -> None:
    wall = SymbolWall(3)
    handles = add_symbol_wall(server.scene, wall.layout)
    assert set(handles.symbols) == set(SHAPES)
    assert sum(h.batched_positions.shape[0] for h in handles.symbols.values()) == 48
    for i in range(48):
        shape, slot = handles.slots[i]
        assert shape == wall.layout.shapes[i]
        assert_allclose(
            handles.symbols[shape].batched_positions[slot],
            to_viser_points(wall.layout.positions[i]),
            atol=1e-6,
        )
        assert np.array_equal(_colour_of(handles, i), _base(handles, i))
    assert handles.panel.visible and not handles.looked_at.visible
    assert handles.request is not None and not handles.request.visible


def test_highlights_follow_the_state_and_only_changes_are_sent(server: viser.ViserServer) -> None:
    wall = SymbolWall(3)
    handles = add_symbol_wall(server.scene, wall.layout)
    request = wall.request
    other = next(i for i in range(48) if wall.layout.shapes[i] != wall.layout.shapes[request])
    with RawClient(server.get_port()) as client:
        wait_for(lambda: len(server.get_clients()) == 1, what="the raw client")
        with server.atomic():
            handles.update(_look(wall, other))
        server.flush()
        # The symbol looked at is lit, the rest of its shape's instances keep their colours.
        lit = _colour_of(handles, other)
        assert np.all(lit >= _base(handles, other)) and not np.array_equal(lit, _base(handles, other))
        assert all(np.array_equal(_colour_of(handles, i), _base(handles, i)) for i in range(48) if i != other)
        front = wall.layout.positions[other] - [0.0, 0.0, BAR_DEPTH]  # just in front of the strokes
        assert handles.looked_at.visible
        assert_allclose(handles.looked_at.position, to_viser_points(front), atol=1e-6)
        assert handles.request is not None and handles.request.visible
        assert_allclose(
            handles.request.position,
            to_viser_points(wall.layout.positions[request] - [0, 0, BAR_DEPTH]),
            atol=1e-6,
        )
        wait_for(
            lambda: any("SceneNodeUpdateMessage" in message_types(m) for m in client.received),
            what="the colour update on the wire",
        )

        # The gaze moves to the request: the previous symbol's colour is restored.
        with server.atomic():
            handles.update(_look(wall, request))
        assert np.array_equal(_colour_of(handles, other), _base(handles, other))
        assert not np.array_equal(_colour_of(handles, request), _base(handles, request))
        assert_allclose(handles.looked_at.position, handles.request.position, atol=1e-6)

        # The same state again sends nothing.
        server.flush()
        time.sleep(0.2)
        before = len(client.received)
        sent: list[str] = []
        for handle in (*handles.symbols.values(), handles.looked_at, handles.request):
            queue = handle._queue_update
            handle._queue_update = lambda name, value, q=queue: (sent.append(name), q(name, value))  # type: ignore[method-assign]
        with server.atomic():
            handles.update(wall.state())
        server.flush()
        time.sleep(0.2)
        assert sent == [] and len(client.received) == before

        # Eyes closed: no highlight on any symbol; the request stays outlined.
        wall.step(DT, DEFAULT_HEAD_ORIGIN, None)
        with server.atomic():
            handles.update(wall.state())
        assert not handles.looked_at.visible and handles.request.visible
        assert all(np.array_equal(_colour_of(handles, i), _base(handles, i)) for i in range(48))


def test_the_participant_view_never_shows_the_request(server: viser.ViserServer) -> None:
    wall = SymbolWall(5)
    handles = add_symbol_wall(server.scene, wall.layout, "/participant_wall", show_request=False)
    assert handles.request is None
    handles.update(_look(wall, wall.request))
    assert handles.looked_at.visible


def test_hiding_and_showing_the_wall(server: viser.ViserServer) -> None:
    wall = SymbolWall(5)
    handles = add_symbol_wall(server.scene, wall.layout)
    handles.update(_look(wall, 10))
    handles.set_visible(False)
    nodes = (handles.panel, handles.looked_at, handles.request, *handles.symbols.values())
    assert not any(h.visible for h in nodes if h is not None)
    handles.set_visible(True)
    assert all(h.visible for h in nodes if h is not None)
    wall.step(DT, DEFAULT_HEAD_ORIGIN, None)
    handles.update(wall.state())
    handles.set_visible(True)
    assert not handles.looked_at.visible  # an outline shows only where it points


def test_a_removed_wall_leaves_the_scene(server: viser.ViserServer) -> None:
    handles = add_symbol_wall(server.scene, SymbolWall(5).layout)
    with RawClient(server.get_port()) as client:
        wait_for(lambda: len(server.get_clients()) == 1, what="the raw client")
        handles.remove()
        server.flush()
        wait_for(
            lambda: sum(message_types(m).count("RemoveSceneNodeMessage") for m in client.received) == 11,
            what="eleven removals (panel, two outlines, eight shapes)",
        )
    # The same paths can take the next trial's arrangement.
    again = add_symbol_wall(server.scene, SymbolWall(6).layout)
    assert sum(h.batched_positions.shape[0] for h in again.symbols.values()) == 48


@pytest.mark.parametrize("shape", SHAPES)
def test_every_shape_fits_its_square_and_differs_from_the_others(shape: str) -> None:
    size = 0.2
    vertices = shape_mesh(shape, size).vertices
    assert np.abs(vertices[:, :2]).max() <= 0.5 * size + 1e-9
    assert np.abs(vertices[:, 2]).max() == pytest.approx(0.5 * BAR_DEPTH)
    corners = {tuple(v) for v in vertices.round(9)}
    for other in SHAPES:
        if other != shape:
            assert {tuple(v) for v in shape_mesh(other, size).vertices.round(9)} != corners
    if shape == "<":  # "<" and ">" are mirror images
        mirrored = shape_mesh(">", size).vertices * [-1.0, 1.0, 1.0]
        assert {tuple(v) for v in mirrored.round(9)} == corners


@pytest.mark.parametrize(
    "mesh", [shape_mesh("+", 0.2), shape_mesh("<", 0.2), outline_mesh(0.2, REQUEST_OUTLINE)]
)
def test_viser_meshes_keep_outward_normals(mesh: trimesh.Trimesh) -> None:
    """The y-z swap is a reflection: the faces are rewound so that the normals still point outwards
    (checked on the faces of the strokes' front and back, viser's y)."""
    vertices, faces = to_viser_mesh(mesh)
    tri = vertices[faces]  # (F, 3, 3)
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    depth = np.abs(normals[:, 1]) > 1e-12
    assert depth.sum() >= 4 and np.all(np.sign(normals[depth, 1]) == np.sign(tri[depth, 0, 1]))


def test_outlines_surround_the_symbol() -> None:
    size = 0.2
    for factor in (LOOKED_AT_OUTLINE, REQUEST_OUTLINE):
        xy = np.abs(outline_mesh(size, factor).vertices[:, :2])
        assert xy.max() == pytest.approx(0.5 * factor * size)
        assert np.max(xy, axis=1).min() > 0.5 * size  # every vertex lies outside the symbol's square
