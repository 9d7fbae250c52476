"""Lockstep over real DDS between processes reproduces the offline closed-loop simulation.

The simulator and the controller run as their console scripts (separate processes) with the
shipped YAML parameter files; this test process records every VehicleState and ActuatorCommand
(the simulator waits for 2 subscribers: controller and recorder). The offline reference is
``hunting_sim.closed_loop.simulate_closed_loop`` of the same configuration (same 1 kHz discrete
loop, 2 ms transport delay, 5 ms lag, 40 kN saturation). Required: 1e-9 relative on every
recorded signal ("the graph adds nothing but transport"); measured: 0 (bit for bit).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_nodes_support import (
    Recorder,
    compare_with_offline,
    executor_with,
    max_rel_diff,
    offline_run,
    read_report,
    ros_context,
    run_to_end,
    spin_until,
    start_node,
    stop,
)

import hunting_control
import hunting_sim
from hunting_sim.speed_profile import DecelerationProfile

pytestmark = pytest.mark.ros

SIM_CONFIG = Path(hunting_sim.__file__).parent / 'config'
CTL_CONFIG = Path(hunting_control.__file__).parent / 'config'
GAINS = {'k1': 4.0e6, 'c1': 1.0e5, 'k3': 1.0e12}  # = config/paper-cubic.yaml


def test_lockstep_processes_reproduce_offline(tmp_path, ros_env):
    n = 2000
    report = tmp_path / 'report.json'
    with ros_context() as ctx:
        rec = Recorder(ctx)
        ex = executor_with(ctx, rec)
        ctl = start_node('controller', ros_env, tmp_path / 'controller.log',
                         params_file_ros=CTL_CONFIG / 'paper-cubic.yaml')
        # the recorder must hear command 0 too: wait until it matched the controller
        assert spin_until(ex, lambda: rec.cmd_sub.get_publisher_count() >= 1, 30.0)
        sim = start_node('simulator', ros_env, tmp_path / 'simulator.log',
                         params_file_ros=SIM_CONFIG / 'deceleration-lockstep.yaml',
                         duration_s=n / 1000.0, report_file=str(report))
        try:
            sim_rc = run_to_end(ex, rec, sim, n, commands=True)
        finally:
            stop(sim)
            ctl_rc = stop(ctl)
        rec.destroy_node()
    print((tmp_path / 'simulator.log').read_text()[-1500:])
    assert sim_rc == 0, 'simulator must exit 0 at the end of the run'
    assert ctl_rc == 0, 'controller must exit 0 on SIGINT'
    r = read_report(report)
    assert r['config']['profile'] == 'deceleration' and r['config']['actuator_delay_s'] == 0.002
    assert r['guard']['accepted'] == n and r['guard']['fallback_steps'] == 0
    res = offline_run(gains=GAINS, profile=DecelerationProfile(400.0, 1.0, 200.0),
                      duration_s=n / 1000.0, tau=0.002, T_a=0.005, F_max=40000.0)
    a = rec.array()
    diffs = compare_with_offline(a, res, n)
    cmd = np.array([rec.commands[k][0] for k in range(n)])
    diffs['command'] = max_rel_diff(cmd, res.command_issued[:n])
    diffs['actuator_force'] = max_rel_diff(a['force'], res.x[7, :n + 1])
    print(f'\nlockstep processes vs offline, max relative difference: {diffs}; '
          f'{r["loop_rate_hz"]:.0f} steps/s, round trip p50 '
          f'{1e3 * r["round_trip_s"]["p50"]:.3f} ms')
    assert max(diffs.values()) <= 1e-9
    assert np.all(a['fallback'] == 0.0)


def test_full_vehicle_lockstep_processes_reproduce_offline(tmp_path, ros_env):
    """The same with the full vehicle: two bogies, four actuators; every wheelset, both frames,
    every actuator force and every command equal the offline run."""
    n = 1500
    gains = {'k1': 2.0e6, 'c1': 1.0e5, 'k3': 1.0e12}
    with ros_context() as ctx:
        rec = Recorder(ctx)
        ex = executor_with(ctx, rec)
        ctl = start_node('controller', ros_env, tmp_path / 'controller.log', **gains)
        assert spin_until(ex, lambda: rec.cmd_sub.get_publisher_count() >= 1, 30.0)
        sim = start_node('simulator', ros_env, tmp_path / 'simulator.log',
                         params_file_ros=SIM_CONFIG / 'deceleration-lockstep.yaml',
                         model='full', duration_s=n / 1000.0,
                         # the cubic term demands ~0.5 MN on the 400 km/h limit cycle (the
                         # plant saturates at 40 kN); the offline loop has no command limit
                         command_limit_n=1.0e9)
        try:
            sim_rc = run_to_end(ex, rec, sim, n, commands=True)
        finally:
            stop(sim)
            ctl_rc = stop(ctl)
        rec.destroy_node()
    assert sim_rc == 0 and ctl_rc == 0
    res = offline_run(model='full', gains=gains, profile=DecelerationProfile(400.0, 1.0, 200.0),
                      duration_s=n / 1000.0, tau=0.002, T_a=0.005, F_max=40000.0)
    a = rec.array()
    diffs = compare_with_offline(a, res, n)
    v = rec.vectors[:n + 1]
    assert {x['frame_id'] for x in v} == {'full'}
    assert all(len(x['wheelset_lateral']) == 4 and len(x['force']) == 4 for x in v)
    o = res.outputs
    W = np.array([x['wheelset_lateral'] for x in v])
    for w in range(4):
        diffs[f'y_w{w + 1}'] = max_rel_diff(W[:, w], o[f'y_w{w + 1}'][:n + 1])
    S = np.array([x['acc_sensor'] for x in v])
    Y = np.array([x['frame_yaw'] for x in v])
    F = np.array([x['force'] for x in v])
    for j in range(2):
        diffs[f'acc_sensor_{j + 1}'] = max_rel_diff(S[:, j], o[f'frame_acc_sensor_{j + 1}'][:n + 1])
        diffs[f'frame_yaw_{j + 1}'] = max_rel_diff(Y[:, j], o[f'frame_yaw_rel_{j + 1}'][:n + 1])
        # the force acting (lag state F_a of each pair: left +, right -)
        diffs[f'force_{j + 1}'] = max_rel_diff(F[:, 2 * j], res.x[36 + j, :n + 1])
        assert np.array_equal(F[:, 2 * j + 1], -F[:, 2 * j])
    cmd = np.array([rec.commands[k] for k in range(n)])
    diffs['command'] = max_rel_diff(cmd[:, 0], res.command_issued[:n])
    print(f'\nfull vehicle, lockstep processes vs offline, max relative difference: {diffs}')

    assert max(diffs.values()) <= 1e-9
    assert np.all(a['fallback'] == 0.0)


@pytest.mark.parametrize('model', ['hv3', 'full'])
def test_lockstep_on_irregular_track_with_profiles_reproduces_offline(tmp_path, ros_env, model):
    """Issue 13: the simulator on a generated irregular track (german-low, seed 3) with the
    conicity of S1002 on UIC60 1:40 equals the offline closed loop with the same track and
    profiles, bit for bit; and the track does excite the vehicle (the run differs from perfect
    track)."""
    from hunting_sim.profile_conicity import conicity_from_profiles

    n = 1000
    gains = {'k1': 2.0e6, 'c1': 1.0e5}
    with ros_context() as ctx:
        rec = Recorder(ctx)
        ex = executor_with(ctx, rec)
        ctl = start_node('controller', ros_env, tmp_path / 'controller.log', **gains)
        assert spin_until(ex, lambda: rec.cmd_sub.get_publisher_count() >= 1, 30.0)
        sim = start_node('simulator', ros_env, tmp_path / 'simulator.log',
                         params_file_ros=SIM_CONFIG / 'deceleration-lockstep.yaml',
                         model=model, duration_s=n / 1000.0, command_limit_n=1.0e9,
                         wheel_profile='S1002', rail_profile='UIC60',
                         track_irregularity='german-low', track_seed=3)
        try:
            sim_rc = run_to_end(ex, rec, sim, n, commands=True)
        finally:
            stop(sim)
            ctl_rc = stop(ctl)
        rec.destroy_node()
    log = (tmp_path / 'simulator.log').read_text()
    print(log[-800:])
    assert sim_rc == 0 and ctl_rc == 0
    assert 'wear S1002/UIC60 1:40' in log and 'track german-low PSD, seed 3' in log
    kw = dict(model=model, gains=gains, profile=DecelerationProfile(400.0, 1.0, 200.0),
              duration_s=n / 1000.0, tau=0.002, T_a=0.005, F_max=40000.0,
              conicity=conicity_from_profiles('S1002', 'UIC60'))
    res = offline_run(**kw, track=('german-low', 3))
    a = rec.array()
    diffs = compare_with_offline(a, res, n)
    W = np.array([x['wheelset_lateral'] for x in rec.vectors[:n + 1]])
    diffs['wheelsets'] = max_rel_diff(W[:, :2 if model == 'hv3' else 4].T.ravel(), np.concatenate(
        [res.outputs[k][:n + 1] for k in (('y_lead', 'y_trail') if model == 'hv3'
                                           else ('y_w1', 'y_w2', 'y_w3', 'y_w4'))]))
    cmd = np.array([rec.commands[k][0] for k in range(n)])
    diffs['command'] = max_rel_diff(cmd, res.command_issued[:n])
    print(f'\n{model} on german-low track, lockstep vs offline: {diffs}')
    # every physical signal bit for bit; the time goes through the message's nanoseconds
    assert diffs.pop('t') <= 1e-15 and max(diffs.values()) == 0.0
    perfect = offline_run(**kw)
    assert max_rel_diff(perfect.outputs['frame_acc_sensor'][:n + 1],
                        res.outputs['frame_acc_sensor'][:n + 1]) > 1e-3
