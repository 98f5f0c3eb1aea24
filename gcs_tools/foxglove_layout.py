"""The Foxglove layout of a flight: the 3D view beside the paper's figures.

Built with the Foxglove SDK's layout types (``foxglove.layouts``) and shipped as
``docs/foxglove/dobc-flight.json`` (``python -m gcs_tools.foxglove_layout`` writes it again;
``tests/test_foxglove_layout.py`` checks the shipped file is this one, and that every topic and
field it plots is one a flight's log has). It opens on any ``gcs fly`` log and on the live
connection of ``gcs fly --live`` or ``gcs live`` alike, since both carry the same topics
(``docs/logs.md``).

Left: the 3D view (``gcs_tools/scene3d.py``), the camera following the vehicle's position in the
``world`` frame, with the reference path, the path flown and the way-points (the paper's 3D
Figs. 18 and 22). Right, as the paper's figures: per axis the true attitude against its reference
(Figs. 10, 11, 15, 19) and the true disturbance (Figs. 9, 14) against the observer's estimate,
then the true rotor speeds (Figs. 12, 16, 20) and the position error (of Figs. 17, 21), all from
``/figures``.
"""
from __future__ import annotations

import sys
from pathlib import Path

from foxglove import layouts as fl

from .scene3d import BODY, TOPIC_FIGURES, TOPIC_FLOWN, TOPIC_REFERENCE, TOPIC_VEHICLE, WORLD

__all__ = ["build_layout", "layout_json", "LAYOUT_PATH", "plotted_paths"]

LAYOUT_PATH = Path(__file__).resolve().parent.parent / "docs" / "foxglove" / "dobc-flight.json"

_TRUE, _REFERENCE = "#1f77b4", "#d62728"
_ROTOR_COLORS = ("#d62728", "#2ca02c", "#1f77b4", "#ff7f0e")
_AXIS_COLORS = {"x": "#d62728", "y": "#2ca02c", "z": "#1f77b4", "norm": "#000000"}


def _series(field: str, label: str, color: str, dashed: bool = False) -> fl.PlotSeries:
    return fl.PlotSeries(value=f"{TOPIC_FIGURES}.{field}", label=label, color=color,
                         enabled=True, timestamp_method="receiveTime",
                         line_style="dashed" if dashed else "solid")


def _plot(title: str, y_label: str, series: list[fl.PlotSeries]) -> fl.PlotPanel:
    return fl.PlotPanel(title=title, config=fl.PlotConfig(
        paths=series, show_legend=True, legend_display="floating", show_x_axis_labels=True,
        show_y_axis_labels=True, is_synced=True, x_axis_val="timestamp", y_axis_label=y_label))


def _column(panels) -> fl.SplitContainer:
    return fl.SplitContainer(direction="column",
                             items=[fl.SplitItem(proportion=1.0, content=p) for p in panels])


def build_layout() -> fl.Layout:
    """The layout, as the Foxglove SDK's :class:`foxglove.layouts.Layout`."""
    attitude = [_plot(f"{axis} attitude (deg)", "deg",
                      [_series(f"attitude_deg.{axis}", "true", _TRUE),
                       _series(f"attitude_reference_deg.{axis}", "reference", _REFERENCE, True)])
                for axis in ("roll", "pitch", "yaw")]
    disturbance = [_plot(f"{axis} disturbance (N m)", "N m",
                         [_series(f"disturbance_Nm.{axis}", "true", _TRUE),
                          _series(f"disturbance_estimate_Nm.{axis}", "estimate", _REFERENCE,
                                  True)])
                   for axis in ("roll", "pitch", "yaw")]
    rotors = _plot("rotor speeds (rad/s)", "rad/s",
                   [_series(f"rotor_speed_rad_s[{i}]", f"rotor {i + 1}", c)
                    for i, c in enumerate(_ROTOR_COLORS)])
    position = _plot("position error (m)", "m",
                     [_series(f"position_error_m.{k}", k, c) for k, c in _AXIS_COLORS.items()])
    scene = fl.ThreeDeePanel(title="3D", config=fl.ThreeDeeConfig(
        follow_tf=BODY, follow_mode="follow-position", fixed_frame=WORLD,
        camera_state=fl.ThreeDeeCameraState(distance=25.0, perspective=True, phi=55.0,
                                            theta_offset=45.0, fovy=45.0, near=0.01,
                                            far=5000.0),
        topics={topic: fl.BaseRendererSceneUpdateTopicSettings(visible=True)
                for topic in (TOPIC_VEHICLE, TOPIC_FLOWN, TOPIC_REFERENCE)},
        layers={"grid": fl.BaseRendererGridLayerSettings(
            visible=True, layer_id="foxglove.Grid", label="Grid", frame_id=WORLD, size=80.0,
            divisions=40.0, line_width=1.0, color="#248eff40", position=(0.0, 0.0, 0.0),
            rotation=(0.0, 0.0, 0.0))}))
    rows = [fl.SplitContainer(direction="row", items=[fl.SplitItem(proportion=1.0, content=a),
                                                      fl.SplitItem(proportion=1.0, content=d)])
            for a, d in zip(attitude, disturbance)]
    rows.append(fl.SplitContainer(direction="row",
                                  items=[fl.SplitItem(proportion=1.0, content=rotors),
                                         fl.SplitItem(proportion=1.0, content=position)]))
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=0.45, content=scene),
        fl.SplitItem(proportion=0.55, content=_column(rows))]))


def layout_json() -> str:
    """The layout file's text (what ``docs/foxglove/dobc-flight.json`` holds)."""
    return build_layout().to_json() + "\n"


def plotted_paths() -> list[str]:
    """Every message path the layout's plots read (``/figures.<field>...``)."""
    out = []

    def walk(node):
        if isinstance(node, fl.PlotPanel):
            out.extend(s.value for s in node.config.paths)
        for item in getattr(node, "items", ()):
            walk(item.content)

    walk(build_layout().content)
    return out


def main(argv=None) -> int:
    path = Path(argv[0]) if argv else LAYOUT_PATH
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(layout_json())
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
