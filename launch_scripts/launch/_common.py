"""Shared by the ROS 2 launch files: the same YAML files and recorder arguments as the plain
scripts (launch_scripts/graph_process.py is imported, not copied, so they cannot drift)."""

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import graph_process  # noqa: E402

CONFIG_DIR = graph_process.CONFIG_DIR


def config(name):
    """Absolute path of a file in launch_scripts/config."""
    return str(graph_process.config_path(name))


def recorder_arguments(bag_dir):
    cfg = graph_process.load_yaml(graph_process.config_path('recorder.yaml'))
    return ['-o', str(bag_dir)] + graph_process.recorder_arguments(cfg)
