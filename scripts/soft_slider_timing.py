"""Time the window's "One path ↔ all paths" slider: open the explorer at R, move the slider, read the status line.

Each step moves the slider as a person does (pressed, moved, released), waits until the result is on screen and
prints the status line ("... relit: shading, 120 ms ...": the update's compute time, the soft model's D_T at the
new T included) and the tooltip's per-stage figures. Then the light is moved at the last T (a light change: new
seeds, paths and D_T). Run under a display, e.g.::

    xvfb-run -a python scripts/soft_slider_timing.py --resolution 64 --temperatures 0.01,0.1,0.3,1
"""

from __future__ import annotations

import argparse
import sys
import time


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", type=int, default=64)
    parser.add_argument("--temperatures", default="0.01,0.1,0.3,1")
    args = parser.parse_args(argv)
    from qtpy.QtWidgets import QApplication

    from app.main_window import MainWindow
    from app.state.app_state import default_settings
    from app.state.path_density import temperature_position
    from sss_core.lighting.light import light_direction
    from sss_core.options import declared
    from sss_core.settings import SceneSettings

    app = QApplication.instance() or QApplication(sys.argv)
    maximum = float(declared(SceneSettings, "temperature").maximum or 0.0)
    win = MainWindow(default_settings(args.resolution))
    win.resize(1000, 700)
    win.show()
    if not win.wait_for_result(300):
        print("the first result did not come", file=sys.stderr)
        return 1
    print(f"R={args.resolution}: {win.status.text()}")
    slider = win.scene_panel.temperature
    for temperature in [float(t) for t in args.temperatures.split(",")]:
        start = time.perf_counter()
        slider.sliderPressed.emit()
        slider.setValue(temperature_position(temperature, maximum))
        slider.sliderReleased.emit()
        win.wait_for_result(300)
        app.processEvents()
        wall = (time.perf_counter() - start) * 1000.0
        print(f"T = {win.state.settings.temperature:g} (wall {wall:.0f} ms): {win.status.text()}")
        print("   " + win.status.toolTip().replace("\n", "\n   "))
    from dataclasses import replace

    settings = win.state.settings
    start = time.perf_counter()
    win.state.update_settings(light=replace(settings.light, direction=light_direction(20.0, 25.0)))
    win.wait_for_result(300)
    app.processEvents()
    print(f"light moved at T = {settings.temperature:g} (wall {(time.perf_counter() - start) * 1000.0:.0f} ms): "
          f"{win.status.text()}")
    win.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
