"""Streams and graphs of the environment step: Warp work ordered with torch's, and the captured
replays that take Python's launch overhead out of the step.

- :class:`Streams`: on CUDA, the physics runs on a Warp stream of its own (CUDA graphs cannot be
  captured on torch's legacy default stream), ordered after torch's current stream and before its
  next work by stream waits, with no host synchronisation; task kernels launch on torch's current
  stream so that they are ordered with the torch work around them. On the CPU all of it is a no-op.
- :class:`PeriodGraph`: one control period of physics (the substeps' Warp launches and memsets)
  recorded in a Warp graph, CUDA or CPU, and replayed.
- :func:`capture_step` / :class:`GraphStep`: the whole step (physics, observations, rewards, masked
  resets; Warp and torch work together) captured in one CUDA graph.
"""

from __future__ import annotations

import contextlib
from typing import Callable

import torch
import warp as wp
from torch.utils._pytree import tree_flatten, tree_unflatten


class Streams:
    """The physics stream of ``device`` (CUDA only; None on the CPU) and the Warp wrappers of torch's streams."""

    def __init__(self, device: str):
        self.device = device
        self.physics = wp.Stream(device) if device.startswith("cuda") else None
        self._wrappers: dict[int, tuple] = {}  # torch stream handle -> (torch stream, its Warp stream)

    @property
    def cuda(self) -> bool:
        return self.physics is not None

    def warp_stream(self, torch_stream) -> wp.Stream:
        """The Warp stream of a torch CUDA stream, made once per stream: Warp unregisters an external
        stream's handle when any of its wrappers is deleted, so a temporary wrapper would break the
        later ones (capture fails with "unknown stream")."""
        key = torch_stream.cuda_stream
        if key not in self._wrappers:
            self._wrappers[key] = (torch_stream, wp.stream_from_torch(torch_stream))
        return self._wrappers[key][1]

    def current(self) -> wp.Stream | None:
        """The Warp stream of torch's current stream (None on the CPU)."""
        return self.warp_stream(torch.cuda.current_stream(self.device)) if self.cuda else None

    @contextlib.contextmanager
    def on_physics(self):
        """Run the Warp work inside on the physics stream, ordered with torch's current stream."""
        if not self.cuda:
            yield
            return
        torch_stream = self.current()
        self.physics.wait_stream(torch_stream)
        with wp.ScopedStream(self.physics):
            yield
        torch_stream.wait_stream(self.physics)

    def launch(self, kernel, dim, inputs) -> None:
        """Launch a task kernel on torch's current stream (so it is captured with the torch work in
        the step's CUDA graph), without recording it on a tape."""
        wp.launch(kernel, dim=dim, inputs=inputs, device=self.device, stream=self.current(), record_tape=False)


class PeriodGraph:
    """One control period of physics, ``period`` (a function of no arguments), recorded in a graph
    and replayed: eager at the first call (it loads the kernels), recorded at the second (a capture
    records without running, on either device, so the replay right after it runs that period) and
    replayed from then on. With ``enabled=False`` every call runs eagerly."""

    def __init__(self, device: str, stream: wp.Stream | None, period: Callable[[], None], enabled: bool):
        self.device, self.stream, self.period, self.enabled = device, stream, period, enabled
        self.graph = None
        self._warm = False

    def __call__(self) -> None:
        if not self.enabled or not self._warm:
            self.period()
            self._warm = True
            return
        if self.graph is None:
            with wp.ScopedCapture(device=self.device, stream=self.stream) as capture:
                self.period()
            self.graph = capture.graph
        wp.capture_launch(self.graph, stream=self.stream)


class GraphStep:
    """A captured step: its CUDA graph, its static action input [N, 2, 3] and its outputs."""

    def __init__(self, graph, inputs: torch.Tensor, outputs: "StaticOutputs"):
        self.graph, self.inputs, self.outputs = graph, inputs, outputs

    def replay(self, actions: torch.Tensor):
        """Copy ``actions`` into the graph's input, replay, and return fresh copies of the outputs."""
        self.inputs.copy_(actions)
        self.graph.replay()
        return self.outputs.read()


def capture_step(streams: Streams, generator: torch.Generator, step: Callable, actions: torch.Tensor):
    """Run ``step(actions)`` once eagerly on a side stream (torch's warm-up before capture; it also
    loads the Warp kernels), then capture the same step, Warp and torch work together, in one CUDA
    graph. ``generator`` (the environment's reset sampler) is registered with the graph so that
    replays draw fresh numbers. Returns (the eager step's outputs, the :class:`GraphStep`)."""
    if not hasattr(torch.cuda.CUDAGraph, "register_generator_state"):
        raise RuntimeError(
            f"capturing the step needs torch >= 2.5 (graph-safe custom generators), found {torch.__version__}; "
            "set EnvConfig(cuda_graph=False)"
        )
    device = streams.device
    stream = torch.cuda.Stream(device)
    warp_stream = streams.warp_stream(stream)
    inputs = actions.clone()
    stream.wait_stream(torch.cuda.current_stream(device))
    with torch.cuda.stream(stream), wp.ScopedStream(warp_stream):
        first = step(inputs)
    graph = torch.cuda.CUDAGraph()
    graph.register_generator_state(generator)
    with wp.ScopedStream(warp_stream), torch.cuda.graph(graph, stream=stream):
        wp.capture_begin(device=device, stream=warp_stream, force_module_load=False, external=True)
        try:
            captured = step(inputs)
        finally:
            wp.capture_end(device=device, stream=warp_stream)
    torch.cuda.current_stream(device).wait_stream(stream)
    return first, GraphStep(graph, inputs, StaticOutputs(captured))


class StaticOutputs:
    """The tensors that the captured step writes at every replay (a tree; they live in the graph's
    memory pool, one float and one bool buffer, see ``physics.env._carve``). Handing out a replay's
    results clones each underlying buffer once and rebuilds the views on the copies."""

    def __init__(self, tree):
        leaves, self.spec = tree_flatten(tree)
        self.storages, self.layout, index = [], [], {}
        for t in leaves:
            storage = t.untyped_storage()
            k = index.setdefault(storage.data_ptr(), len(self.storages))
            if k == len(self.storages):
                self.storages.append(storage)
            self.layout.append((k, t.dtype, t.storage_offset(), tuple(t.shape), t.stride()))
        self.device = leaves[0].device

    def read(self):
        copies = [s.clone() for s in self.storages]
        leaves = [torch.empty(0, dtype=dtype, device=self.device).set_(copies[k], offset, shape, stride)
                  for k, dtype, offset, shape, stride in self.layout]
        return tree_unflatten(leaves, self.spec)
