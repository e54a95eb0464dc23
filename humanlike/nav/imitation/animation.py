"""A self-contained HTML animation of episodes over the floor plan (no server, no downloads).

:func:`write_animation` draws, per episode, the world's solids that stop the robot (dark) and
those above it (table tops, light), the route's nodes, the goal, and animates the robot's disc
and heading along the recorded poses, with the trajectory drawn behind it. One ``<canvas>``
per episode, plain JavaScript, the data inlined as JSON: the file opens in any browser offline.
(The meshcat viewer of :mod:`humanlike.viz` draws robot arms; a top view tells more here.)
"""

from __future__ import annotations

import html
import json
from pathlib import Path
from typing import Any

from humanlike._io import atomic_write_text
from humanlike.nav.world import World

__all__ = ["episode_scene", "write_animation"]


def episode_scene(
    world: World,
    poses: list[list[float]],
    route: list[int],
    title: str,
    radius: float,
    height: float,
    dt: float,
) -> dict[str, Any]:
    """The JSON-ready scene of one episode for :func:`write_animation`."""
    solids = []
    for row in world.obstacles:
        kind, cx, cy, a, b, yaw, z0, z1 = (float(v) for v in row)
        solids.append(
            [
                int(kind),
                round(cx, 3),
                round(cy, 3),
                round(a, 3),
                round(b, 3),
                round(yaw, 3),
                int(z0 < height),
            ]
        )
    return {
        "title": title,
        "size": [float(world.size[0]), float(world.size[1])],
        "solids": solids,
        "route": [[float(v) for v in world.nodes[i]] for i in route],
        "poses": [[round(float(v), 3) for v in p] for p in poses],
        "radius": radius,
        "dt": dt,
    }


_JS = """
const scenes = JSON.parse(document.getElementById('data').textContent);
scenes.forEach((sc, k) => {
  const cv = document.getElementById('c' + k), g = cv.getContext('2d');
  const s = Math.min(cv.width / sc.size[0], cv.height / sc.size[1]);
  const X = x => x * s, Y = y => cv.height - y * s;
  function floor() {
    g.fillStyle = '#fff'; g.fillRect(0, 0, cv.width, cv.height);
    sc.solids.forEach(o => {
      g.fillStyle = o[6] ? '#444' : '#ccc';
      g.save(); g.translate(X(o[1]), Y(o[2])); g.rotate(-o[5]);
      if (o[0] === 0) g.fillRect(-o[3] * s, -o[4] * s, 2 * o[3] * s, 2 * o[4] * s);
      else { g.beginPath(); g.arc(0, 0, o[3] * s, 0, 2 * Math.PI); g.fill(); }
      g.restore();
    });
    g.fillStyle = '#2a7';
    sc.route.forEach((p, i) => { g.beginPath();
      g.arc(X(p[0]), Y(p[1]), (i === sc.route.length - 1 ? 0.6 : 0.12) * s, 0, 2 * Math.PI);
      g.globalAlpha = i === sc.route.length - 1 ? 0.3 : 1; g.fill(); g.globalAlpha = 1; });
  }
  let i = 0;
  function frame() {
    floor();
    g.strokeStyle = '#c33'; g.beginPath();
    sc.poses.slice(0, i + 1).forEach((p, j) =>
      j ? g.lineTo(X(p[0]), Y(p[1])) : g.moveTo(X(p[0]), Y(p[1])));
    g.stroke();
    const p = sc.poses[i];
    g.fillStyle = 'rgba(40,80,200,0.8)'; g.beginPath();
    g.arc(X(p[0]), Y(p[1]), sc.radius * s, 0, 2 * Math.PI); g.fill();
    g.strokeStyle = '#fff'; g.beginPath(); g.moveTo(X(p[0]), Y(p[1]));
    g.lineTo(X(p[0] + sc.radius * Math.cos(p[2])), Y(p[1] + sc.radius * Math.sin(p[2])));
    g.stroke();
    document.getElementById('t' + k).textContent = 't = ' + (i * sc.dt).toFixed(1) + ' s';
    i = (i + 1) % sc.poses.length;
    setTimeout(frame, i === 0 ? 1500 : 1000 * sc.dt / 2);
  }
  frame();
});
"""


def write_animation(scenes: list[dict[str, Any]], path: str | Path, title: str) -> Path:
    """Write the HTML animation of ``scenes`` (from :func:`episode_scene`) atomically.

    Played at twice the real speed; dark solids stop the robot, light ones pass above it.
    """
    blocks = []
    for k, sc in enumerate(scenes):
        blocks.append(
            f"<div style='display:inline-block;margin:6px'><b>{html.escape(sc['title'])}</b> "
            f"<span id='t{k}'></span><br><canvas id='c{k}' width='520' height='420' "
            "style='border:1px solid #999'></canvas></div>"
        )
    data = json.dumps(scenes).replace("</", "<\\/")
    doc = (
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>"
        f"{html.escape(title)}</title></head><body style='font-family:sans-serif'>"
        f"<h3>{html.escape(title)}</h3><p>Top view, twice real time. Dark: solids that stop the "
        "robot; light: above it (table tops). Green: route nodes and the goal disc. Red: path."
        f"</p>{''.join(blocks)}<script type='application/json' id='data'>{data}</script>"
        f"<script>{_JS}</script></body></html>"
    )
    return atomic_write_text(Path(path), doc)
