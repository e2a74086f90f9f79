"""Gymnasium environments of WMRTrack."""

from wmr_gym.envs.vector import WMRTrackVectorEnv
from wmr_gym.envs.wmr_track import WMRTrackEnv

__all__ = ["WMRTrackEnv", "WMRTrackVectorEnv"]
