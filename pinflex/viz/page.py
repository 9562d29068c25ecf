"""Offline pages: one self-contained HTML file that plays one mode, or lists all of them.

meshcat's viewer JavaScript is inlined and the scene is inlined as base64 msgpack
commands: the page fetches nothing. :func:`write_modes_html` writes one page for N modes
(spec section 3): the list of modes with their frequencies and where the energy is; a
click plays one; ``FILE#mode=K`` opens mode K; the page title names the mode shown and its
frequency. Geometry shared by every mode is stored once.
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pinflex.errors import ConfigError
from pinflex.viz.bending import link_slices, slice_geometry
from pinflex.viz.frames import Frames, mode_frames
from pinflex.viz.objects import meshcat_module
from pinflex.viz.scene import animate

if TYPE_CHECKING:
    from pinflex.results import ModalResult
    from pinflex.robot.robot import Robot

__all__ = ["RecordingWindow", "static_html", "write_html", "write_modes_html"]


def _stable_uuids(data: dict[str, Any]) -> dict[str, Any]:
    """The command with meshcat's random uuids replaced by names made from its path.

    The same object at the same path then packs to the same bytes (so a page with several
    modes stores shared geometry once); uuids stay unique (one path, one object).
    """
    seen: dict[str, str] = {}
    path = str(data.get("path", ""))

    def walk(x: Any) -> Any:
        if isinstance(x, dict):
            return {k: (rename(v) if k in ("uuid", "geometry", "material") and isinstance(
                v, str) else walk(v)) for k, v in x.items()}
        if isinstance(x, list):
            return [walk(v) for v in x]
        return x

    def rename(u: str) -> str:
        if u not in seen:
            seen[u] = f"{path}#{len(seen)}"
        return seen[u]

    return dict(walk(data))


class RecordingWindow:
    """A stand-in for meshcat's ``ViewerWindow`` that keeps the scene instead of sending it.

    ``meshcat.Visualizer(window=RecordingWindow())`` (and a Pinocchio
    ``MeshcatVisualizer`` built on it) draws into it; :meth:`scene_commands` returns the
    scene as meshcat's own msgpack commands, in an order the viewer can replay.
    """

    web_url = "about:blank"
    zmq_url = ""

    def __init__(self) -> None:
        self._cmds: dict[tuple[str, str, str], bytes] = {}
        self._animation: bytes | None = None

    def send(self, command: Any) -> None:
        """Record a meshcat command (the same bookkeeping as meshcat's server)."""
        import umsgpack

        data = command.lower()
        kind, path = data["type"], data.get("path", "")
        if kind == "set_object":
            data = _stable_uuids(data)
        packed = umsgpack.packb(data)
        if kind == "set_animation":
            self._animation = packed
        elif kind == "delete":
            for key in [k for k in self._cmds if k[1] == path or k[1].startswith(path + "/")]:
                del self._cmds[key]
        else:
            if kind == "set_object":
                for key in [k for k in self._cmds if k[1] == path and k[0] == "set_property"]:
                    del self._cmds[key]
            key = (kind, path, str(data.get("property", "")))
            self._cmds.pop(key, None)
            self._cmds[key] = packed

    def scene_commands(self) -> list[bytes]:
        """Return the recorded commands: objects, transforms, properties, then the animation."""
        order = {"set_object": 0, "set_transform": 1, "set_property": 2}
        cmds = sorted(self._cmds.items(), key=lambda kv: order.get(kv[0][0], 3))
        out = [v for _, v in cmds]
        if self._animation is not None:
            out.append(self._animation)
        return out

    def get_scene(self) -> str:
        """Return a self-contained HTML page of the scene (as meshcat's ``static_html``)."""
        return static_html(self.scene_commands())

    def connect_zmq(self) -> None:
        """Nothing to connect."""

    def close(self) -> None:
        """Nothing to close."""


_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ margin: 0; font: 14px sans-serif; color: #111; }}
#meshcat-pane {{ position: absolute; top: 0; bottom: 0; right: 0; left: {side}px;
  overflow: hidden; }}
#pinflex-title {{ position: absolute; left: {label}px; top: 10px; z-index: 10; font-size: 16px;
  background: rgba(255,255,255,0.8); padding: 4px 8px; border-radius: 4px; }}
#pinflex-modes {{ position: absolute; left: 0; top: 0; bottom: 0; width: {side}px;
  overflow-y: auto; background: #f4f4f6; border-right: 1px solid #ccc; display: {list}; }}
#pinflex-modes h1 {{ font-size: 15px; margin: 10px 10px 4px; }}
#pinflex-modes p {{ margin: 0 10px 8px; font-size: 12px; color: #555; }}
#pinflex-modes a {{ display: block; padding: 6px 10px; color: #111; text-decoration: none;
  border-top: 1px solid #ddd; }}
#pinflex-modes a:hover {{ background: #e6e8f0; }}
#pinflex-modes a.shown {{ background: #dfe7fb; border-left: 4px solid #3059c8; }}
#pinflex-modes b {{ display: inline-block; width: 4.5em; }}
#pinflex-modes small {{ display: block; color: #555; margin-top: 2px; }}
</style></head>
<body>
<div id="pinflex-modes"><h1>{robot}</h1><p>{subtitle}</p>{items}</div>
<div id="pinflex-title">{title}</div>
<div id="meshcat-pane"></div>
<script>
{js}
</script>
<script>
var pinflex_info = {info};
var pinflex_pool = [
{pool}
];
var pinflex_modes = [
{modes}
];
function pinflex_b64(s) {{
  var b = atob(s), a = new Uint8Array(b.length);
  for (var i = 0; i < b.length; i++) a[i] = b.charCodeAt(i);
  return a;
}}
var pinflex_m = /(?:^#|&)mode=(\\d+)/.exec(window.location.hash);
var pinflex_k = pinflex_m ? parseInt(pinflex_m[1], 10) : pinflex_info[0].mode;
var pinflex_i = 0;
for (var i = 0; i < pinflex_info.length; i++) if (pinflex_info[i].mode === pinflex_k) pinflex_i = i;
document.title = pinflex_info[pinflex_i].title;
document.getElementById("pinflex-title").textContent = pinflex_info[pinflex_i].title;
var pinflex_a = document.getElementById("mode-" + pinflex_info[pinflex_i].mode);
if (pinflex_a) pinflex_a.className = "shown";
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var pinflex_cmds = pinflex_modes[pinflex_i];
for (var i = 0; i < pinflex_cmds.length; i++) {{
  viewer.handle_command_bytearray(pinflex_b64(pinflex_pool[pinflex_cmds[i]]));
}}
window.addEventListener("hashchange", function () {{ window.location.reload(); }});
</script>
</body>
</html>
"""
SIDE_PX = 270  # width of the list of modes [px]


def _b64(cmds: list[bytes]) -> str:
    return ",\n".join(f'"{base64.b64encode(c).decode("ascii")}"' for c in cmds)


def _page(per_mode: list[list[bytes]], info: list[dict[str, Any]], robot: str = "",
          subtitle: str = "", items: str = "") -> str:
    """The page; each mode's commands in replay order, each distinct command stored once."""
    mc = meshcat_module()
    js_path = Path(mc.__file__).parent / "viewer" / "dist" / "main.min.js"
    js = js_path.read_text(encoding="utf-8").replace("</script", "<\\/script")
    listed = bool(items)
    side = SIDE_PX if listed else 0
    index: dict[bytes, int] = {}
    for cmds in per_mode:
        for c in cmds:
            index.setdefault(c, len(index))
    modes = ",\n".join(json.dumps([index[c] for c in cmds]) for cmds in per_mode)
    return _PAGE.format(title=html.escape(info[0]["title"]), js=js, pool=_b64(list(index)),
                        modes=modes, info=json.dumps(info).replace("</", "<\\/"),
                        side=side, label=side + 12, list="block" if listed else "none",
                        robot=html.escape(robot), subtitle=html.escape(subtitle), items=items)


def static_html(commands: list[bytes], title: str = "MeshCat") -> str:
    """One HTML page that replays meshcat commands with the viewer's JavaScript inlined.

    Args:
        commands: msgpack-packed meshcat commands, in replay order.
        title: page title (also shown in a corner of the page).

    """
    return _page([commands], [{"mode": 0, "title": title}])


def _write(out: Path, text: str) -> Path:
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{out}: cannot write the page ({exc.strerror})") from exc
    return out


def _record(result: ModalResult, f: Frames, ghost: bool, camera: Any, colour: str,
            slices: Any = None) -> list[bytes]:
    mc = meshcat_module()
    win = RecordingWindow()
    animate(result, f.mode, mc.Visualizer(window=win), frames=f, ghost=ghost, camera=camera,
            colour=colour, slices=slices)
    return win.scene_commands()


def write_html(result: ModalResult, mode: int, path: str | Path, *, robot: Robot | None = None,
               n_frames: int = 24, amplitude: float | None = None, ghost: bool = True,
               frames: Frames | None = None, camera: str | None = None,
               colour: str = "urdf") -> Path:
    """Write one self-contained HTML page that plays a mode, looping, offline.

    The title (and a label in the page) gives the robot, mode number and frequency.

    Args:
        result: from :func:`pinflex.modes`.
        mode: mode number, 1-based.
        path: output file.
        robot: the robot of ``result`` (see :func:`mode_frames`).
        n_frames: frames per period.
        amplitude: factor on the mass-normalised mode (default: visible fraction of size).
        ghost: draw the undeformed robot, faint.
        frames: precomputed :func:`mode_frames` (then the arguments above are not used).
        camera: view direction (see :func:`pinflex.viz.scene.camera_for`).
        colour: "urdf" or "displacement" (see :func:`pinflex.viz.scene.draw`).

    Returns:
        The path written.

    """
    f = frames or mode_frames(result, mode, n_frames, amplitude, robot)
    cmds = _record(result, f, ghost, camera, colour)
    return _write(Path(path), _page([cmds], [{"mode": f.mode, "title": f.title}]))


def _top(d: dict[str, float]) -> str:
    items = sorted(d.items(), key=lambda kv: -kv[1])[:2]
    return ", ".join(f"{k} {100 * v:.0f} %" for k, v in items if v >= 0.005)


def write_modes_html(result: ModalResult, path: str | Path, modes: list[int] | None = None, *,
                     robot: Robot | None = None, n_frames: int = 24,
                     amplitude: float | None = None, ghost: bool = True,
                     camera: str | None = None, colour: str = "urdf",
                     frames: dict[int, Frames] | None = None) -> Path:
    """Write one self-contained page for several modes: a list, a click plays one.

    ``path#mode=K`` opens mode K (default: the first listed); the page title names the
    mode shown and its frequency. Each mode's amplitude and camera are its own.

    Args:
        result: from :func:`pinflex.modes`.
        path: output file.
        modes: mode numbers, 1-based (default: every mode of the result).
        robot: the robot of ``result`` (see :func:`mode_frames`).
        n_frames: frames per period.
        amplitude: factor on the mass-normalised modes (default: per mode, a visible
            fraction of the robot's size).
        ghost: draw the undeformed robot, faint.
        camera: view direction (see :func:`pinflex.viz.scene.camera_for`).
        colour: "urdf" or "displacement".
        frames: precomputed {mode: :func:`mode_frames`}.

    Returns:
        The path written.

    """
    ks = list(modes) if modes is not None else list(range(1, result.frequencies_hz.size + 1))
    if not ks:
        raise ConfigError("write_modes_html: no modes to show")
    fs = [(frames or {}).get(k) or mode_frames(result, k, n_frames, amplitude, robot)
          for k in ks]
    geometry = slice_geometry(link_slices(fs[0]))  # the same cut geometry for every mode
    recorded = [_record(result, f, ghost, camera, colour, link_slices(f, geometry=geometry))
                for f in fs]
    info = [{"mode": f.mode, "title": f.title, "frequency_hz": f.frequency_hz} for f in fs]
    items = []
    for f in fs:
        where = _top(result.strain_energy[f.mode - 1])
        moving = _top(result.kinetic_energy[f.mode - 1])
        items.append(
            f'<a id="mode-{f.mode}" href="#mode={f.mode}"><b>mode {f.mode}</b>'
            f"{f.frequency_hz:.4g} Hz<small>strain: {html.escape(where)}</small>"
            f"<small>kinetic: {html.escape(moving)}</small></a>")
    sub = f"pose {result.pose}; {len(fs)} modes; energy shares per link"
    return _write(Path(path), _page(recorded, info, fs[0].robot, sub, "".join(items)))
