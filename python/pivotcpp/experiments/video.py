"""--video: the frames a driver renders, written as MP4 (ffmpeg) or, without ffmpeg, an animated
GIF (Pillow, which matplotlib already depends on).

The driver receives a ``VideoWriter`` as its ``video`` argument, renders a ``width`` x
``height`` frame every 1 / ``fps`` seconds of simulated time and calls ``add_frame(frame)`` with
an (H, W, 3) uint8 array (row 0 at the top). The scenario closes it.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np

__all__ = ["VideoWriter", "ffmpeg_executable"]


def ffmpeg_executable() -> str | None:
    """imageio-ffmpeg's bundled binary if that package is installed, else ffmpeg on PATH."""
    try:
        import imageio_ffmpeg
    except ImportError:
        return shutil.which("ffmpeg")
    try:
        return imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError:
        return shutil.which("ffmpeg")


class VideoWriter:
    """Frame sink: ``add_frame((H, W, 3) uint8)``, then ``close()`` (returns the path written).

    ``path`` ending in .mp4 is written by ffmpeg when one is found; otherwise (or for .gif) the
    file is an animated GIF beside it (``path`` with the suffix .gif): see ``note``.
    """

    def __init__(self, path: str | Path, fps: float, width: int = 640, height: int = 480):
        if fps <= 0:
            raise ValueError(f"fps must be > 0, got {fps}")
        self.fps = float(fps)
        self.width, self.height = int(width), int(height)
        self.requested = Path(path)
        self.note: str | None = None
        self.frames_written = 0
        self._ffmpeg = ffmpeg_executable() if self.requested.suffix.lower() != ".gif" else None
        self._proc: subprocess.Popen | None = None
        self._gif_frames: list = []
        if self._ffmpeg is not None:
            self.path = self.requested.with_suffix(".mp4")
        else:
            self.path = self.requested.with_suffix(".gif")
            if self.requested.suffix.lower() != ".gif":
                self.note = (f"no ffmpeg found (install imageio-ffmpeg for MP4): wrote an "
                             f"animated GIF, {self.path}")
        if self.path != self.requested and self.note is None:
            self.note = f"wrote {self.path}"

    def add_frame(self, frame: np.ndarray) -> None:
        frame = np.asarray(frame)
        if frame.ndim != 3 or frame.shape[2] not in (3, 4) or frame.dtype != np.uint8:
            raise ValueError(f"a frame must be (H, W, 3) uint8, got {frame.shape} {frame.dtype}")
        frame = np.ascontiguousarray(frame[:, :, :3])
        if self.frames_written == 0:
            self.height, self.width = frame.shape[:2]
            if self._ffmpeg is not None:
                self._open_ffmpeg()
        elif frame.shape[:2] != (self.height, self.width):
            raise ValueError(f"frame {self.frames_written}: size {frame.shape[1]}x"
                             f"{frame.shape[0]}, the first was {self.width}x{self.height}")
        if self._proc is not None:
            self._proc.stdin.write(frame.tobytes())
        else:
            from PIL import Image

            # Palettize now: a quarter of the memory of RGB until close() writes the file.
            self._gif_frames.append(Image.fromarray(frame).quantize(
                colors=256, method=Image.Quantize.FASTOCTREE))
        self.frames_written += 1

    def _open_ffmpeg(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # yuv420p needs even sizes: pad by one pixel where odd.
        cmd = [self._ffmpeg, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
               "-s", f"{self.width}x{self.height}", "-r", f"{self.fps:g}", "-i", "-",
               "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264", "-pix_fmt",
               "yuv420p", str(self.path)]
        self._proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)

    def close(self) -> Path | None:
        """Finishes the file; returns its path, or None when no frame came."""
        if self._proc is not None:
            self._proc.stdin.close()
            err = self._proc.stderr.read().decode(errors="replace").strip()
            self._proc.stderr.close()
            if self._proc.wait() != 0:
                raise RuntimeError(f"ffmpeg failed writing {self.path}: {err.splitlines()[-1:]}")
            self._proc = None
            return self.path
        if not self._gif_frames:
            return None
        self.path.parent.mkdir(parents=True, exist_ok=True)
        first, *rest = self._gif_frames
        first.save(self.path, save_all=True, append_images=rest, loop=0,
                   duration=max(20, round(1000.0 / self.fps)))
        self._gif_frames = []
        return self.path

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, *exc) -> None:
        if self._proc is not None and exc[0] is not None:
            self._proc.kill()
            self._proc = None
            return
        self.close()
