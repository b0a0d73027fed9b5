"""The dataset store's layout: array names, dtypes, chunking, codecs and root metadata.

The store is a zarr **format 2** directory in the ReplayBuffer layout that
diffusion-policy and iDP3 read::

    <store>/
      .zattrs                 metadata (see :func:`base_metadata`)
      data/point_cloud        (T, N, 3) float32  m, world frame
      data/state              (T, 44)   float32  proprioception (layout: typetele.record.frame)
      data/action             (T, 44)   float32  commanded targets, same layout
      data/img                (T, H, W, 3) uint8 RGB, one chunk per frame (JPEG or lossless, below)
      data/timestamp          (T,)      float64  s
      data/type_code          (T, 2)    int16    [left, right] index into attrs["type_ids"], -1 = none
      meta/episode_ends       (E,)      int64    cumulative frame count at the end of each episode

Format 2 (not 3) because the readers of those projects use zarr 2; zarr 3's
library writes it with ``zarr_format=2``. Every array is compressed with Blosc/zstd,
except ``data/img`` with ``rgb_codec="jpeg"`` (the default): each frame is a JPEG
(imagecodecs' numcodecs codec ``imagecodecs_jpeg``, as diffusion-policy's real
datasets use imagecodecs; a reader calls ``imagecodecs.numcodecs.register_codecs()``
first). Lossless Blosc/zstd RGB of a rendered scene is 3-4x larger.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

DATASET_FORMAT = "typetele.dataset"
DATASET_VERSION = 1
RGB_CODECS = ("jpeg", "lossless")


@dataclass(frozen=True)
class ArraySpec:
    """One per-frame array under ``data/``: trailing shape, dtype, frames per chunk and codec.

    ``codec`` is ``"blosc0"``/``"blosc1"`` (Blosc zstd, no/byte shuffle) or ``"jpegQ"`` (quality Q).
    """

    name: str
    tail: tuple[int, ...]
    dtype: str
    chunk_frames: int
    codec: str

    def compressor(self) -> Any:
        if self.codec.startswith("jpeg"):
            from imagecodecs.numcodecs import Jpeg

            return Jpeg(level=int(self.codec[4:]))
        from numcodecs import Blosc

        return Blosc(cname="zstd", clevel=3, shuffle=int(self.codec[5:]))


def array_specs(
    num_points: int, state_dim: int, rgb_shape: tuple[int, int] | None, rgb_codec: str = "jpeg90"
) -> list[ArraySpec]:
    """The per-frame arrays of a store; ``img`` only when ``rgb_shape`` (H, W) is given.

    Point clouds keep the sampler's voxel order, which compresses best unshuffled.
    """
    specs = [
        ArraySpec("point_cloud", (num_points, 3), "float32", 16, "blosc0"),
        ArraySpec("state", (state_dim,), "float32", 1024, "blosc1"),
        ArraySpec("action", (state_dim,), "float32", 1024, "blosc1"),
        ArraySpec("timestamp", (), "float64", 4096, "blosc1"),
        ArraySpec("type_code", (2,), "int16", 4096, "blosc1"),
    ]
    if rgb_shape is not None:
        specs.append(ArraySpec("img", (*rgb_shape, 3), "uint8", 1, rgb_codec))
    return specs


def rgb_codec_name(rgb_codec: str, jpeg_quality: int) -> str:
    """The :class:`ArraySpec` codec of ``data/img`` for a user's choice ``"jpeg"`` or ``"lossless"``."""
    if rgb_codec == "jpeg":
        if not 1 <= jpeg_quality <= 100:
            from typetele.record.errors import FrameError

            raise FrameError(f"jpeg_quality must be in 1..100, got {jpeg_quality}")
        return f"jpeg{jpeg_quality}"
    if rgb_codec == "lossless":
        return "blosc0"
    from typetele.errors import UnknownNameError

    raise UnknownNameError("RGB codec", rgb_codec, RGB_CODECS)


def register_image_codecs() -> None:
    """Make imagecodecs' numcodecs codecs (JPEG) known to zarr; a no-op when imagecodecs is missing."""
    try:
        from imagecodecs.numcodecs import Jpeg
    except ImportError:  # pragma: no cover - imagecodecs is a dependency
        return
    from numcodecs import register_codec

    register_codec(Jpeg)


def base_metadata(
    *,
    fps: float,
    state_fields: tuple[str, ...],
    num_points: int,
    rgb_shape: tuple[int, int] | None,
    rgb_codec: str,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Root attributes a reader needs: units, field names, fps, and the versions that wrote it."""
    from typetele import __version__
    from typetele.library import LIBRARY_VERSION

    meta: dict[str, Any] = {
        "format": DATASET_FORMAT,
        "format_version": DATASET_VERSION,
        "typetele_version": __version__,
        "library_version": LIBRARY_VERSION,
        "fps": float(fps),
        "state_fields": list(state_fields),
        "action_fields": list(state_fields),
        "orientation": "rotation_vector_rad",
        "frame": "world",
        "units": {"point_cloud": "m", "state": "m, rad", "action": "m, rad", "timestamp": "s"},
        "num_points": int(num_points),
        "rgb_codec": rgb_codec,
        "rgb_shape": None if rgb_shape is None else [int(rgb_shape[0]), int(rgb_shape[1]), 3],
        "type_ids": [],
        "type_code_none": -1,
    }
    meta.update(extra or {})
    return meta
