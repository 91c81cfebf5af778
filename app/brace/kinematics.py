"""Kinematics of the 3-RRS neck brace: head angles <-> orientation, inverse and forward kinematics.

Head angles (shared by the whole exo layer): (..., 3) = (flexion, rotation, roll), radians; flexion > 0
head down, rotation > 0 head turned right (DESIGN's yaw), roll > 0 right ear to the right shoulder.
R = Ry(rotation) @ Rx(flexion) @ Rz(roll) is head-to-world (columns: head right, up, forward), so
forward = R @ (0, 0, 1) = (sin r cos f, -sin f, cos r cos f): yaw = rotation exactly and DESIGN's
pitch = -flexion on the straight-ahead meridian.

The mechanism (after the Columbia robotic neck brace). A shoulder ring carries three actuated
revolute joints at A_i; a head ring, rigid with the head, carries three spherical joints at C_i. In
leg i, link 1 turns about the actuated axis u_i, link 2 about a passive axis v_i through the elbow
B_i, and the two axes meet at the leg's axis point O_i (near the neck pivot, offset `axis_offset`
towards the actuator). Such an RR pair is a spherical chain, so its links are sized as arcs at O_i
(`link1_arc` = angle(u_i, v_i), `link2_arc` = angle(v_i, w_i)); the default 90°/90° legs (as in the
Agile Eye) reach every joint direction w_i but +-u_i. The chain keeps C_i at the fixed distance
rho_i = |C_i - O_i| (one constraint per leg), and the actuator angle q_i sets the passive axis
v_i(q_i) = rot(u_i, q_i) v_i0, whose angle to w_i = (C_i - O_i) / rho_i is fixed (a second).
Six constraints on the head ring's six coordinates.

Model of the coupled translation: the head orientation R (3 DOF) is free and the ring centre p is
what the three distance constraints leave, |p + R c_i - O_i| = rho_i: the intersection of three
spheres (closed form, the root on the head's side). With axis_offset = 0 every O_i is the pivot and
the ring turns exactly about it (a spherical mechanism); the default 2 cm offset adds translations
of up to ~15 mm over the allowed workspace (`head_centre`). So orientation determines the actuators
(`inverse`, closed form per leg: A cos q + B sin q + C = 0, on the branch through q = 0 in the zero
pose) and the actuators determine orientation (`forward`, damped Newton on inverse(angles) = q).
Actuator angles are measured from their zero-pose positions, positive by the right-hand rule of the
coordinates about u_i, which points from O_i to the actuator. Unreachable poses give NaN.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from functools import cached_property
from pathlib import Path
from typing import NamedTuple

import numpy as np
import yaml

DEFAULT_GEOMETRY = Path(__file__).with_name("brace.yaml")
_FD_STEP = 1e-6  # rad, central differences of `inverse` for the Newton Jacobian


# ---- Head angles <-> orientation -----------------------------------------------------------------


def head_matrix(angles: np.ndarray) -> np.ndarray:
    """(..., 3) head angles -> (..., 3, 3) head-to-world rotation Ry(rotation) @ Rx(flexion) @ Rz(roll).

    Rx(f) takes forward (0,0,1) to (0, -sin f, cos f): flexion tips the face down. Ry(r) takes it to
    (sin r, 0, cos r): rotation turns the face right (+x). Rz(roll) takes right (1,0,0) to
    (cos, -sin, 0): the right ear drops towards the right shoulder. The product is written out
    entry by entry: the loop calls this at batch 1-2 every tick, where stacking nine arrays per
    factor cost ten times the arithmetic.
    """
    a = np.asarray(angles, dtype=np.float64)
    assert a.shape[-1] == 3, f"expected (..., 3), got {a.shape}"
    (cf, cr, cl), (sf, sr, sl) = np.moveaxis(np.cos(a), -1, 0), np.moveaxis(np.sin(a), -1, 0)
    m = np.empty(a.shape[:-1] + (3, 3))
    m[..., 0, 0] = cr * cl - sr * sf * sl
    m[..., 0, 1] = cr * sl + sr * sf * cl
    m[..., 0, 2] = sr * cf
    m[..., 1, 0] = -cf * sl
    m[..., 1, 1] = cf * cl
    m[..., 1, 2] = -sf
    m[..., 2, 0] = -sr * cl - cr * sf * sl
    m[..., 2, 1] = -sr * sl + cr * sf * cl
    m[..., 2, 2] = cr * cf
    return m


def head_forward(angles: np.ndarray) -> np.ndarray:
    """(..., 3) head angles -> (..., 3) unit forward (sin r cos f, -sin f, cos r cos f); roll drops out."""
    a = np.asarray(angles, dtype=np.float64)
    assert a.shape[-1] == 3, f"expected (..., 3), got {a.shape}"
    f, r = a[..., 0], a[..., 1]
    cf = np.cos(f)
    return np.stack([np.sin(r) * cf, -np.sin(f), np.cos(r) * cf], axis=-1)


def angles_from_forward(forward: np.ndarray) -> np.ndarray:
    """(..., 3) forward vectors (any length) -> (..., 3) head angles with roll 0; inverse of `head_forward`.

    flexion = -asin(y / |v|), rotation = atan2(x, z); a zero vector gives the zero pose.
    """
    v = np.asarray(forward, dtype=np.float64)
    assert v.shape[-1] == 3, f"expected (..., 3), got {v.shape}"
    n = np.linalg.norm(v, axis=-1)
    ok = n > 1e-12
    y = np.where(ok, v[..., 1] / np.where(ok, n, 1.0), 0.0)
    flexion = -np.arcsin(np.clip(y, -1.0, 1.0))
    rotation = np.arctan2(v[..., 0], v[..., 2])
    return np.stack([flexion, rotation, np.zeros_like(flexion)], axis=-1)


# ---- Geometry ------------------------------------------------------------------------------------


class _Legs(NamedTuple):
    """Per-leg constants derived from a geometry, brace frame, rows = legs."""

    actuator: np.ndarray  # (3, 3) A_i, actuated joint positions
    axis_point: np.ndarray  # (3, 3) O_i, where the leg's two revolute axes meet
    u: np.ndarray  # (3, 3) actuated axes (unit, O_i -> A_i)
    v0: np.ndarray  # (3, 3) passive axes in the zero pose (unit, O_i -> B_i)
    u_x_v0: np.ndarray  # (3, 3) u x v0
    u_dot_v0: np.ndarray  # (3,)
    elbow_distance: np.ndarray  # (3,) |B_i - O_i|
    ring: np.ndarray  # (3, 3) c_i, spherical joints in the head frame, relative to the ring centre
    rho: np.ndarray  # (3,) |C_i - O_i|
    cos_alpha: np.ndarray  # (3,) v_i . w_i, fixed by link 2
    branch: np.ndarray  # (3,) +-1: the root of the leg's equation that is q = 0 in the zero pose
    centre0: np.ndarray  # (3,) head ring centre in the zero pose


def _azimuth(angle: np.ndarray, radius: float, height: float) -> np.ndarray:
    """(n,) azimuths (rad, from +z towards +x) -> (n, 3) points on a horizontal circle."""
    return np.stack([radius * np.sin(angle), np.full_like(angle, height), radius * np.cos(angle)], -1)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@dataclass(frozen=True)
class BraceGeometry:
    """Dimensions of the brace (SI: metres, radians); the defaults are `brace.yaml`'s, see its comments."""

    origin: tuple[float, float, float] = (0.0, 1.08, -0.03)  # world position of the shoulder ring centre
    shoulder_radius: float = 0.16
    head_radius: float = 0.11
    head_height: float = 0.15
    pivot_height: float = 0.05
    axis_offset: float = 0.02
    shoulder_angles: tuple[float, float, float] = tuple(np.radians([60.0, 180.0, 300.0]).tolist())
    head_angles: tuple[float, float, float] = tuple(np.radians([120.0, 240.0, 0.0]).tolist())
    link1_arc: float = float(np.radians(90.0))
    link2_arc: float = float(np.radians(90.0))
    elbow_radius: float = 0.17
    elbow_side: float = 1.0

    def __post_init__(self) -> None:
        for name in ("origin", "shoulder_angles", "head_angles"):
            if len(getattr(self, name)) != 3:
                raise ValueError(f"brace geometry: {name} needs 3 values, got {getattr(self, name)}")
        for name in (
            "shoulder_radius",
            "head_radius",
            "head_height",
            "elbow_radius",
            "link1_arc",
            "link2_arc",
        ):
            if not getattr(self, name) > 0:
                raise ValueError(f"brace geometry: {name} must be > 0, got {getattr(self, name)}")
        if not self.head_height > self.pivot_height:
            raise ValueError("brace geometry: the pivot must lie below the head ring")
        if self.elbow_side not in (-1.0, 1.0):
            raise ValueError(f"brace geometry: elbow_side must be +1 or -1, got {self.elbow_side}")

    @cached_property
    def legs(self) -> _Legs:
        """The per-leg constants the kinematics use (computed once per geometry)."""
        sa = np.asarray(self.shoulder_angles, dtype=np.float64)
        ha = np.asarray(self.head_angles, dtype=np.float64)
        actuator = _azimuth(sa, self.shoulder_radius, 0.0)
        axis_point = _azimuth(sa, self.axis_offset, self.pivot_height)
        centre0 = np.array([0.0, self.head_height, 0.0])
        ring = _azimuth(ha, self.head_radius, 0.0)
        joint0 = centre0 + ring  # C_i in the zero pose
        u = _unit(actuator - axis_point)
        w0 = _unit(joint0 - axis_point)
        v0 = _passive_axis(u, w0, self.link1_arc, self.link2_arc, self.elbow_side)
        u_x_v0 = np.cross(u, v0)
        u_dot_v0 = np.sum(u * v0, -1)
        uw = np.sum(u * w0, -1)
        a = np.sum(v0 * w0, -1) - u_dot_v0 * uw
        b = np.sum(u_x_v0 * w0, -1)
        if np.any(np.abs(b) < 0.05 * np.hypot(a, b)):  # u, v0, w0 (nearly) coplanar: dq/dw blows up
            raise ValueError("brace geometry: a leg starts (nearly) singular; twist its head joint")
        return _Legs(
            actuator=actuator,
            axis_point=axis_point,
            u=u,
            v0=v0,
            u_x_v0=u_x_v0,
            u_dot_v0=u_dot_v0,
            elbow_distance=np.full(3, self.elbow_radius),
            ring=ring,
            rho=np.linalg.norm(joint0 - axis_point, axis=-1),
            cos_alpha=np.sum(v0 * w0, -1),
            branch=-np.sign(np.arctan2(b, a)),  # q = phi + branch * acos(...) = 0 at phi's own size
            centre0=centre0,
        )

    @property
    def link_lengths(self) -> np.ndarray:
        """(3, 2) straight lengths (m) actuated joint -> elbow and elbow -> spherical joint, per leg."""
        legs = self.legs
        elbow = legs.axis_point + legs.elbow_distance[:, None] * legs.v0
        joint = legs.centre0 + legs.ring
        return np.stack(
            [np.linalg.norm(elbow - legs.actuator, axis=-1), np.linalg.norm(joint - elbow, axis=-1)], -1
        )

    @cached_property
    def seed_matrix(self) -> np.ndarray:
        """(3, 3) inverse of d(actuators)/d(angles) at the zero pose: `forward`'s linear first guess."""
        return np.linalg.inv(_jacobian(self, np.zeros((1, 3)))[0])


def _passive_axis(u: np.ndarray, w: np.ndarray, arc1: float, arc2: float, side: float) -> np.ndarray:
    """(3, 3) unit passive axes v at angle arc1 from the actuated axes u and arc2 from the joint directions w.

    v = a u + b w + c n with n = unit(u x w): the two dot products fix a and b (a 2x2 system), unit
    length fixes |c|, and `side` picks which of the two cones' intersections.
    """
    k = np.sum(u * w, -1)
    ca, cb = np.cos(arc1), np.cos(arc2)
    a = (ca - k * cb) / (1 - k**2)
    b = (cb - k * ca) / (1 - k**2)
    c2 = 1 - (a**2 + b**2 + 2 * a * b * k)
    if np.any(c2 <= 1e-6):
        raise ValueError("brace geometry: the link arcs cannot join the actuated axes to the joints")
    n = _unit(np.cross(u, w))
    return a[:, None] * u + b[:, None] * w + side * np.sqrt(c2)[:, None] * n


def load_geometry(path: Path | None = None) -> BraceGeometry:
    """Read a brace geometry YAML (default: the shipped `brace.yaml`); degrees in the file, radians out."""
    path = path or DEFAULT_GEOMETRY
    raw = yaml.safe_load(path.read_text())
    if not isinstance(raw, dict):
        raise ValueError(f"{path}: expected a mapping of geometry fields")
    known = {f.name for f in fields(BraceGeometry)}
    unknown = sorted(set(raw) - known)
    missing = sorted(known - set(raw))
    if unknown or missing:
        raise ValueError(f"{path}: unknown fields {unknown}, missing fields {missing}")
    try:
        values = {k: tuple(float(x) for x in v) if isinstance(v, list) else float(v) for k, v in raw.items()}
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{path}: every field must be a number or a list of numbers ({exc})") from exc
    for k in ("shoulder_angles", "head_angles"):
        values[k] = tuple(np.radians(values[k]).tolist())
    for k in ("link1_arc", "link2_arc"):
        values[k] = float(np.radians(values[k]))
    return BraceGeometry(**values)  # type: ignore[arg-type]


# ---- Inverse and forward kinematics --------------------------------------------------------------


def _wrap(x: np.ndarray) -> np.ndarray:
    """Angles to (-pi, pi]."""
    return np.pi - np.mod(np.pi - x, 2 * np.pi)


def head_centre(g: BraceGeometry, angles: np.ndarray, *, matrix: np.ndarray | None = None) -> np.ndarray:
    """(..., 3) head angles -> (..., 3) head ring centre in the brace frame (m); NaN where unreachable.

    The three-sphere intersection |p - S_i| = rho_i with S_i = O_i - R c_i (trilateration in the
    frame of the S_i), taking the root on the head's side of their plane.
    """
    legs = g.legs
    r = head_matrix(angles) if matrix is None else matrix
    s = legs.axis_point - np.einsum("...ij,kj->...ki", r, legs.ring)  # (..., 3 legs, 3)
    s1, s2, s3 = s[..., 0, :], s[..., 1, :], s[..., 2, :]
    e_x = s2 - s1
    d = np.linalg.norm(e_x, axis=-1)
    e_x = e_x / d[..., None]
    i = np.sum(e_x * (s3 - s1), -1)
    e_y = s3 - s1 - i[..., None] * e_x
    j = np.linalg.norm(e_y, axis=-1)
    e_y = e_y / j[..., None]
    e_z = np.cross(e_x, e_y)
    r1, r2, r3 = legs.rho
    x = (r1**2 - r2**2 + d**2) / (2 * d)
    y = (r1**2 - r3**2 + i**2 + j**2) / (2 * j) - i / j * x
    with np.errstate(invalid="ignore"):
        z = np.sqrt(r1**2 - x**2 - y**2)  # NaN: the spheres miss each other (unreachable)
    side = np.sign(np.sum(e_z * r[..., :, 1], -1))  # head up: the ring sits above the S_i
    return s1 + x[..., None] * e_x + y[..., None] * e_y + (side * z)[..., None] * e_z


def _joints(g: BraceGeometry, angles: np.ndarray) -> np.ndarray:
    """(..., 3) head angles -> (..., 3 legs, 3) spherical joint positions C_i, brace frame."""
    r = head_matrix(angles)
    return head_centre(g, angles, matrix=r)[..., None, :] + np.einsum("...ij,kj->...ki", r, g.legs.ring)


def inverse(g: BraceGeometry, angles: np.ndarray) -> np.ndarray:
    """Inverse kinematics, closed form: (..., 3) head angles -> (..., 3) actuator angles (rad).

    Per leg, v(q) . w = cos alpha with v(q) = v0 cos q + (u x v0) sin q + u (u . v0)(1 - cos q)
    (Rodrigues) is A cos q + B sin q + C = 0, so q = atan2(B, A) + branch * acos(-C / hypot(A, B)).
    NaN where the pose is out of the mechanism's reach.
    """
    a = np.asarray(angles, dtype=np.float64)
    assert a.shape[-1] == 3, f"expected (..., 3), got {a.shape}"
    legs = g.legs
    w = _unit(_joints(g, a) - legs.axis_point)  # (..., 3 legs, 3)
    uw = np.sum(legs.u * w, -1)
    big_a = np.sum(legs.v0 * w, -1) - legs.u_dot_v0 * uw
    big_b = np.sum(legs.u_x_v0 * w, -1)
    big_c = legs.u_dot_v0 * uw - legs.cos_alpha
    with np.errstate(invalid="ignore"):
        q = np.arctan2(big_b, big_a) + legs.branch * np.arccos(-big_c / np.hypot(big_a, big_b))
    return _wrap(q)


def _jacobian(g: BraceGeometry, angles: np.ndarray) -> np.ndarray:
    """(N, 3) head angles -> (N, 3, 3) d(actuators)/d(angles) by central differences (one batched call)."""
    n = len(angles)
    steps = np.concatenate([np.eye(3), -np.eye(3)]) * _FD_STEP  # (6, 3)
    q = inverse(g, angles[:, None, :] + steps)  # (N, 6, 3)
    return np.swapaxes(_wrap(q[:, :3] - q[:, 3:]) / (2 * _FD_STEP), 1, 2).reshape(n, 3, 3)


def forward(
    g: BraceGeometry,
    q: np.ndarray,
    guess: np.ndarray | None = None,
    *,
    tol: float = 1e-11,
    max_iter: int = 40,
) -> np.ndarray:
    """Exact forward kinematics: (..., 3) actuator angles -> (..., 3) head angles (rad).

    Damped Newton on inverse(angles) = q from `guess` (default: the zero pose's linear map), with the
    step halved until the residual falls (or the pose is reachable). Converged rows have every
    actuator residual below `tol` rad; rows that do not converge (actuator angles the mechanism
    cannot take) come back NaN.
    """
    q = np.asarray(q, dtype=np.float64)
    assert q.shape[-1] == 3, f"expected (..., 3), got {q.shape}"
    target = q.reshape(-1, 3)
    if guess is None:
        a = target @ g.seed_matrix.T
    else:
        a = np.broadcast_to(np.asarray(guess, dtype=np.float64), q.shape).reshape(-1, 3).copy()
    res = _wrap(inverse(g, a) - target)
    err = np.max(np.abs(res), axis=-1)  # NaN where the guess is unreachable: such rows never converge
    for _ in range(max_iter):
        todo = np.flatnonzero(err > tol)
        if len(todo) == 0:
            break
        step = np.linalg.solve(_jacobian(g, a[todo]), res[todo][..., None])[..., 0]
        scale = np.ones(len(todo))
        halving = np.arange(len(todo))  # positions in `todo` still looking for a smaller residual
        for _halving in range(12):  # backtrack until the residual falls, per row
            rows = todo[halving]
            cand = a[rows] - scale[halving, None] * step[halving]
            cand_res = _wrap(inverse(g, cand) - target[rows])
            cand_err = np.max(np.abs(cand_res), axis=-1)
            better = cand_err < err[rows]  # False for NaN: an unreachable trial pose
            a[rows[better]], res[rows[better]], err[rows[better]] = (
                cand[better],
                cand_res[better],
                cand_err[better],
            )
            halving = halving[~better]
            if len(halving) == 0:
                break
            scale[halving] *= 0.5
        err[todo[halving]] = np.nan  # no descent along the Newton direction: give the row up
    out = np.where((err <= tol)[:, None], a, np.nan)
    return out.reshape(q.shape)


def joint_points(g: BraceGeometry, q: np.ndarray, angles: np.ndarray) -> dict[str, np.ndarray]:
    """World-frame points (m) for drawing one brace pose; `q` (3,) and `angles` (3,) must agree.

    Returns "shoulder" (3, 3) actuated joints, "elbow" (3, 3) passive joints, "head" (3, 3)
    spherical joints, "shoulder_centre" (3,) and "head_centre" (3,).
    """
    q = np.asarray(q, dtype=np.float64)
    angles = np.asarray(angles, dtype=np.float64)
    assert q.shape == (3,) and angles.shape == (3,), f"expected (3,) and (3,), got {q.shape}, {angles.shape}"
    legs = g.legs
    origin = np.asarray(g.origin)
    c, s = np.cos(q)[:, None], np.sin(q)[:, None]
    v = legs.v0 * c + legs.u_x_v0 * s + legs.u * (legs.u_dot_v0[:, None] * (1 - c))  # Rodrigues, per leg
    elbow = legs.axis_point + legs.elbow_distance[:, None] * v
    return {
        "shoulder": legs.actuator + origin,
        "elbow": elbow + origin,
        "head": _joints(g, angles) + origin,
        "shoulder_centre": origin.copy(),
        "head_centre": head_centre(g, angles) + origin,
    }
