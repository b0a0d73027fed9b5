"""An mp4 of one episode's RGB frames (H.264 through the ffmpeg binary of the imageio-ffmpeg wheel)."""

from __future__ import annotations

from pathlib import Path

from typetele.record.errors import DatasetError
from typetele.record.reader import DatasetReader


def write_episode_video(
    dataset: DatasetReader | Path | str, episode: int, out: Path | str, *, fps: float | None = None
) -> Path:
    """Write episode ``episode``'s RGB to ``out`` (.mp4) at ``fps`` (default: the recording's); returns ``out``."""
    import imageio_ffmpeg

    reader = dataset if isinstance(dataset, DatasetReader) else DatasetReader(dataset)
    if not reader.has_rgb:
        raise DatasetError(str(reader.path), "has no RGB (data/img); nothing to make a video of")
    ep = reader.episode(episode)
    if len(ep) == 0:
        raise DatasetError(str(reader.path), f"episode {episode} has no frames")
    out = Path(out)
    if out.suffix.lower() != ".mp4":
        raise DatasetError(str(out), "the video file must end in .mp4")
    out.parent.mkdir(parents=True, exist_ok=True)
    images = reader._data("img")
    height, width = images.shape[1:3]
    # yuv420p needs even sizes: macro_block_size=2 keeps an even size as recorded and rounds an odd one up
    writer = imageio_ffmpeg.write_frames(
        str(out), (width, height), fps=fps or reader.fps, codec="libx264", pix_fmt_out="yuv420p",
        macro_block_size=2, quality=None, output_params=["-crf", "23"],
    )
    writer.send(None)
    try:
        block = 64
        for start in range(ep.start, ep.stop, block):
            for image in images[start : min(start + block, ep.stop)]:
                writer.send(image.tobytes())
    finally:
        writer.close()
    return out
