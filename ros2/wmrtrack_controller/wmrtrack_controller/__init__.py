"""The ROS 2 node that runs WMRTrack's tuned gains (the logic lives in :mod:`wmr_gym.ros.node_core`)."""
