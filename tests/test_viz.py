import numpy as np
import pytest

import humanlike
from humanlike.exceptions import InvalidInputError
from humanlike.viz import Viewer


def test_disabled_viewer_is_a_no_op(tmp_path):
    arm = humanlike.load_robot("kuka_lwr4")
    v = Viewer(arm, enabled=False)
    v.show(np.zeros(7))
    v.animate(np.zeros((3, 7)), 0.1)
    assert v.export_html(tmp_path / "x.html") is None
    assert not (tmp_path / "x.html").exists()
    with pytest.raises(InvalidInputError, match=r"shape \(T, 7\)"):
        v.animate(np.zeros((3, 6)), 0.1)


@pytest.mark.parametrize("name", ["kuka_lwr4", "human_right_arm"])
def test_headless_scene_exports_self_contained_html(name, tmp_path):
    arm = humanlike.load_robot(name)
    q = np.array([0.3, 0.6, 0.2, 1.2, 0.1, 0.4, 0.0])
    with Viewer(arm) as v:
        v.show_swivel(q)
        v.show_frame("target", arm.fk(q))
        v.animate(np.linspace(q, q + 0.2, 5), 0.1)
        path = v.export_html(tmp_path / "scene.html")
    html = path.read_text()
    assert html.lstrip().lower().startswith("<!doctype html") or "<html" in html[:200].lower()
    assert "animation" in html  # the animation travels with the export
    assert "http://" not in html.split("<script")[0]  # no external page resources before scripts
