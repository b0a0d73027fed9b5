"""Recording demonstrations: frames, iDP3 point clouds, the crash-safe zarr writer, readers, video.

``zarr``, ``numcodecs`` and ``imageio-ffmpeg`` are imported inside the functions
that use them, so importing this package is cheap.
"""

from __future__ import annotations

from typetele.record.errors import DatasetError, FrameError
from typetele.record.frame import (
    N_POINTS,
    STATE_DIM,
    STATE_FIELDS,
    RecordFrame,
    pack_state,
    state_fields,
    unpack_poses,
)
from typetele.record.pointcloud import CropBox, PointCloudSampler, sample_points, voxel_downsample
from typetele.record.reader import DatasetReader, Episode
from typetele.record.recorder import (
    FrameSources,
    Recorder,
    RecorderConfig,
    RecorderStatus,
    SimTimeRecorder,
    capture_frame,
)
from typetele.record.video import write_episode_video
from typetele.record.writer import EpisodeWriter

__all__ = [
    "N_POINTS",
    "STATE_DIM",
    "STATE_FIELDS",
    "CropBox",
    "DatasetError",
    "DatasetReader",
    "Episode",
    "EpisodeWriter",
    "FrameError",
    "FrameSources",
    "PointCloudSampler",
    "RecordFrame",
    "Recorder",
    "RecorderConfig",
    "RecorderStatus",
    "SimTimeRecorder",
    "capture_frame",
    "pack_state",
    "sample_points",
    "state_fields",
    "unpack_poses",
    "voxel_downsample",
    "write_episode_video",
]
