"""decompose(): the three stages of the paper glued together (placeholder)."""
from .model import Decomposition, MeshError, Params


def decompose(vertices, triangles, params=None, progress=None, **overrides) -> Decomposition:
    raise NotImplementedError
