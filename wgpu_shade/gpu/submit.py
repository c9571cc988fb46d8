"""Submitting a frame: the opaque pass, the transparency pass, the 1-sample depth pass under
MSAA and the copies to the readback buffers.  A frame that may be stopped (gpu.chunks) and is
estimated over its chunk time goes in chunks (the opaque pass) and parts (the transparency
pass), each submitted and waited for, the stop checked between them."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import wgpu

from ..plan.cost import draw_parts_s, draw_s
from . import readback
from .chunks import Chunks, Draw, PassParts, Stop
from .draws import Draws
from .frame import Frame
from .passes import TransparencyPass, opaque_pass, resolve_pass, shadow_pass


class Submitter:
    def __init__(self, draws: Draws) -> None:
        self.device, self.draws = draws.device, draws
        self._fence = self.device.create_buffer(  # waited on between chunks
            size=4, usage=wgpu.BufferUsage.MAP_READ | wgpu.BufferUsage.COPY_DST)

    def submit(self, frame: Frame, tpass: TransparencyPass, stop: Stop) -> None:
        """Record and submit the frame: the opaque pass, the transparency pass, the 1-sample
        depth pass under MSAA, the copies to the readback buffers.  With ``stop`` active, an
        opaque pass estimated over ``stop.chunk_s`` goes first, chunk by chunk, and so does a
        transparency pass (in parts: gpu.chunks.PassParts)."""
        self._shadow_maps(frame)
        depth = None
        if frame.depth_target is not frame.target:
            depth = replace(frame, transparent=[], target=frame.depth_target, samples=1,
                            variant=replace(frame.variant, samples=1))
        chunked = [False, False]
        parts = None
        if stop.active:
            stop.check()
            for k, f in enumerate((frame, depth)):
                draws = None if f is None else self._draws(f, stop.chunk_s)
                if draws is not None:
                    chunks = Chunks(draws, stop.chunk_s)
                    if not chunks.single:
                        self._chunked(f, chunks, stop)
                        chunked[k] = True
            if frame.transparent:
                parts = self._parts(frame, tpass, stop.chunk_s)
        enc = self.device.create_command_encoder()
        if not chunked[0]:
            opaque_pass(self.draws, enc, frame)
        elif frame.samples > 1:
            resolve_pass(enc, frame)
        if frame.transparent and parts is None:
            tpass.encode(frame, enc)
        elif parts is not None:  # the opaque image first, then the parts, each waited for
            self.device.queue.submit([enc.finish()])
            self._in_parts(frame, tpass, parts, stop)
            enc = self.device.create_command_encoder()
        if depth is not None and not chunked[1]:
            opaque_pass(self.draws, enc, depth)
        readback.copy_out(enc, frame)
        self.device.queue.submit([enc.finish()])

    def _shadow_maps(self, frame: Frame) -> None:
        """The shadow maps, submitted first: every later pass (and chunk) reads them."""
        if frame.plan.shadows is not None:
            enc = self.device.create_command_encoder()
            shadow_pass(self.draws, enc, frame)
            self.device.queue.submit([enc.finish()])

    @staticmethod
    def _parts(frame: Frame, tpass: TransparencyPass, chunk_s: float) -> PassParts | None:
        """The transparency pass's parts, None if it is estimated under ``chunk_s``: each step
        draws the transparent meshes once (plan.cost.draw_parts_s: their vertices and setup
        wherever the part is, each mesh's points spread over its own screen rectangle), times
        the pass's cost factor."""
        which = frame.transparent
        rects = frame.screen_rects(which)
        fixed, area = draw_parts_s(frame.scene, rects[:, 2] * rects[:, 3],
                                   frame.triangles()[which], 1)
        k = tpass.cost_factor
        rect = frame.transparent_rect()
        parts = PassParts(rect, tpass.steps(frame), k * float(np.sum(fixed)),
                          list(zip(map(tuple, rects.tolist()), (k * area).tolist(),
                                   strict=True)), chunk_s)
        return None if parts.single or rect[2] * rect[3] == 0 else parts

    def _in_parts(self, frame: Frame, tpass: TransparencyPass, parts: PassParts,
                  stop: Stop) -> None:
        for part in parts:
            stop.check()
            t = time.perf_counter()
            enc = self.device.create_command_encoder()
            tpass.encode(frame, enc, part)
            self._wait(enc)
            parts.took(time.perf_counter() - t)
        frame.info["transparency_parts"] = frame.info.get("transparency_parts", 0) + parts.count

    def _wait(self, enc) -> None:
        """Submit ``enc`` and wait for it (mapping the fence waits for the queue)."""
        enc.clear_buffer(self._fence)
        self.device.queue.submit([enc.finish()])
        self._fence.map_sync(wgpu.MapMode.READ)  # (queue.on_submitted_work_done_sync
        self._fence.unmap()  # fails in wgpu-py 0.32: its callback's type is out of date)

    @staticmethod
    def _draws(frame: Frame, chunk_s: float) -> list[Draw] | None:
        """The opaque pass's draws, in order, with their estimated cost (plan.cost); None if
        the pass is estimated under ``chunk_s`` even with every mesh covering the target.
        (draw_s on arrays: the same float operations, mesh by mesh, as on numbers.)"""
        scene, samples, tgt = frame.scene, frame.samples, frame.target
        which = list(dict.fromkeys(frame.opaque))
        tris = frame.triangles()[which] if which else np.zeros(0, np.int64)
        if sum(draw_s(scene, tgt.width * tgt.height, tris, samples).tolist()) <= chunk_s:
            return None
        rects = frame.screen_rects(which)
        cost = draw_s(scene, rects[:, 2] * rects[:, 3], tris, samples).tolist()
        return [Draw(i, n, tuple(r), c) for i, n, r, c
                in zip(which, tris.tolist(), rects.tolist(), cost, strict=True)]

    def _chunked(self, frame: Frame, chunks: Chunks, stop: Stop) -> None:
        """The opaque pass of ``frame`` chunk by chunk, each submitted and waited for, ``stop``
        checked before each."""
        for chunk in chunks:
            stop.check()
            t = time.perf_counter()
            enc = self.device.create_command_encoder()
            opaque_pass(self.draws, enc, frame, chunk)
            self._wait(enc)
            chunks.took(time.perf_counter() - t)
        frame.info["chunks"] = frame.info.get("chunks", 0) + chunks.count
