"""The §3.3 measures (plugins/methods/mag_gripper_grasp/measures.py) on constructed vertex sets with known answers."""

import numpy as np
import pytest

from softlab_plugins.methods.mag_gripper_grasp import measures as ms


def grid(n: int, spacing: float):
    """A flat n x n grid about the origin: (vertices, faces), two triangles per square."""
    c = (np.arange(n) - (n - 1) / 2) * spacing
    v = np.array([[x, y, 0.0] for y in c for x in c])
    faces = []
    for j in range(n - 1):
        for i in range(n - 1):
            a, b, cc, d = j * n + i, j * n + i + 1, (j + 1) * n + i + 1, (j + 1) * n + i
            faces += [(a, b, cc), (a, cc, d)]
    return v, np.array(faces)


def test_the_surface_below_a_point_and_its_material_point():
    rest, f = grid(5, 0.05)
    v = rest + (0.03, 0.0, 0.01)  # the cloth slid 3 cm along x and lifted 1 cm
    z, k, bary = ms.surface_below(v, f, (0.02, -0.01))
    assert z == pytest.approx(0.01)
    assert ms.material_point(rest, f, k, bary)[:2] == pytest.approx([-0.01, -0.01])  # where it was laid flat
    assert ms.surface_below(v, f, (0.5, 0.0)) is None  # off the cloth


def test_a_tent_is_interpolated_along_its_slopes():
    rest, f = grid(5, 0.05)
    v = rest.copy()
    v[12, 2] = 0.02  # the centre vertex raised 2 cm: a tent (the plate pulled to the face)
    z, _, _ = ms.surface_below(v, f, (0.025, 0.0))  # halfway to the next vertex along x
    assert z == pytest.approx(0.01)
    z0, _, _ = ms.surface_below(v, f, (0.0, 0.0))
    assert z0 == pytest.approx(0.02)


def test_a_tip_marks_the_fabric_only_within_its_thickness():
    rest, f = grid(5, 0.05)
    v = rest + (0.0, 0.0, 0.002)
    assert ms.touch_mark(v, f, rest, (0.04, 0.0, 0.0055), half_thickness=0.0005, tol=0.001) is None  # 2.5 mm over
    mark = ms.touch_mark(v, f, rest, (0.04, 0.01, 0.003), half_thickness=0.0005, tol=0.001)
    assert mark[:2] == pytest.approx([0.04, 0.01])


def test_jaw_mark_distance_and_the_fabric_caught_between_them():
    rest, _ = grid(5, 0.05)  # a 20 cm square
    assert ms.jaw_mark_distance((-0.04, 0.0), (0.05, 0.0)) == pytest.approx(0.09)
    assert ms.fabric_caught((-0.04, 0.0), (0.04, 0.0), 0.03, rest) == pytest.approx(0.08 * 0.03)
    # a strip running off the garment's edge (x = 0.1) counts only what lies on it
    assert ms.fabric_caught((0.05, 0.0), (0.15, 0.0), 0.03, rest) == pytest.approx(0.05 * 0.03, rel=0.01)
    assert ms.fabric_caught((0.0, 0.0), (0.0, 0.0), 0.03, rest) == 0.0


@pytest.mark.parametrize("angle", [30.0, 90.0])
def test_wrinkle_of_a_flat_and_of_a_folded_cloth(angle):
    rest, f = grid(3, 0.05)
    assert ms.wrinkle(rest, f, rest) == pytest.approx(0.0, abs=1e-9)
    a = np.radians(angle)
    v = rest.copy()
    right = v[:, 0] > 1e-9
    x = v[right, 0]
    v[right, 0], v[right, 2] = x * np.cos(a), x * np.sin(a)  # folded along x = 0 by the angle
    # interior edges: 4 diagonals (s√2) + 2 + 2 inner edges (s); only the two on the fold line bend
    expected = angle * 2 / (4 * np.sqrt(2) + 4)
    assert ms.wrinkle(v, f, rest) == pytest.approx(expected, rel=1e-6)


def test_mark_spread_of_face_prints_on_a_plate():
    r = 0.010  # the face's radius
    assert ms.mark_spread([(0.0, 0.0)], r, 0.010) == pytest.approx(0.010 * np.sqrt(2), abs=1e-5)  # the whole plate
    assert ms.mark_spread([(0.0, 0.0)], r, 0.030) == pytest.approx(0.020, abs=1e-5)  # the whole disc
    assert ms.mark_spread([(-0.003, 0.0), (0.003, 0.0)], r, 0.040) == pytest.approx(0.026, abs=1e-5)
    assert ms.mark_spread([(0.05, 0.0)], r, 0.010) == 0.0  # no print on the plate


def test_cloth_view_refuses_a_world_without_a_cloth_and_the_real_backend():
    from softlab.errors import SoftlabError
    from softlab_plugins.methods.mag_gripper_grasp.cloth_view import ClothView

    with pytest.raises(SoftlabError, match="needs a world with a cloth"):
        ClothView.build(None, "sim", world=object(), role="cloth")
    with pytest.raises(SoftlabError, match="no backend 'real'"):
        ClothView.build(None, "real", world=None, role="cloth")
