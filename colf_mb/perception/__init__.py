"""Onboard perception: RGB-D cameras, text-image grounding, back-projection (CoLF paper, execution time).

- :mod:`camera`: Newton-raytraced onboard RGB-D cameras and the pinhole model.
- :mod:`grounding`: text-image similarity maps (built-in network, CLIPSeg).
- :mod:`localize`: similarity map -> 2D location -> 3D point -> robot-frame estimate.
- :mod:`tracker`: per-robot estimates over time (odometry hold, search before the first detection).
- :mod:`wrapper`: a controller wrapper that feeds perceived o_obj / o_goal to any controller.
"""
