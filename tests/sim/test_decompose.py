import numpy as np
import pytest

from pipeline.sim.mjcf import compile_scene, object_shape, scene_xml
from schemas.sim import SceneParams

pytest.importorskip("coacd")


def l_prism() -> tuple[np.ndarray, np.ndarray]:
    """A closed L-shaped prism, 0.2 m across, 0.1 m high: volume 0.003 m^3, its hull's 0.0035."""
    outline = np.array([(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)], dtype=float) * 0.1
    bottom = np.c_[outline[:, 0], np.zeros(6), outline[:, 1]]
    vertices = np.vstack([bottom, bottom + [0, 0.1, 0]])
    fan = [(3, 4, 5), (3, 5, 0), (3, 0, 1), (3, 1, 2)]  # from the reflex corner: inside the L
    faces = [(a, c, b) for a, b, c in fan] + [(a + 6, b + 6, c + 6) for a, b, c in fan]
    for i in range(6):
        j = (i + 1) % 6
        faces += [(i, j, j + 6), (i, j + 6, i + 6)]
    return vertices, np.array(faces)


def test_coacd_parts_follow_the_concave_shape(scene):
    vertices, faces = l_prism()
    vertices = vertices - vertices.mean(0)
    params = SceneParams(collision="coacd")
    shape = object_shape("l", vertices, faces, params)
    hull = object_shape("l", vertices, faces, SceneParams())
    assert len(shape.parts) >= 2 and len(hull.parts) == 1
    assert hull.mass == pytest.approx(500 * 0.0035, rel=1e-6)
    assert shape.mass == pytest.approx(500 * 0.003, rel=0.1)  # the L's own volume, not its hull's
    model = compile_scene(scene_xml(scene.skeleton, shape, params), "synthetic/l")
    assert model.body("object").geomnum[0] == len(shape.parts)
