"""The browser viewer behind ``zencbf view`` (viser).

Modules, one job each:

* :mod:`tools.viewer.series`: growable time series (append in time order, look up by time).
* :mod:`tools.viewer.model`: the run as the viewer knows it (:class:`RunState`) and the
  picture of one instant (:class:`Snapshot`), filter-state and status rules.
* :mod:`tools.viewer.log_source`: a recorded MCAP log decoded into a :class:`RunState`.
* :mod:`tools.viewer.live_source`: a live run on Zenoh, decoded in a background thread,
  latest sample per key only; publishes goals.
* :mod:`tools.viewer.heatmap`: the GP safety function of one robot as an RGB image.
* :mod:`tools.viewer.scene`: the 3-D scene (map, robots, trails, LiDAR, contacts, heat map).
* :mod:`tools.viewer.panel`: the GUI panel (robot choice, status, plots, replay controls).
* :mod:`tools.viewer.app`: the update loop tying a source to scene and panel.
"""
