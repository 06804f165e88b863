"""Visualisation: offscreen rendering, overlays, frame labels and plots.

Lives here: the GL back-end choice (`gl`), the video pipeline (`render`), text on
frames (`annotate`), the paper's figures (`plots`) and a sweep's ROC and bars
(`sweep_plots`).

Reads logs and physics, writes neither. May import everything but the CLI.
"""
