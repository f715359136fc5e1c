"""Contact surfaces from real geometry (``clamber surfaces``, issue 14)."""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import trimesh

    from clamber.model.types import Environment


def scene_mesh(environment: "Environment") -> "trimesh.Trimesh":
    """The surfaces of ``environment`` as one triangle mesh (fans, faces CCW seen from the contact side)."""
    import trimesh

    vertices, faces = [], []
    for surface in environment.surfaces:
        base = sum(len(v) for v in vertices)
        vertices.append(surface.vertices)
        faces.extend([base, base + k, base + k + 1] for k in range(1, len(surface.vertices) - 1))
    return trimesh.Trimesh(np.concatenate(vertices), np.asarray(faces), process=False)


__all__ = ["scene_mesh"]
