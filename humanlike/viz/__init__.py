"""Meshcat visualisation: robots, swivel circle and arm plane, target frames, HTML export."""

from humanlike.viz.viewer import Viewer

__all__ = ["Viewer"]
