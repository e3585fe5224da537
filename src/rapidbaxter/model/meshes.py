"""Convert the URDF's COLLADA meshes once into STL files that MuJoCo can load.

The converted files live in the user cache directory (never in site-packages), keyed
by the SHA-256 of the source file and of the conversion settings, so a new
``example-robot-data`` release or a new setting converts again and nothing stale is
reused. Visual meshes are decimated: MuJoCo renders in software here and its cost
grows with the triangle count (the pedestal alone has 75 000 triangles).
"""

from __future__ import annotations

import hashlib
import logging
import os
import tempfile
from pathlib import Path

import platformdirs
import trimesh

log = logging.getLogger(__name__)

CONVERSION_VERSION = 2
# A visual mesh keeps at most this many triangles (looked at: 6000 keeps the silhouettes).
MAX_VISUAL_FACES = 6000


def cache_dir() -> Path:
    """``$RAPIDBAXTER_CACHE`` or the platform's user cache directory."""
    root = os.environ.get("RAPIDBAXTER_CACHE") or platformdirs.user_cache_dir("rapidbaxter")
    return Path(root) / "meshes"


def converted_mesh(source: Path, *, decimate: bool) -> Path:
    """Path of the STL converted from ``source`` (converting it on first use)."""
    data = source.read_bytes()
    key = hashlib.sha256(data)
    key.update(f"v{CONVERSION_VERSION}:{decimate}:{MAX_VISUAL_FACES}".encode())
    out = cache_dir() / f"{source.stem}-{key.hexdigest()[:16]}.stl"
    if out.is_file():
        return out
    mesh = trimesh.load(source, force="mesh")
    assert isinstance(mesh, trimesh.Trimesh)  # force='mesh' guarantees it
    # COLLADA splits faces at every normal seam; weld them first or decimation tears
    # the surface into confetti (the torso lost 93 % of its area unwelded).
    mesh.merge_vertices()
    if decimate and len(mesh.faces) > MAX_VISUAL_FACES:
        mesh = mesh.simplify_quadric_decimation(face_count=MAX_VISUAL_FACES)
    out.parent.mkdir(parents=True, exist_ok=True)
    # Write to a temporary file and rename, so a concurrent or killed run never leaves
    # a half-written mesh in the cache.
    with tempfile.NamedTemporaryFile(dir=out.parent, suffix=".stl", delete=False) as tmp:
        mesh.export(tmp.name, file_type="stl")
    os.replace(tmp.name, out)
    log.info("converted %s -> %s (%d faces)", source.name, out.name, len(mesh.faces))
    return out
