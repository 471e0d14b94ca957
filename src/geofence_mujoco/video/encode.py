"""MP4 writing: H.264 through PyAV (libx264, yuv420p), OpenCV ``mp4v`` only as a fallback.

Browsers play H.264 in yuv420p with even dimensions; ``+faststart`` puts the index at the
front so playback starts before the download ends. Frames are converted RGB -> I420 with
OpenCV (BT.601, limited range; 0.7 ms a 720p frame here against 4.6 ms through PyAV's swscale) and the
stream is tagged BT.601 so players decode the colours back correctly.

The file is written under a temporary name next to its destination and renamed only when
complete, so an interrupted render never leaves a half-written MP4.
"""

from __future__ import annotations

import os
import warnings
from fractions import Fraction
from pathlib import Path
from types import TracebackType

import cv2
import numpy as np

CODEC = "libx264"
PIX_FMT = "yuv420p"

X264_OPTIONS = {
    "fast": {"crf": "23", "preset": "veryfast"},
    "high": {"crf": "20", "preset": "medium"},
}
"""libx264 options per ``video.quality``. CRF 23 keeps a 40 s 720p run well under 2 MB;
``veryfast`` encodes a 720p frame in ~5 ms here."""

CONTAINER_OPTIONS = {"movflags": "+faststart"}
TOOL_COMMENT = "geofence-mujoco"
"""The MP4 ``comment`` tag of every H.264 video this tool writes: ``--video PATH`` replaces an
existing file only if it carries it (:func:`written_by_this_tool`)."""

FPS_MAX_DENOMINATOR = 1001
"""Largest frame-rate denominator [-]: 29.97 fps becomes 30000/1001."""

AVCOL_SPC_SMPTE170M = 6
AVCOL_PRI_SMPTE170M = 6
AVCOL_TRC_SMPTE170M = 6
AVCOL_RANGE_MPEG = 1
"""FFmpeg colour tags (``AVColorSpace`` etc.) of BT.601 limited range, what OpenCV's
``COLOR_RGB2YUV_I420`` produces."""

FALLBACK_FOURCC = "mp4v"


def written_by_this_tool(path: Path) -> bool:
    """Whether ``path`` is an MP4 whose ``comment`` tag says this tool wrote it (False if unreadable)."""
    try:
        import av

        with av.open(str(path)) as container:
            return container.metadata.get("comment") == TOOL_COMMENT
    except Exception:  # any file that PyAV cannot read as a tagged MP4 is not ours
        return False


def rgb_to_i420(frame_rgb: np.ndarray) -> np.ndarray:
    """RGB (h, w, 3) uint8 -> planar I420 (h * 3 / 2, w) uint8, BT.601 limited range."""
    return cv2.cvtColor(frame_rgb, cv2.COLOR_RGB2YUV_I420)


def h264_available() -> bool:
    """Whether PyAV is importable and has the libx264 encoder."""
    try:
        import av

        av.codec.Codec(CODEC, "w")
    except Exception:
        return False
    return True


def frame_rate(fps: float) -> Fraction:
    """``fps`` as the exact fraction the container stores [frames/s]."""
    return Fraction(fps).limit_denominator(FPS_MAX_DENOMINATOR)


def open_h264_stream(container, width: int, height: int, fps: float, quality: str):
    """Add the project's H.264 stream to an open PyAV output container and return it.

    Shared by :class:`VideoWriter` and the benchmark's bare loop, so both encode alike.
    """
    stream = container.add_stream(CODEC, rate=frame_rate(fps))
    stream.width, stream.height = width, height
    stream.pix_fmt = PIX_FMT
    stream.options = dict(X264_OPTIONS[quality])
    cc = stream.codec_context
    cc.colorspace = AVCOL_SPC_SMPTE170M
    cc.color_primaries = AVCOL_PRI_SMPTE170M
    cc.color_trc = AVCOL_TRC_SMPTE170M
    cc.color_range = AVCOL_RANGE_MPEG
    return stream


def i420_frame(frame_rgb: np.ndarray, index: int):
    """A PyAV ``VideoFrame`` of ``frame_rgb`` (converted to I420) with pts ``index``."""
    import av

    frame = av.VideoFrame.from_ndarray(rgb_to_i420(frame_rgb), format=PIX_FMT)
    frame.pts = index
    return frame


class VideoWriter:
    """Writes RGB frames to an MP4 at ``path``, atomically; use as a context manager.

    Args:
        path: Destination ``.mp4`` (its folder must exist).
        width: Frame width [px], even.
        height: Frame height [px], even.
        fps: Frame rate [frames/s].
        quality: ``video.quality`` (``fast`` or ``high``): the x264 options.

    Attributes:
        codec: ``h264``, or ``mpeg4`` for the OpenCV fallback.
        pix_fmt: Pixel format of the stream.
        frames: Frames written so far.

    Raises:
        ValueError: Odd or non-positive dimensions.
    """

    def __init__(self, path: Path, width: int, height: int, fps: float, quality: str = "fast") -> None:
        if width <= 0 or height <= 0 or width % 2 or height % 2:
            raise ValueError(f"video width and height must be even and positive, got {width}x{height}")
        self.path = Path(path)
        self.width, self.height, self.fps = width, height, fps
        self.frames = 0
        self._tmp = self.path.with_name(f".{self.path.stem}.{os.getpid()}.partial.mp4")
        self._container = None
        self._stream = None
        self._cv_writer = None
        if h264_available():
            import av

            self._container = av.open(str(self._tmp), "w", format="mp4", options=CONTAINER_OPTIONS)
            self._container.metadata["comment"] = TOOL_COMMENT
            self._stream = open_h264_stream(self._container, width, height, fps, quality)
            self.codec, self.pix_fmt = "h264", PIX_FMT
        else:
            warnings.warn(
                "PyAV with libx264 is unavailable: writing MPEG-4 Part 2 (mp4v) through OpenCV, "
                "which browsers do not play; install 'av' for H.264",
                RuntimeWarning,
                stacklevel=2,
            )
            fourcc = cv2.VideoWriter_fourcc(*FALLBACK_FOURCC)
            self._cv_writer = cv2.VideoWriter(str(self._tmp), fourcc, float(fps), (width, height))
            if not self._cv_writer.isOpened():
                raise RuntimeError(f"OpenCV cannot open a {FALLBACK_FOURCC} writer for {self._tmp}")
            self.codec, self.pix_fmt = "mpeg4", PIX_FMT

    def write(self, frame_rgb: np.ndarray) -> None:
        """Append one RGB (height, width, 3) uint8 frame."""
        if frame_rgb.shape != (self.height, self.width, 3):
            raise ValueError(f"frame shape {frame_rgb.shape} != {(self.height, self.width, 3)}")
        if self._stream is not None:
            for packet in self._stream.encode(i420_frame(frame_rgb, self.frames)):
                self._container.mux(packet)
        else:
            self._cv_writer.write(cv2.cvtColor(frame_rgb, cv2.COLOR_RGB2BGR))
        self.frames += 1

    def close(self) -> None:
        """Flush the encoder, finish the file and move it to ``path``."""
        if self._stream is not None:
            for packet in self._stream.encode(None):
                self._container.mux(packet)
            self._container.close()
            self._stream = self._container = None
        elif self._cv_writer is not None:
            self._cv_writer.release()
            self._cv_writer = None
        else:
            return
        os.replace(self._tmp, self.path)

    def abort(self) -> None:
        """Drop the partial file."""
        try:
            if self._container is not None:
                self._container.close()
            if self._cv_writer is not None:
                self._cv_writer.release()
        finally:
            self._stream = self._container = self._cv_writer = None
            self._tmp.unlink(missing_ok=True)

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()
