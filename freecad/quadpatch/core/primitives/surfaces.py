"""The five analytic surface kinds: their parameters, distances and normals (numpy only).

Why one module: the fits, the region growing and the CAD writer all need the
same three things of a primitive -- how far a point is from it, which way its
normal points there, and one canonical way to hold its parameters -- and they
must agree exactly, or a region accepted by the segmentation would fail when
its face is built.

A primitive is held as :class:`Primitive`: ``kind`` and up to four numbers
beside an origin and an axis (all float64):

=========  ==================  ==============  =========================
kind       origin (3,)         axis (3,) unit  numbers
=========  ==================  ==============  =========================
plane      a point on it       its normal      --
cylinder   a point on the axis axis direction  radius
cone       the apex            axis, pointing  half_angle (radians,
                               into the region 0 < a < pi/2)
sphere     the centre          (unused, z)     radius
torus      the centre          axis            radius (major), minor
=========  ==================  ==============  =========================
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

KINDS = ("plane", "cylinder", "cone", "sphere", "torus")
#: Degrees of freedom of each kind: how many points pin one down (over-determination needs more).
FREEDOM = {"plane": 3, "cylinder": 5, "cone": 6, "sphere": 4, "torus": 7}


@dataclass(frozen=True)
class Primitive:
    """One analytic surface (see the module table for what each field means per kind)."""

    kind: str
    origin: np.ndarray = field(repr=False)
    axis: np.ndarray = field(repr=False)
    radius: float = 0.0
    minor: float = 0.0
    half_angle: float = 0.0

    def distance(self, P) -> np.ndarray:
        """Signed distances (n,) of points P (n, 3) from the surface (positive outside / along the normal)."""
        return distance(self, P)

    def normal(self, P) -> np.ndarray:
        """Unit normals (n, 3) of the surface at the points of it nearest P (n, 3)."""
        return normal(self, P)

    def describe(self) -> dict:
        """Plain numbers for a JSON report."""
        d = {"kind": self.kind, "origin": [float(x) for x in self.origin], "axis": [float(x) for x in self.axis]}
        if self.kind in ("cylinder", "sphere", "torus"):
            d["radius"] = float(self.radius)
        if self.kind == "torus":
            d["minor"] = float(self.minor)
        if self.kind == "cone":
            d["half_angle"] = float(self.half_angle)
        return d


def unit(v) -> np.ndarray:
    """v (..., 3) scaled to unit length (zero rows stay zero)."""
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def meridian(prim: Primitive, P) -> tuple:
    """(rho, h, radial): distance from the axis (n,), height along it (n,), unit radial directions (n, 3)."""
    w = np.asarray(P, dtype=np.float64) - prim.origin
    h = w @ prim.axis
    radial = w - h[:, None] * prim.axis
    rho = np.linalg.norm(radial, axis=1)
    return rho, h, unit(radial)


def distance(prim: Primitive, P) -> np.ndarray:
    """Signed distance (n,) of P (n, 3) from ``prim``: exact for every kind (the cone's one nappe)."""
    P = np.asarray(P, dtype=np.float64)
    if prim.kind == "plane":
        return (P - prim.origin) @ prim.axis
    if prim.kind == "sphere":
        return np.linalg.norm(P - prim.origin, axis=1) - prim.radius
    rho, h, _ = meridian(prim, P)
    if prim.kind == "cylinder":
        return rho - prim.radius
    if prim.kind == "cone":
        c, s = np.cos(prim.half_angle), np.sin(prim.half_angle)
        along = rho * s + h * c                      # position along the generator
        d = rho * c - h * s
        return np.where(along >= 0, d, -np.hypot(rho, h))   # beyond the apex: distance to it
    if prim.kind == "torus":
        return np.hypot(rho - prim.radius, h) - prim.minor
    raise ValueError(f"unknown primitive kind {prim.kind!r}")


def normal(prim: Primitive, P) -> np.ndarray:
    """Unit outward normals (n, 3) of ``prim`` at the feet of P (n, 3) (the gradient of :func:`distance`)."""
    P = np.asarray(P, dtype=np.float64)
    if prim.kind == "plane":
        return np.broadcast_to(prim.axis, P.shape).copy()
    if prim.kind == "sphere":
        return unit(P - prim.origin)
    rho, h, radial = meridian(prim, P)
    if prim.kind == "cylinder":
        return radial
    if prim.kind == "cone":
        c, s = np.cos(prim.half_angle), np.sin(prim.half_angle)
        return unit(c * radial - s * prim.axis)
    return unit((rho - prim.radius)[:, None] * radial + h[:, None] * prim.axis)


def transformed(prim: Primitive, centre, scale) -> Primitive:
    """``prim`` fitted in coordinates (x - centre) / scale, given back in the original coordinates."""
    return Primitive(prim.kind, np.asarray(prim.origin) * scale + centre, prim.axis,
                     prim.radius * scale, prim.minor * scale, prim.half_angle)
