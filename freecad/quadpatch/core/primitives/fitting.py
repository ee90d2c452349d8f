"""Least-squares fits of the five primitive kinds to points and normals (numpy only).

Each fit starts from a closed-form guess and is then polished by a
Levenberg-Marquardt descent (analytic derivatives) on the true (geometric) distances of the points,
so that a mesh sampled exactly from a surface gives that surface back to the
precision of its coordinates:

* plane: the points' centroid and their direction of least spread;
* sphere: the algebraic fit |p|^2 = 2 c.p + k (linear);
* cylinder: the axis is the direction the triangle normals are all
  perpendicular to (least eigenvector of sum n n^T), then a circle fit of the
  points projected along it;
* cone: the normals' tips lie on a circle of the unit sphere whose normal is
  the axis; the apex is the point nearest to all tangent planes;
* torus: every normal line meets the axis, so the axis is the null vector of
  the Pluecker coordinates of the normal lines (a linear line complex), then
  a circle fit in the meridian half-plane gives the major and minor radii.

Every fit works in coordinates centred on the points and scaled to unit size
(conditioning), and returns a :class:`~.surfaces.Primitive` in the caller's
coordinates, or None where the data cannot be that kind at all.
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from .surfaces import Primitive, transformed, unit


def _frame(P):
    """(centre (3,), scale) that map P (n, 3) into the unit box around the origin."""
    centre = P.mean(axis=0)
    scale = float(np.abs(P - centre).max())
    return centre, (scale if scale > 0 else 1.0)


def _circle2d(Q) -> Optional[tuple]:
    """Algebraic circle fit of Q (n, 2): (centre (2,), radius) or None."""
    A = np.column_stack([2 * Q, np.ones(len(Q))])
    b = (Q * Q).sum(axis=1)
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    r2 = sol[2] + sol[:2] @ sol[:2]
    return (sol[:2], float(np.sqrt(r2))) if r2 > 0 and np.isfinite(r2) else None


def _perpendicular(a) -> np.ndarray:
    """Some unit vector perpendicular to the unit vector a (3,)."""
    e = np.eye(3)[int(np.argmin(np.abs(a)))]
    return unit(np.cross(a, e))


def _basis(a):
    """(e1, e2): unit vectors (3,) with (e1, e2, a) right-handed orthonormal (a (3,) unit); plain
    arithmetic, as this runs inside every descent step."""
    x, y, z = float(a[0]), float(a[1]), float(a[2])
    if abs(x) <= abs(y) and abs(x) <= abs(z):
        e1 = (0.0, z, -y)
    elif abs(y) <= abs(z):
        e1 = (-z, 0.0, x)
    else:
        e1 = (y, -x, 0.0)
    n = (e1[0] ** 2 + e1[1] ** 2 + e1[2] ** 2) ** 0.5
    e1 = (e1[0] / n, e1[1] / n, e1[2] / n)
    e2 = (y * e1[2] - z * e1[1], z * e1[0] - x * e1[2], x * e1[1] - y * e1[0])
    return np.array(e1), np.array(e2)


def _unit3(v) -> np.ndarray:
    return v / float(np.sqrt(v @ v))


def _residual_jacobian(prim: Primitive, P, jacobian: bool = True):
    """(r (n,), J (n, p) or None): distances of P (n, 3) from prim and their derivatives in the local
    parameters of :func:`_step` (analytic; the axis moves in the plane normal to it)."""
    n = len(P)
    if prim.kind == "sphere":
        w = P - prim.origin
        dist = np.sqrt(np.einsum("ij,ij->i", w, w))
        if not jacobian:
            return dist - prim.radius, None
        J = np.empty((n, 4))
        J[:, :3] = -w / np.maximum(dist, 1e-300)[:, None]
        J[:, 3] = -1.0
        return dist - prim.radius, J
    a = prim.axis
    w = P - prim.origin
    h = w @ a
    rv = w - h[:, None] * a
    rho = np.sqrt(np.einsum("ij,ij->i", rv, rv))
    if prim.kind == "cylinder":
        r = rho - prim.radius
    elif prim.kind == "cone":
        c, s = np.cos(prim.half_angle), np.sin(prim.half_angle)
        r = rho * c - h * s
    else:
        dr = rho - prim.radius
        q = np.maximum(np.sqrt(dr * dr + h * h), 1e-300)
        r = q - prim.minor
    if not jacobian:
        return r, None
    e1, e2 = _basis(a)
    u = rv / np.maximum(rho, 1e-300)[:, None]
    ue = u @ np.stack([e1, e2], axis=1)                    # (n, 2): u . e_i
    if prim.kind == "cylinder":
        J = np.empty((n, 5))
        J[:, :2] = -ue
        J[:, 2:4] = -h[:, None] * ue
        J[:, 4] = -1.0
        return r, J
    J = np.empty((n, 6 if prim.kind == "cone" else 7))
    if prim.kind == "cone":
        J[:, :3] = -c * u + s * a
        J[:, 3:5] = -(c * h + s * rho)[:, None] * ue
        J[:, 5] = -rho * s - h * c
        return r, J
    J[:, :3] = -(dr[:, None] * u + h[:, None] * a) / q[:, None]
    J[:, 3:5] = (h * prim.radius / q)[:, None] * ue
    J[:, 5] = -dr / q
    J[:, 6] = -1.0
    return r, J


def _step(prim: Primitive, delta) -> Primitive:
    """prim moved by the local parameter step delta (p,) of :func:`_residual_jacobian`."""
    if prim.kind == "sphere":
        return Primitive("sphere", prim.origin + delta[:3], prim.axis, radius=float(prim.radius + delta[3]))
    a = prim.axis
    e1, e2 = _basis(a)
    if prim.kind == "cylinder":
        return Primitive("cylinder", prim.origin + delta[0] * e1 + delta[1] * e2,
                         _unit3(a + delta[2] * e1 + delta[3] * e2), radius=float(prim.radius + delta[4]))
    axis = _unit3(a + delta[3] * e1 + delta[4] * e2)
    if prim.kind == "cone":
        return Primitive("cone", prim.origin + delta[:3], axis, half_angle=float(prim.half_angle + delta[5]))
    return Primitive("torus", prim.origin + delta[:3], axis, radius=float(prim.radius + delta[5]),
                     minor=float(prim.minor + delta[6]))


def refine(prim: Primitive, P, iterations: int = 30, give_up: float = np.inf) -> Primitive:
    """``prim`` moved to the least-squares minimum of the distances of P (n, 3) (Levenberg-Marquardt
    with analytic derivatives); after a few steps it stops early where the rms distance is still over
    give_up (the caller only wants to know whether the points fit within far less).

    P must already be in unit-scale coordinates (the fits call this inside their frame).
    """
    if prim.kind == "plane":
        return prim
    r, J = _residual_jacobian(prim, P)
    cost = r @ r
    lam = 1e-3
    limit = give_up * give_up * len(P)
    for step in range(iterations):
        if step >= 3 and cost > limit:
            break
        JTJ, JTr = J.T @ J, J.T @ r
        damp = np.diag(np.diag(JTJ)) + 1e-12 * np.eye(len(JTr))
        improved = done = False
        for _ in range(8):
            try:
                delta = np.linalg.solve(JTJ + lam * damp, -JTr)
            except np.linalg.LinAlgError:
                return prim
            trial = _step(prim, delta)
            r_new, _ = _residual_jacobian(trial, P, jacobian=False)
            c_new = r_new @ r_new
            if np.isfinite(c_new) and c_new < cost:
                done = cost - c_new <= 1e-10 * cost + 1e-30
                r, J = _residual_jacobian(trial, P)
                prim, cost, lam, improved = trial, c_new, max(lam / 10, 1e-12), True
                break
            lam *= 10
        if not improved or done:
            break
    return prim


def fit_plane(P) -> Primitive:
    """The least-squares plane of P (n >= 3, 3)."""
    centre = P.mean(axis=0)
    _, _, vt = np.linalg.svd(P - centre, full_matrices=False)
    return Primitive("plane", centre, unit(vt[-1]))


def fit_sphere(P, N=None, C=None, give_up: float = np.inf) -> Optional[Primitive]:
    """The sphere nearest P (n >= 5, 3); N, C unused (the same signature as the other fits)."""
    centre, scale = _frame(P)
    Q = (P - centre) / scale
    A = np.column_stack([2 * Q, np.ones(len(Q))])
    sol, *_ = np.linalg.lstsq(A, (Q * Q).sum(axis=1), rcond=None)
    r2 = sol[3] + sol[:3] @ sol[:3]
    if not (r2 > 0 and np.isfinite(r2)) or r2 > 1e6:
        return None
    start = Primitive("sphere", sol[:3], np.array([0.0, 0.0, 1.0]), radius=float(np.sqrt(r2)))
    prim = refine(start, Q, give_up=give_up / scale)
    return transformed(prim, centre, scale)


def fit_cylinder(P, N, C=None, give_up: float = np.inf) -> Optional[Primitive]:
    """The cylinder nearest P (n, 3) whose axis is perpendicular to the normals N (m, 3)."""
    centre, scale = _frame(P)
    Q = (P - centre) / scale
    w, vecs = np.linalg.eigh(N.T @ N)
    a = vecs[:, 0]
    if w[1] <= 1e-9 * w[2]:               # normals all parallel: a plane, not a cylinder
        return None
    x = _perpendicular(a)
    y = np.cross(a, x)
    circle = _circle2d(np.column_stack([Q @ x, Q @ y]))
    if circle is None or circle[1] > 1e3:
        return None
    (cx, cy), radius = circle
    prim = refine(Primitive("cylinder", cx * x + cy * y, a, radius=radius), Q, give_up=give_up / scale)
    if not prim.radius > 0:
        return None
    return transformed(prim, centre, scale)


def fit_cone(P, N, C, give_up: float = np.inf) -> Optional[Primitive]:
    """The cone nearest P (n, 3) from triangle normals N (m, 3) at centroids C (m, 3)."""
    centre, scale = _frame(P)
    Q = (P - centre) / scale
    tips = N - N.mean(axis=0)
    w, vecs = np.linalg.eigh(tips.T @ tips)
    a = vecs[:, 0]
    if w[1] <= 1e-12:
        return None
    K = np.einsum("mi,mj->ij", N, N)
    Cq = (C - centre) / scale
    rhs = np.einsum("mi,mj,mj->i", N, N, Cq)
    try:
        apex = np.linalg.solve(K, rhs)
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(apex)) or np.abs(apex).max() > 1e3:
        return None
    h = (Q - apex) @ a
    if h.mean() < 0:
        a, h = -a, -h
    rho = np.linalg.norm((Q - apex) - h[:, None] * a, axis=1)
    half = float(np.arctan2(rho, h).mean())
    if not 1e-3 < half < np.pi / 2 - 1e-3:
        return None
    prim = refine(Primitive("cone", apex, a, half_angle=half), Q, give_up=give_up / scale)
    if not 0 < prim.half_angle < np.pi / 2:
        return None
    return transformed(prim, centre, scale)


def fit_torus(P, N, C, give_up: float = np.inf) -> Optional[Primitive]:
    """The torus nearest P (n, 3) from triangle normals N (m, 3) at centroids C (m, 3)."""
    centre, scale = _frame(P)
    Q = (P - centre) / scale
    Cq = (C - centre) / scale
    rows = np.column_stack([np.cross(Cq, N), N])          # (moment, direction) of each normal line
    _, sv, vt = np.linalg.svd(rows, full_matrices=False)
    x = vt[-1]
    a_len = np.linalg.norm(x[:3])
    if a_len < 1e-9:
        return None
    a, moment = x[:3] / a_len, x[3:] / a_len
    foot = np.cross(a, moment)                             # point of the axis nearest the origin
    h = (Q - foot) @ a
    rho = np.linalg.norm((Q - foot) - h[:, None] * a, axis=1)
    circle = _circle2d(np.column_stack([rho, h]))
    if circle is None:
        return None
    (R, h0), r = circle
    if not (0 < r < R < 1e3):
        return None
    prim = refine(Primitive("torus", foot + h0 * a, a, radius=float(R), minor=float(r)), Q, give_up=give_up / scale)
    if not 0 < prim.minor < prim.radius:
        return None
    return transformed(prim, centre, scale)


def refit(prim: Primitive, P, iterations: int = 8, give_up: float = np.inf) -> Primitive:
    """``prim`` polished on the points P (n, 3) from where it is (a warm start: a few LM steps)."""
    if prim.kind == "plane":
        return fit_plane(P)
    centre, scale = _frame(P)
    local = Primitive(prim.kind, (prim.origin - centre) / scale, prim.axis, prim.radius / scale,
                      prim.minor / scale, prim.half_angle)
    return transformed(refine(local, (P - centre) / scale, iterations, give_up / scale), centre, scale)


FITS = {"cylinder": fit_cylinder, "cone": fit_cone, "sphere": fit_sphere, "torus": fit_torus}
