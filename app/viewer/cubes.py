"""The task's cubes as one batched mesh, shared by both scenes (spec A.2: every target is a 1 m cube)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
import viser

from app.tasks.base import TaskState
from app.viewer.conversions import to_viser_points, to_viser_wxyz

CUBE_SIZE = 1.0  # metres (spec A.2; DataCollection's targets all have scale 1)


def add_task_cubes(scene: viser.SceneApi, name: str) -> viser.BatchedMeshHandle:
    """One batched mesh for every cube of a task, hidden until the first frame.

    A single handle means a tick sends one array per property, whatever the number of cubes.
    """
    box = trimesh.creation.box(extents=(CUBE_SIZE, CUBE_SIZE, CUBE_SIZE))
    return scene.add_batched_meshes_simple(
        name,
        vertices=box.vertices,
        faces=box.faces,
        batched_wxyzs=np.array([[1.0, 0.0, 0.0, 0.0]]),
        batched_positions=np.zeros((1, 3)),
        batched_colors=np.ones((1, 3)),
        lod="off",  # 12 triangles: nothing to simplify
        flat_shading=True,  # the box shares its 8 corners between faces: smooth normals would blur edges
        cast_shadow=False,  # the cubes float in open space, and shadow passes cost every frame
        receive_shadow=False,
        visible=False,
    )


@dataclass
class SentCubes:
    """What a cube handle last sent, so that a frame sends only what changed.

    Cubes move every frame, but search cubes turn only when they respawn, pursuit cubes never, and
    colours change only around a change of focus (the fade ends within a few frames once rounded to
    the 8-bit colours viser sends). Each skipped property saves viser's cast, compare and copy and
    the message's bytes.
    """

    rotations: np.ndarray | None = None  # (K, 4) the task's wxyz (internal frame)
    colours: np.ndarray | None = None  # (K, 3) uint8, as viser stores them

    def forget(self) -> None:
        """Send everything with the next frame (after the handle was changed elsewhere)."""
        self.rotations = self.colours = None


def set_task_cubes(handle: viser.BatchedMeshHandle, task: TaskState, sent: SentCubes | None = None) -> None:
    """Pose and colour every cube for this frame (call inside the server's `atomic()`).

    With `sent`, rotations and colours equal to the ones sent before are skipped.
    """
    if sent is None:
        sent = SentCubes()
    elif handle.batched_positions.shape[0] != task.positions.shape[0]:
        sent.forget()  # a new cube count needs every array resized together
    handle.batched_positions = to_viser_points(task.positions)
    if sent.rotations is None or not np.array_equal(sent.rotations, task.rotations):
        handle.batched_wxyzs = to_viser_wxyz(task.rotations)
        sent.rotations = np.array(task.rotations)
    colours = np.clip(np.asarray(task.colours) * 255.0, 0, 255).astype(np.uint8)  # viser's own cast
    if sent.colours is None or not np.array_equal(sent.colours, colours):
        handle.batched_colors = colours
        sent.colours = colours
    if not handle.visible:  # reading is cheap; every assignment runs viser's attribute hook
        handle.visible = True
