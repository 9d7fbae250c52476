"""The set-up produced what the rest of the project relies on."""

from __future__ import annotations

import importlib
import os
import shutil

import pytest


def test_generated_messages_import_and_fields():
    msgs = importlib.import_module("hunting_msgs.msg")
    state = msgs.VehicleState()
    for field in ("header", "seq", "speed", "bogies", "carbody_lateral_acc",
                  "actuator_stroke", "actuator_stroke_rate", "actuator_force", "fallback"):
        assert hasattr(state, field), field
    bogie = msgs.BogieState()
    for field in ("frame_yaw", "frame_yaw_rate", "frame_lateral_acc_centre",
                  "frame_lateral_acc_sensor", "wheelset_lateral"):
        assert hasattr(bogie, field), field
    cmd = msgs.ActuatorCommand(seq=7, force=[1.0, -1.0])
    assert cmd.seq == 7 and list(cmd.force) == [1.0, -1.0]


def test_message_roundtrip_through_cdr():
    from rclpy.serialization import deserialize_message, serialize_message

    from hunting_msgs.msg import BogieState, VehicleState
    m = VehicleState(seq=12, speed=97.2, bogies=[BogieState(frame_yaw=1e-3,
                                                            wheelset_lateral=[1e-3, 2e-3])])
    back = deserialize_message(serialize_message(m), VehicleState)
    assert back == m


def test_isolated_dds_environment():
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert 20 <= int(os.environ["ROS_DOMAIN_ID"]) < 100
    assert os.environ["RMW_IMPLEMENTATION"] == "rmw_fastrtps_cpp"


@pytest.mark.parametrize("exe", ["simulator", "controller", "hunting", "recorder"])
def test_console_scripts_on_path(exe):
    assert shutil.which(exe), f"{exe} is not on PATH after env.sh"
