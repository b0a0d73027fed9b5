"""mp4 videos (H.264 through the ffmpeg binary of the imageio-ffmpeg wheel): an episode's RGB, its clouds, or both.

``view="both"`` (the default for a store with RGB) puts each frame's RGB image beside a
picture of its recorded point cloud (:class:`~typetele.record.cloud_view.CloudView`),
``"cloud"`` shows the cloud alone (the only view of a store without RGB) and ``"rgb"``
the camera image alone.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np
import numpy.typing as npt

from typetele.record.errors import DatasetError
from typetele.record.reader import DatasetReader

VIEWS = ("both", "rgb", "cloud")
#: size of the cloud picture of a store without RGB, (H, W) px
CLOUD_ONLY_SHAPE = (480, 640)


def write_mp4(frames: Iterable[npt.NDArray[np.uint8]], out: Path | str, fps: float) -> int:
    """Write (H, W, 3) uint8 ``frames`` (all of one size) to ``out`` (.mp4); returns how many were written."""
    import imageio_ffmpeg

    out = Path(out)
    if out.suffix.lower() != ".mp4":
        raise DatasetError(str(out), "the video file must end in .mp4")
    out.parent.mkdir(parents=True, exist_ok=True)
    writer = None
    count = 0
    try:
        for frame in frames:
            if writer is None:
                height, width = frame.shape[:2]
                # yuv420p needs even sizes: macro_block_size=2 keeps an even size and rounds an odd one up
                writer = imageio_ffmpeg.write_frames(
                    str(out), (width, height), fps=fps, codec="libx264", pix_fmt_out="yuv420p",
                    macro_block_size=2, quality=None, output_params=["-crf", "23"],
                )
                writer.send(None)
            writer.send(np.ascontiguousarray(frame, dtype=np.uint8).tobytes())
            count += 1
    finally:
        if writer is not None:
            writer.close()
    return count


def write_episode_video(
    dataset: DatasetReader | Path | str, episode: int, out: Path | str, *, fps: float | None = None,
    view: str | None = None,
) -> Path:
    """Write episode ``episode`` to ``out`` (.mp4) at ``fps`` (default: the recording's); returns ``out``.

    ``view``: ``both``, ``rgb`` or ``cloud`` (default: ``both``, or ``cloud`` for a store without RGB).
    """
    from typetele.record.cloud_view import CloudView

    reader = dataset if isinstance(dataset, DatasetReader) else DatasetReader(dataset)
    view = view or ("both" if reader.has_rgb else "cloud")
    if view not in VIEWS:
        raise DatasetError(str(reader.path), f"unknown view {view!r}; valid: {', '.join(VIEWS)}")
    if view != "cloud" and not reader.has_rgb:
        raise DatasetError(str(reader.path), f"has no RGB (data/img) for the {view!r} view; valid: --view cloud")
    ep = reader.episode(episode)
    if len(ep) == 0:
        raise DatasetError(str(reader.path), f"episode {episode} has no frames")
    if Path(out).suffix.lower() != ".mp4":
        raise DatasetError(str(out), "the video file must end in .mp4")
    images = reader._data("img") if reader.has_rgb else None
    clouds = reader._data("point_cloud")
    height, width = images.shape[1:3] if images is not None else CLOUD_ONLY_SHAPE
    camera = CloudView()

    def frames() -> Iterable[npt.NDArray[np.uint8]]:
        block = 64
        for start in range(ep.start, ep.stop, block):
            stop = min(start + block, ep.stop)
            rgb = images[start:stop] if images is not None and view != "cloud" else None
            points = clouds[start:stop] if view != "rgb" else None
            for i in range(stop - start):
                parts = [] if rgb is None else [rgb[i]]
                if points is not None:
                    parts.append(camera.render(points[i], height, width))
                yield parts[0] if len(parts) == 1 else np.concatenate(parts, axis=1)

    write_mp4(frames(), out, fps or reader.fps)
    return Path(out)
